"""A starting point for material fits by variable projection over the shininess.

With the lights and the shininess held, an unclamped vertex color is affine in the material's
colors, c = e + a_m (g + A) + d_m D + s_m S(shininess), so the best colors for a given
shininess are a small bounded linear least-squares problem. OpenGL's defaults (specular 0,
shininess 0) are a poor start for a Newton-type solver: at shininess 0 the "highlight" covers
every lit vertex and the solver spends the specular color on flat fill-in, a local minimum.
Scanning a grid of shininess values with the colors projected out finds the basin of the
highlight first; the solver then refines everything from there.

The scan uses per-pixel rows of a subsample of the counted pixels and leaves out target
channels that are saturated (0 or 255): there the model clamps and is not affine. Each
triangle has one material, so each material's rows are its own: the shininess of every
material (or tie group) is chosen independently from one scan.
"""

from __future__ import annotations

import equinox as eqx
import jax
import numpy as np
from scipy.optimize import lsq_linear

from .fit import Problem, jacobian
from .params import field_of

GRID = np.geomspace(1.0, 128.0, 22)
COLOR_FIELDS = ("ambient", "diffuse", "specular", "emission")
SAMPLE = 6000  # counted pixels per view used by the scan


def _face_of(path: str) -> str | None:
    """`materials.NAME[.back].field` -> "NAME[.back]" (the face whose pixels it moves)."""
    return path[len("materials."):path.rindex(".")] if path.startswith("materials.") else None


def _sample_views(problem, rng):
    """Views cut to a pixel subsample, and per row (pixel channel): its face and whether the
    target channel is unsaturated."""
    views, faces, usable = [], [], []
    for view in problem.views:
        q = len(view.sel)
        keep = np.sort(rng.choice(q, SAMPLE, replace=False)) if q > SAMPLE else np.arange(q)
        sub = eqx.tree_at(lambda v: (v.sel, v.target, v.sqrt_w), view,
                          (np.asarray(view.sel)[keep], np.asarray(view.target)[keep],
                           np.asarray(view.sqrt_w)[keep]))
        frags = view.geometry.frags
        sel = np.asarray(view.sel)[keep]
        mat = np.asarray(view.geometry.material)[np.asarray(frags.vertex)[sel, 0]]
        back = ~np.asarray(frags.front)[np.asarray(frags.tri)[sel]] & view.key.two_side
        names = view.geometry.material_names
        face = np.array([names[m] + (".back" if b else "") for m, b in zip(mat, back)], object)
        y = np.asarray(view.target)[keep]
        views.append(sub)
        faces.append(np.repeat(face, 3))
        usable.append(((y > 0.5 / 255) & (y < 254.5 / 255)).reshape(-1))
    return tuple(views), np.concatenate(faces), np.concatenate(usable)


def _bounded_lstsq(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """argmin ||A x − b|| over x in [0, 1]^k for a tall A (m, k): reduced by a QR to the
    equivalent k × k problem ||R x − Qᵀb||, which the bounded solver then takes cheaply."""
    q, r = np.linalg.qr(A)
    return lsq_linear(r, q.T @ b, bounds=(0.0, 1.0), method="bvls").x


def initial_values(problem, seed: int = 0) -> np.ndarray:
    """Start values (physical, `problem.params` order) with every free material shininess
    chosen from GRID and the free colors of the same face projected out; others as given."""
    params = problem.params
    start = params.start_values()
    comp = np.concatenate([[i] * g.size for i, g in enumerate(params.groups)])
    comps = lambda i: np.flatnonzero(comp == i)
    is_material = lambda g: all(_face_of(p) for p in g.paths)
    shin = [i for i, g in enumerate(params.groups)
            if field_of(g.paths[0]) == "shininess" and is_material(g)]
    if not shin:
        return start
    colors = [i for i, g in enumerate(params.groups)
              if field_of(g.paths[0]) in COLOR_FIELDS and is_material(g)]
    backs = {f"{n}.back" for n, m in params.base.lighting.materials.items() if m.back is not None}

    def faces(i):
        """Faces a group moves: a front material without a back of its own shows on both."""
        out = set()
        for p in params.groups[i].paths:
            f = _face_of(p)
            out.add(f)
            if not f.endswith(".back") and f"{f}.back" not in backs:
                out.add(f"{f}.back")
        return out

    views, row_face, usable = _sample_views(problem, np.random.default_rng(seed))
    # the fit's own residual and Jacobian programs, on the per-pixel rows of the sample
    scan = Problem(problem.scene, params, jax.device_put(views), problem.targets,
                   problem.counted, "rgb", False, problem.dtype)
    plan = []  # per shininess group: its face's rows (all, and unsaturated) and color columns
    for i in shin:
        mine = np.isin(row_face, list(faces(i)))
        cols = [comps(c) for c in colors if faces(c) & faces(i)]
        plan.append((i, mine, np.flatnonzero(mine & usable),
                     np.concatenate(cols) if cols else np.zeros(0, int)))
    best = {i: (np.inf, None, None) for i in shin}
    for s in GRID:
        v0 = start.copy()
        for i in shin:
            v0[comps(i)] = s
        for i in colors:
            v0[comps(i)] = 1e-3  # inside (0, 1): nothing clamps, the model is affine
        r0 = np.asarray(scan.residual(v0))
        J = jacobian(scan, v0)
        candidate, fits = v0.copy(), {}
        for i, _, rows, cols in plan:
            if len(rows) and len(cols):
                Jr = J[np.ix_(rows, cols)]
                fits[i] = _bounded_lstsq(Jr, Jr @ v0[cols] - r0[rows])
                candidate[cols] = fits[i]
        # judge each material's candidate by the real (clamped) cost over all its pixels
        r = np.asarray(scan.residual(candidate))
        for i, mine, _, _ in plan:
            cost = float(np.sum(r[mine] ** 2))
            if mine.any() and cost < best[i][0]:
                best[i] = (cost, s, fits.get(i))
    out = start.copy()
    for i, _, _, cols in plan:
        cost, s, x = best[i]
        if s is None:
            continue
        out[comps(i)] = s
        if x is not None:
            out[cols] = x
    return out
