"""Held-out views scored with their own nuisance values fitted: a photo's light intensity or
exposure that the fitted views cannot know.

A held-out view shows how the fitted (shared) values carry to a view they never saw. Where
that view has values of its own that nothing shared fixes (its exposure, its light's
intensity: `views[N].exposure`, `views[N].lights[K].FIELD`), a poor score may say only that
those are unknown. So each held-out view with nuisance values gets a small fit of its own: the
one view, only its nuisance values free, every other value held at the fit's; and it is scored
both ways (`Fit.holdout`: the shared values only; `Fit.holdout_nuisance`: its nuisance
fitted).

    paths = nuisance_paths(scene, ["views[*].exposure"])   # {held-out view: its paths}
    scored = fit_nuisance(problem, state, 3, paths[3])     # a Nuisance

Patterns are parameter patterns (calib.problem.paths) over views' own values. A `*` as the
view index ranges over the held-out views that have a target (as `--free` ranges over the
fitted ones); a pattern that reaches a fitted view's value otherwise (`views[0].exposure`
where view 0 is fitted), a value every view shares (`materials.*`, `lights[N]`), or a
held-out view without a target is refused, naming the path and why.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

import numpy as np

from ..problem.gauge import check_exposure_gauge
from ..problem.params import ParamError, make_state, match, select, view_of
from ..problem.paths import ParamPath, Pattern, segments
from ..problem.problem import setup
from ..problem.targets import load_mask
from ..solve.least_squares import Solution, solve
from ..solve.multistart import best_of_starts
from .errors import image_errors
from .images import fitted_images


@dataclass(slots=True)
class Nuisance:
    """One held-out view scored after fitting its own nuisance values, the shared ones held.

    Fields:
        labels: (n,) one name per fitted component (`views[3].lights[0].diffuse[r]`).
        values: (n,) the fitted nuisance values.
        start: (n,) the values the view showed with the shared values only (the scene's, or
            the fit's where a tie reached them).
        errors: the view's image errors with the nuisance fitted (calib.results.errors).
        image: (H, W, 3) float64 the view's image with the nuisance fitted.
        solution: the one-view solve's Solution (status, steps, cost, times).
        failure: why that converged solve is no fit (calib.fit.degenerate), or None.

    Property: success (the solve converged to a fit)."""

    labels: list
    values: np.ndarray
    start: np.ndarray
    errors: dict
    image: np.ndarray
    solution: Solution
    failure: str | None = None

    @property
    def success(self) -> bool:
        """Whether the one-view solve converged to a fit."""
        return self.solution.success and self.failure is None

    def fitted(self) -> dict:
        """{label: fitted value} per component."""
        return dict(zip(self.labels, map(float, self.values)))


def _every_held(pattern: str) -> bool:
    """Whether `pattern`'s view index is `*` (every held-out view)."""
    parts = segments(re.sub(r"\*+", "*", Pattern(pattern).text))
    return parts[:4] == ["views", "[", "*", "]"]


def nuisance_paths(scene, patterns) -> dict[int, tuple[ParamPath, ...]]:
    """{scene index of a held-out view with a target: its paths matching `patterns`}, in the
    views' order; ParamError (one line, naming the pattern and the path) where a pattern
    reaches a fitted view's value, a shared value, a held-out view without a target, or an
    exposure of a display target, or matches no held-out view's value."""
    state = make_state(scene)
    name = scene.path or "scene"
    found: dict[int, list] = {}
    for pattern in patterns:
        wild = _every_held(pattern)
        kept = []
        for p in match(state, pattern):
            i = view_of(p)
            if i is None:
                raise ParamError(f"--nuisance {pattern!r} reaches {p}, a value every view "
                                 "shares: a nuisance value is one held-out view's own "
                                 "(views[N].exposure, views[N].lights[K].FIELD)")
            view = scene.views[i]
            if not view.holdout or view.target is None:
                if wild:
                    continue
                why = ("is fitted (not held out): its values are fitted with the shared "
                       "ones (--free), a nuisance re-fit is for a held-out view "
                       "(holdout = true)" if not view.holdout else
                       "has no target: nothing to fit its nuisance values to")
                raise ParamError(f"--nuisance {pattern!r} reaches {p}: {name}: views[{i}] {why}")
            if p.kind == "view" and p.name == "exposure" and view.encoding != "linear":
                raise ParamError(f"--nuisance {pattern!r} reaches {p}: {name}: "
                                 f"views[{i}].encoding is \"display\": an exposure applies "
                                 "to a linear target only")
            kept.append(p)
        if not kept:
            held = [i for i, v in enumerate(scene.views) if v.holdout and v.target is not None]
            raise ParamError(f"--nuisance {pattern!r} matches no held-out view's value; the "
                             "held-out views with a target: "
                             f"{', '.join(f'views[{i}]' for i in held) or 'none'}")
        for p in kept:
            paths = found.setdefault(view_of(p), [])
            if p not in paths:
                paths.append(p)
    return {i: tuple(found[i]) for i in sorted(found)}


def check_gauge(scene, wanted: dict, held: dict) -> None:
    """FitError, before anything is fitted, where a held-out view's nuisance values can
    collapse with its exposure toward black (calib.problem.gauge), judged on the scene's
    values and the materials the view's mask shows; wanted: `nuisance_paths`' answer, held:
    {index: Shot} (calib.results.images.holdout_shots). The one-view setup checks it again
    at the fitted values."""
    state = make_state(scene)
    for i, paths in wanted.items():
        others = frozenset(j for j in range(len(scene.views)) if j != i)
        params = select(state, [str(p) for p in paths], (), others)
        frags = held[i].geometry.frags
        tri, mask = np.asarray(frags.tri), load_mask(scene, i)
        if mask is not None:
            tri = tri[mask.reshape(-1)[np.asarray(frags.pixel)]]
        materials = np.unique(scene.mesh.triangle_material[np.unique(tri)])
        check_exposure_gauge(scene, state, params,
                             {i: [scene.mesh.material_names[m] for m in materials]})


def one_view(scene, index: int):
    """`scene` with view `index` the only one fitted (every other view held out)."""
    views = tuple(replace(v, holdout=j != index) for j, v in enumerate(scene.views))
    return replace(scene, views=views)


def fit_nuisance(problem, state, index: int, paths, solver: str = "lm",
                 max_steps: int = 200) -> Nuisance:
    """Fit the nuisance `paths` of held-out view `index` to its target with every other value
    held at `state` (a fit's State): a one-view problem (calib.setup) on `problem`'s scene with
    its loss and dtype, solved from the values the view shows (with several starts of a free
    exposure, calib.solve.multistart), and the view scored on its counted pixels."""
    from ..fit import degenerate        # (calib.fit imports this module)

    one = setup(one_view(problem.scene, index), [str(p) for p in paths], loss=problem.loss,
                dtype=problem.dtype, state=state)
    start = one.params.start_values()
    solve_from = lambda x: solve(one, solver, max_steps, start=x)
    solution, _, _ = best_of_starts(one, solve_from(start), start, solve_from)
    [image] = fitted_images(one, solution.state)
    target = one.targets[0]
    shown = target.display(one.exposure(0, solution.state))
    covered = one.views[0].geometry.frags.coverage()
    failure = degenerate(one, solution.state, [image]) if solution.success else None
    return Nuisance(one.params.labels(), np.asarray(solution.values), start,
                    image_errors(image, shown, target.counted, covered), image, solution,
                    failure)
