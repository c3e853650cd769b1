"""A starting point for material fits, and the cost's profile along each free shininess, by
variable projection over the shininess.

With the lights and the shininess held, an unclamped vertex color is affine in the material's
colors, c = e + a_m (g + A) + d_m D + s_m S(shininess), so the best colors for a given
shininess are a small bounded linear least-squares problem. OpenGL's defaults (specular 0,
shininess 0) are a poor start for a Newton-type solver: at shininess 0 the "highlight" covers
every lit vertex and the solver spends the specular color on flat fill-in, a local minimum.
Scanning a grid of shininess values with the colors projected out finds the basin of the
highlight first; the solver then refines everything from there.

The same scan at the fitted values is the profile of the cost along each shininess (the
colors of its face re-fitted at every grid value): where it is flat within the noise, the
images do not fix the shininess, whatever the local curvature says (calib.results.diagnosis).

The scan uses per-pixel rows of a subsample of the counted pixels and leaves out target
channels that are saturated (0 or 255): there the model clamps and is not affine. Each
triangle has one material, so each material's rows are its own: the shininess of every
material (or tie group) is chosen independently from one scan.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import equinox as eqx
import jax
import numpy as np
from scipy.optimize import lsq_linear

from .solve import jacobian

GRID = np.geomspace(1.0, 128.0, 22)
SAMPLE = 6000  # counted pixels per view used by the scan


@dataclass
class Profile:
    """The cost along one free shininess group: `grid` (G,) shininess values, `cost` (G,)
    the subsample's Σ r² over its face's pixels with its colors re-fitted, `colors` (G, k)
    those colors (the value-vector components `columns`), `change` (G,) the largest change
    of a pixel's predicted value (display units) from the image at the lowest cost, `rows`
    the pixel channels it sums."""

    group: int
    grid: np.ndarray
    cost: np.ndarray
    columns: np.ndarray
    colors: np.ndarray
    change: np.ndarray
    rows: int


def _sample_views(problem, rng):
    """Views cut to a pixel subsample, and per row (pixel channel): its face and whether the
    target channel is unsaturated."""
    views, faces, usable = [], [], []
    for view in problem.views:
        q = len(view.sel)
        keep = np.sort(rng.choice(q, SAMPLE, replace=False)) if q > SAMPLE else np.arange(q)
        cut = lambda a: None if a is None else np.asarray(a)[keep]
        sub = eqx.tree_at(lambda v: (v.sel, v.target, v.sqrt_w, v.linear), view,
                          (cut(view.sel), cut(view.target), cut(view.sqrt_w), cut(view.linear)),
                          is_leaf=lambda x: x is None)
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


def _plan(params):
    """Per free material shininess group: (group, faces it moves, its face's color groups)."""
    comp = np.concatenate([[i] * g.size for i, g in enumerate(params.groups)])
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

    comps = lambda i: np.flatnonzero(comp == i)
    return [(i, faces(i), comps(i), [comps(c) for c in colors if faces(c) & faces(i)])
            for i in shin], [comps(c) for c in colors]


def profiles(problem, values, seed: int = 0, at_values: bool = True) -> list[Profile]:
    """The cost along every free material shininess at `values` (physical, params order), the
    colors of its face projected out at each value of GRID (and, with `at_values`, at the
    shininess values in `values` too)."""
    plan, all_colors = _plan(problem.params)
    if not plan:
        return []
    views, row_face, usable = _sample_views(problem, np.random.default_rng(seed))
    # the fit's own residual and Jacobian programs, on the per-pixel rows of the sample
    scan = replace(problem, views=jax.device_put(views), loss="rgb", reduce=False, prior=None)
    rows = {i: (np.isin(row_face, list(fc)), np.concatenate(cs) if cs else np.zeros(0, int))
            for i, fc, _, cs in plan}
    shin_comps = {i: c for i, _, c, _ in plan}
    own = [np.asarray(values)[c] for c in shin_comps.values()] if at_values else []
    grid = np.unique(np.concatenate([GRID] + own))
    cost = {i: np.full(len(grid), np.inf) for i in rows}
    found = {i: np.zeros((len(grid), len(cols))) for i, (_, cols) in rows.items()}
    weights = np.repeat(np.concatenate([np.asarray(v.sqrt_w) for v in views]), 3)
    preds = []
    for k, s in enumerate(grid):
        v0 = np.array(values, np.float64)
        for c in shin_comps.values():
            v0[c] = s
        for c in all_colors:
            v0[c] = 1e-3  # inside (0, 1): nothing clamps, the model is affine
        r0 = np.asarray(scan.residual(v0))
        J = jacobian(scan, v0)
        candidate = v0.copy()
        for i, (mine, cols) in rows.items():
            fit_rows = np.flatnonzero(mine & usable)
            if len(fit_rows) and len(cols):
                Jr = J[np.ix_(fit_rows, cols)]
                found[i][k] = _bounded_lstsq(Jr, Jr @ v0[cols] - r0[fit_rows])
                candidate[cols] = found[i][k]
            else:
                candidate[cols] = np.asarray(values)[cols]
                found[i][k] = candidate[cols]
        # judge each material's candidate by the real (clamped) cost over all its pixels
        r = np.asarray(scan.residual(candidate))
        preds.append(r / np.where(weights > 0, weights, 1.0))  # prediction − target
        for i, (mine, _) in rows.items():
            cost[i][k] = float(np.sum(r[mine] ** 2))
    out = []
    for i, (mine, cols) in rows.items():
        if not mine.any():
            continue
        best = preds[int(np.argmin(cost[i]))][mine]
        change = np.array([np.abs(p[mine] - best).max() for p in preds])
        out.append(Profile(i, grid, cost[i], cols, found[i], change, int(mine.sum())))
    return out


def initial_values(problem, seed: int = 0) -> np.ndarray:
    """Start values (physical, `problem.params` order) with every free material shininess
    chosen from GRID and the free colors of the same face projected out; others as given."""
    params = problem.params
    out = params.start_values()
    comp = np.concatenate([[i] * g.size for i, g in enumerate(params.groups)])
    for prof in profiles(problem, out, seed, at_values=False):
        best = int(np.argmin(prof.cost))
        out[comp == prof.group] = prof.grid[best]
        out[prof.columns] = prof.colors[best]
    return out
