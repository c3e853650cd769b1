"""A starting point for material fits by variable projection over the shininess.

With the lights and the shininess held, an unclamped vertex color is affine in the material's
colors, c = e + a_m (g + A) + d_m D + s_m S(shininess), so the best colors for a given
shininess are a small bounded linear least-squares problem. OpenGL's defaults (specular 0,
shininess 0) are a poor start for a Newton-type solver: at shininess 0 the "highlight" covers
every lit vertex and the solver spends the specular color on flat fill-in, a local minimum.
Scanning a grid of shininess values with the colors projected out finds the basin of the
highlight first; the solver then refines everything from there.

Each triangle has one material, so each material's rows of the reduced residual are its own:
the shininess of every material (or tie group) is chosen independently from one scan.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from scipy.optimize import lsq_linear

from .params import field_of
from .residual import reduced_rows

GRID = np.geomspace(1.0, 128.0, 15)
COLOR_FIELDS = ("ambient", "diffuse", "specular", "emission")


def _material_of(path: str) -> str | None:
    """`materials.NAME[.back].field` -> "NAME[.back]" (the face whose rows it moves)."""
    if not path.startswith("materials."):
        return None
    return path[len("materials."):path.rindex(".")]


def _row_faces(problem) -> np.ndarray:
    """Material face ("NAME" or "NAME.back") of every reduced residual row."""
    out = []
    for view in problem.views:
        names = view.geometry.material_names
        mat = np.asarray(view.geometry.material)[np.asarray(view.corner)[:, 0]]
        front = np.asarray(view.front)
        two_side = view.key.two_side
        face = np.array([names[m] + ("" if f or not two_side else ".back")
                         for m, f in zip(mat, front)], dtype=object)
        rows_per_slot = np.asarray(view.A).shape[1] * 3
        out.append(np.repeat(face, rows_per_slot))
    return np.concatenate(out) if out else np.zeros(0, object)


def _faces_with_backs(problem) -> set:
    return {f"{n}.back" for n, m in problem.params.base.lighting.materials.items() if m.back is not None}


def initial_values(problem) -> np.ndarray:
    """Start values (physical, `problem.params` order) with every free shininess chosen from
    GRID and the free colors of the same material projected out; other values as given."""
    params = problem.params
    start = params.start_values()
    comp_group = np.concatenate([[i] * g.size for i, g in enumerate(params.groups)])
    shin = [i for i, g in enumerate(params.groups) if field_of(g.paths[0]) == "shininess"
            and all(_material_of(p) for p in g.paths)]
    if not shin:
        return start
    backs = _faces_with_backs(problem)

    def faces(group):
        """Faces whose pixels a material group moves (a front without its own back moves both)."""
        out = set()
        for p in group.paths:
            f = _material_of(p)
            out.add(f)
            if not f.endswith(".back") and f"{f}.back" not in backs:
                out.add(f"{f}.back")
        return out

    row_face = _row_faces(problem)
    colors = [i for i, g in enumerate(params.groups)
              if field_of(g.paths[0]) in COLOR_FIELDS and all(_material_of(p) for p in g.paths)]
    rows_fn = jax.jit(lambda v: jnp.concatenate(
        [_reduced(problem, v, view) for view in problem.views]))
    jac_fn = jax.jit(jax.jacfwd(lambda v: jnp.concatenate(
        [_reduced(problem, v, view) for view in problem.views])))
    best = {i: (np.inf, start[_comps(comp_group, i)], None) for i in shin}
    for s in GRID:
        v0 = start.copy()
        for i in shin:
            v0[_comps(comp_group, i)] = s
        for i in colors:
            v0[_comps(comp_group, i)] = 1e-3  # inside (0, 1): no clamp, the model is affine
        r0 = np.asarray(rows_fn(jnp.asarray(v0, problem.dtype)))
        J = np.asarray(jac_fn(jnp.asarray(v0, problem.dtype)))
        for i in shin:
            fs = faces(params.groups[i])
            rows = np.flatnonzero(np.isin(row_face, list(fs)))
            cols = np.concatenate([_comps(comp_group, c) for c in colors
                                   if faces(params.groups[c]) & fs] or [np.zeros(0, int)])
            if len(rows) == 0:
                continue
            if len(cols):
                Jr = J[np.ix_(rows, cols)]
                rhs = Jr @ v0[cols] - r0[rows]
                sol = lsq_linear(Jr, rhs, bounds=(0.0, 1.0))
                cost = float(np.sum((Jr @ sol.x - rhs) ** 2))
                x = sol.x
            else:
                cost, x = float(np.sum(r0[rows] ** 2)), None
            if cost < best[i][0]:
                best[i] = (cost, s, (cols, x))
    out = start.copy()
    for i, (cost, s, fit) in best.items():
        if not np.isfinite(cost):
            continue
        out[_comps(comp_group, i)] = s
        if fit is not None and fit[1] is not None:
            out[fit[0]] = fit[1]
    return out


def _comps(comp_group: np.ndarray, i: int) -> np.ndarray:
    return np.flatnonzero(comp_group == i)


def _reduced(problem, values, view):
    return reduced_rows(view, problem.params.state(values), problem.dtype)
