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
group) is scanned independently in one pass. Here the subsample is drawn and the profiles
read off; the whole grid is one compiled call (calib.solve.scan).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import equinox as eqx
import numpy as np

from ..problem.targets import to_display
from .scan import face_codes, plan_of, run_scan, scan_data

GRID = np.geomspace(1.0, 128.0, 22)
SAMPLE = 6000  # counted pixels per view used by the scan
# Gauss–Newton steps of the start from colors of 1e-3: one where the frame is affine in the
# colors; with GL_FRAMEBUFFER_SRGB a pixel stores sRGB(c), concave and steep near 0, and a step
# from below lands short (from 1e-3 at about y/12.92), so the start takes more
START_STEPS = {False: 1, True: 6}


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


def _face_codes(names: tuple, faces: set) -> np.ndarray:
    """The codes of face names ("NAME", "NAME.back") over material `names`."""
    return np.array([2 * k + b for k, n in enumerate(names) for b, f in ((0, n), (1, n + ".back"))
                     if f in faces], int)


def _sample_views(problem, values, rng):
    """Views cut to a pixel subsample, and per view (Q, 3) its display values at `values`
    (a fitted exposure moves them) and whether each target channel is unsaturated."""
    views, shown, usable = [], [], []
    exposed = any(v.linear is not None for v in problem.views)
    state = problem.params.state(np.asarray(values, np.float64)) if exposed else None
    for k, view in enumerate(problem.views):
        q = len(view.sel)
        keep = np.sort(rng.choice(q, SAMPLE, replace=False)) if q > SAMPLE else np.arange(q)
        cut = lambda a: None if a is None else np.asarray(a)[keep]
        views.append(eqx.tree_at(lambda v: (v.sel, v.target, v.sqrt_w, v.linear), view,
                                 (cut(view.sel), cut(view.target), cut(view.sqrt_w),
                                  cut(view.linear)), is_leaf=lambda x: x is None))
        y = np.asarray(view.target)[keep]
        usable.append((y > 0.5 / 255) & (y < 254.5 / 255))
        shown.append(y if view.linear is None else to_display(
            np.asarray(view.linear)[keep], "linear", problem.exposure(k, state), np))
    return tuple(views), shown, usable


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
    """The scan of `profiles`; from_small: linearize at colors of 1e-3 (nothing clamps
    there, the model is affine in the colors but for an sRGB framebuffer's encoding), as the
    start does from OpenGL's defaults.
    Every grid value in one compiled call (calib.solve.scan); the grid has len(GRID) + one
    value per scanned group either way (the start repeats GRID's last), so the start and the
    profiles run one program."""
    plan, all_colors = _plan(problem.params)
    if not plan:
        return []
    views, shown, usable = _sample_views(problem, values, np.random.default_rng(seed))
    # the fit's own residual, on the per-pixel rows of the sample
    scan = replace(problem, views=views, loss="rgb", reduce=False, prior=None)

    def member(view, c):
        """(Q, P) whether each face code `c` (Q,) of `view` is one of group p's faces (the
        codes count the view's own materials: a joint fit's views have different ones)."""
        names = view.geometry.material_names
        return np.stack([np.isin(c, _face_codes(names, fc)) for _, fc, _, _ in plan], axis=1)

    program = plan_of(scan, [(c, cols) for _, _, c, cols in plan], all_colors)
    data = scan_data(scan, program, shown, usable, member)
    own = [np.asarray(values)[c] for _, _, c, _ in plan]
    padded = np.concatenate([GRID] + (own if at_values else [GRID[-1:]] * len(plan)))
    grid, first = np.unique(padded, return_index=True)
    cost, found = run_scan(program, data, padded, values, steps, from_small)
    sampled = sum(member(v, face_codes(v, np.asarray(v.sel))).sum(axis=0) for v in views)
    pixels = sum(member(v, face_codes(v, np.asarray(v.sel))).sum(axis=0) for v in problem.views)
    return [Profile(i, grid, cost[first, p], cols, found[first][:, cols], int(sampled[p]),
                    int(pixels[p]))
            for p, (i, _, _, cols) in enumerate(plan) if sampled[p]]


def initial_values(problem, seed: int = 0) -> np.ndarray:
    """Start values (physical, `problem.params` order) with every free material shininess
    chosen from GRID and the free colors of the same face projected out; others as given."""
    params = problem.params
    out = params.start_values()
    comp = np.concatenate([[i] * g.size for i, g in enumerate(params.groups)])
    steps = START_STEPS[problem.views[0].geometry.srgb]
    for prof in _scan(problem, out, seed, at_values=False, steps=steps, from_small=True):
        best = int(np.argmin(prof.cost))
        out[comp == prof.group] = prof.grid[best]
        out[prof.columns] = prof.colors[best]
    return out
