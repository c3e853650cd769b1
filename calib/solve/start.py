"""A starting point for material fits, and the cost's profile along each free shininess, by
variable projection over the shininess.

With the lights and the shininess held, an unclamped vertex color is affine in the material's
colors, c = e + a_m (g + A) + d_m D + s_m S(shininess), so the best colors for a given
shininess are a small bounded linear least-squares problem. OpenGL's defaults (specular 0,
shininess 0) are a poor start for a Newton-type solver: at shininess 0 the "highlight" covers
every lit vertex and the solver spends the specular color on flat fill-in, a local minimum.
Scanning a grid of shininess values with the colors projected out finds the basin of the
highlight first; the solver then refines everything from there.

The same scan at the fitted values, the colors re-fitted from the fit's (a triangle whose
corners clamp is not affine in its colors), is the profile of the cost along each shininess:
where it is flat within the noise, the images do not fix the shininess, whatever the local
curvature says (calib.results.diagnosis).

The scan uses per-pixel rows of a subsample of the counted pixels and leaves out target
channels that are saturated (0 or 255): there the model clamps. Each triangle has one
material, so each material's rows are its own: the shininess of every material (or tie
group) is scanned independently in one pass.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import equinox as eqx
import jax
import numpy as np
from scipy.optimize import lsq_linear

from .least_squares import jacobian

GRID = np.geomspace(1.0, 128.0, 22)
SAMPLE = 6000  # counted pixels per view used by the scan


@dataclass
class Profile:
    """The cost along one free shininess group (index `group` of the free groups): `grid` (G,)
    shininess values; `cost` (G,) the subsample's Σ r² over its faces' pixels, their colors
    re-fitted; `colors` (G, k) those colors (value-vector components `columns`); `sampled`,
    `pixels`: its faces' pixels in the subsample and counted pixels in all."""

    group: int
    grid: np.ndarray
    cost: np.ndarray
    columns: np.ndarray
    colors: np.ndarray
    sampled: int
    pixels: int


def _codes(view, sel) -> np.ndarray:
    """(Q,) the face of each counted fragment `sel`: 2·material + 1 for a back face lit with
    the back side (two-sided lighting), else 2·material."""
    frags = view.geometry.frags
    mat = np.asarray(view.geometry.material)[np.asarray(frags.vertex)[sel, 0]]
    back = ~np.asarray(frags.front)[np.asarray(frags.tri)[sel]] & view.key.two_side
    return 2 * mat + back


def _face_codes(names: tuple, faces: set) -> np.ndarray:
    """The codes of face names ("NAME", "NAME.back") over material `names`."""
    return np.array([2 * k + b for k, n in enumerate(names) for b, f in ((0, n), (1, n + ".back"))
                     if f in faces], int)


def _sample_views(problem, rng):
    """Views cut to a pixel subsample, and per row (pixel channel) its face code and whether
    the target channel is unsaturated."""
    views, codes, usable = [], [], []
    for view in problem.views:
        q = len(view.sel)
        keep = np.sort(rng.choice(q, SAMPLE, replace=False)) if q > SAMPLE else np.arange(q)
        cut = lambda a: None if a is None else np.asarray(a)[keep]
        views.append(eqx.tree_at(lambda v: (v.sel, v.target, v.sqrt_w, v.linear), view,
                                 (cut(view.sel), cut(view.target), cut(view.sqrt_w),
                                  cut(view.linear)), is_leaf=lambda x: x is None))
        codes.append(np.repeat(_codes(view, np.asarray(view.sel)[keep]), 3))
        y = np.asarray(view.target)[keep]
        usable.append(((y > 0.5 / 255) & (y < 254.5 / 255)).reshape(-1))
    return tuple(views), np.concatenate(codes), np.concatenate(usable)


def _bounded_lstsq(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """argmin ||A x − b|| over x in [0, 1]^k for a tall A (m, k): reduced by a QR to the
    equivalent k × k problem ||R x − Qᵀb||, which the bounded solver then takes cheaply."""
    q, r = np.linalg.qr(A)
    return lsq_linear(r, q.T @ b, bounds=(0.0, 1.0), method="bvls").x


def _plan(params):
    """Per free material shininess group: (group, faces it moves, its own components, its
    faces' color components); and every free material color's components."""
    comp = np.concatenate([[i] * g.size for i, g in enumerate(params.groups)])
    comps = lambda i: np.flatnonzero(comp == i)
    is_material = lambda g: all(p.kind == "material" for p in g.paths)
    shin = [i for i, g in enumerate(params.groups) if g.field.name == "shininess" and
            is_material(g)]
    colors = [i for i, g in enumerate(params.groups) if g.field.is_color and is_material(g)]
    backs = {f"{n}.back" for n, m in params.base.lighting.materials.items() if m.back is not None}

    def faces(i):
        """Faces a group moves: a front material without a back of its own shows on both."""
        out = set()
        for p in params.groups[i].paths:
            out.add(p.face)
            if not p.back and f"{p.face}.back" not in backs:
                out.add(f"{p.face}.back")
        return out

    plan = [(i, faces(i), comps(i), np.concatenate([comps(c) for c in colors
                                                    if faces(c) & faces(i)] or [[]]).astype(int))
            for i in shin]
    return plan, [comps(c) for c in colors]


def profiles(problem, values, seed: int = 0, steps: int = 2) -> list[Profile]:
    """The cost along every free material shininess at `values` (physical, params order):
    at each value of GRID and at the shininess values in `values`, the colors of its faces
    re-fitted by `steps` bounded Gauss–Newton steps from `values`' colors."""
    return _scan(problem, values, seed, at_values=True, steps=steps, from_small=False)


def _scan(problem, values, seed, at_values, steps, from_small) -> list[Profile]:
    """The scan of `profiles`; from_small: linearize once at colors of 1e-3 (nothing clamps
    there, the model is affine in the colors), as the start does from OpenGL's defaults."""
    plan, all_colors = _plan(problem.params)
    if not plan:
        return []
    names = problem.views[0].geometry.material_names
    views, row_code, usable = _sample_views(problem, np.random.default_rng(seed))
    # the fit's own residual and Jacobian programs, on the per-pixel rows of the sample
    scan = replace(problem, views=jax.device_put(views), loss="rgb", reduce=False, prior=None)
    every = np.concatenate([_codes(v, np.asarray(v.sel)) for v in problem.views])
    codes = {i: _face_codes(names, fc) for i, fc, _, _ in plan}
    rows = {i: np.isin(row_code, codes[i]) for i in codes}
    cols = {i: c for i, _, _, c in plan}
    own = [np.asarray(values)[c] for _, _, c, _ in plan] if at_values else []
    grid = np.unique(np.concatenate([GRID] + own))
    cost = {i: np.full(len(grid), np.inf) for i in rows}
    found = {i: np.zeros((len(grid), len(cols[i]))) for i in rows}
    for k, s in enumerate(grid):
        v = np.array(values, np.float64)
        for _, _, c, _ in plan:
            v[c] = s
        if from_small:
            for c in all_colors:
                v[c] = 1e-3  # inside (0, 1): nothing clamps, the model is affine
        for _ in range(steps):
            r0 = np.asarray(scan.residual(v))
            J = jacobian(scan, v)
            for i, mine in rows.items():
                fit_rows = np.flatnonzero(mine & usable)
                if len(fit_rows) and len(cols[i]):
                    Jr = J[np.ix_(fit_rows, cols[i])]
                    v[cols[i]] = _bounded_lstsq(Jr, Jr @ v[cols[i]] - r0[fit_rows])
                else:  # nothing to fit the colors to: they keep their values
                    v[cols[i]] = np.asarray(values)[cols[i]]
        # judge each material's colors by the real (clamped) cost over all its pixels
        r = np.asarray(scan.residual(v))
        for i, mine in rows.items():
            cost[i][k] = float(np.sum(r[mine] ** 2))
            found[i][k] = v[cols[i]]
    out = []
    for i, mine in rows.items():
        if mine.any():
            out.append(Profile(i, grid, cost[i], cols[i], found[i], int(mine.sum()) // 3,
                               int(np.isin(every, codes[i]).sum())))
    return out


def initial_values(problem, seed: int = 0) -> np.ndarray:
    """Start values (physical, `problem.params` order) with every free material shininess
    chosen from GRID and the free colors of the same face projected out; others as given."""
    params = problem.params
    out = params.start_values()
    comp = np.concatenate([[i] * g.size for i, g in enumerate(params.groups)])
    for prof in _scan(problem, out, seed, at_values=False, steps=1, from_small=True):
        best = int(np.argmin(prof.cost))
        out[comp == prof.group] = prof.grid[best]
        out[prof.columns] = prof.colors[best]
    return out
