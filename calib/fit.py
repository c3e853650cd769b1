"""The whole fit, as `calib fit` runs it and as the notebooks, experiments and tests call it:

    result = fit(load_scene("fit.toml"))                 # DEFAULT_FREE: every material's colors
    result.values, result.diagnosis, result.images       # and shininess
    result.holdout                                       # errors on the held-out views
    fit(scene, nuisance=["views[*].exposure"]).holdout_nuisance   # ... with their own
                                                         # exposures fitted (each view alone)

setup (rasterize once, reduce the targets) -> start (a shininess scan) -> solve -> the pixels no
lighting explains left out and solved again from the same start -> diagnosis (identifiability,
intervals, profiles, image errors) -> the held-out views (and, with `nuisance`, each again with
its own nuisance values fitted: calib.results.nuisance). The fitted images are computed once
and shared. Writing the record (FITTED.toml, REPORT.json, plots) is calib.results.record's and
calib.results.plots'.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import jax.numpy as jnp
import numpy as np

from model.scene import Scene

from .problem.params import DEFAULT_FREE, State, thesis_prior
from .problem.problem import SATURATED_ERROR, Problem, saturated_fraction, setup
from .problem.targets import load_target
from .results.diagnosis import Diagnosis, diagnose
from .results.errors import image_errors
from .results.images import compile_ahead as images_ahead
from .results.images import fitted_images, holdout_shots
from .results.lossy import codecs_of, with_codec_intervals
from .results.nuisance import check_gauge, fit_nuisance, nuisance_paths
from .results.outliers import Outliers, find, refit
from .solve.least_squares import Solution, compile_ahead, solve
from .solve.rows import linearize_ahead
from .solve.multistart import best_of_starts
from .solve.start import initial_values

PRIORS = ("thesis",)


def degenerate(problem: Problem, state: State, images) -> str | None:
    """Why a converged solve is no fit, or None: a fitted view whose target is saturated at
    the fitted exposure (a clamped target matches a clamped frame for free), or whose frame
    and target are both black on every counted pixel that shows the scene."""
    for k, i in enumerate(problem.view_ids):
        target = problem.targets[k]
        exposure = problem.exposure(k, state)
        on = target.counted & np.asarray(problem.views[k].geometry.frags.coverage())
        shown = target.display(exposure)[on]
        saturated = saturated_fraction(shown)
        at = f" at the fitted exposure {exposure:.4g}" if target.encoding == "linear" else ""
        if shown.max() < 0.5 / 255 and np.asarray(images[k])[on].max() < 0.5 / 255:
            return (f"views[{i}]: the fitted frame and the target are both black on every "
                    f"counted pixel that shows the scene{at}")
        if saturated >= SATURATED_ERROR:
            return (f"views[{i}]: {saturated:.1%} of the target's counted channels are "
                    f"saturated (0 or 255){at}: a clamped target matches a clamped frame for "
                    "free, so the values say nothing")
    return None


class Solved:
    """What a finished fit reads off its `solution`: values, state, success."""

    __slots__ = ()

    @property
    def values(self) -> np.ndarray:
        """(n,) the fitted physical values, named by `diagnosis.labels`."""
        return self.solution.values

    @property
    def state(self) -> State:
        """The fitted State (lighting, rig, views) with `values` in place."""
        return self.solution.state

    @property
    def success(self) -> bool:
        """Whether the solve converged to a fit (solution.success; False with a failure)."""
        return self.solution.success


@dataclass(slots=True)
class Fit(Solved):
    """A finished fit, as `fit` returns it (docs/api.md).

    Fields:
        problem: the Problem fitted (calib.setup's; the one without the outliers when they
            were left out).
        solution: the Solution of the last solve: values, state, status, success, steps,
            cost, times, the stages each solver ran (both solves' steps and times when
            outliers were left out).
        start: (n,) the physical start values, in `problem.params` order.
        diagnosis: the Diagnosis: identifiability, standard errors, 95% intervals, profiles,
            per-view image errors.
        images: per fitted view, the fitted image (H, W, 3) float64 in [0, 1].
        outliers: the Outliers (pixels no lighting explains), or None when not looked for.
        holdout: {scene view index: image errors} per held-out view with a target.
        holdout_images: {scene view index: (H, W, 3) float64 fitted image} per held-out view.
        holdout_nuisance: {scene view index: Nuisance} per held-out view with values matching
            `nuisance`: its errors, image and fitted nuisance values after a fit of those
            alone with the shared values held (calib.results.nuisance); `holdout` stays the
            score with the shared values only. Empty without `nuisance` or when the fit
            failed.
        notes: what the fit says about itself beyond the values (e.g. that the answer depends
            on the start of a free exposure, the lowest cost kept).
        failure: why a converged solve is no fit (a target saturated at the fitted exposure,
            frame and target both black), or None; then `success` is False.
        options: the options the fit ran with (free, tie, loss, solver, ...: what
            `calib check` re-runs).

    Properties: scene (problem.scene), values (solution.values: (n,) fitted values, labels in
    diagnosis.labels), state (solution.state: the fitted State), success
    (solution.success)."""

    problem: Problem
    solution: Solution
    start: np.ndarray
    diagnosis: Diagnosis
    images: list
    outliers: Outliers | None = None
    holdout: dict = field(default_factory=dict)
    holdout_images: dict = field(default_factory=dict)
    holdout_nuisance: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    failure: str | None = None
    options: dict = field(default_factory=dict)

    @property
    def scene(self) -> Scene:
        """The scene fitted (problem.scene), at its start values."""
        return self.problem.scene



def fit(scene: Scene, free=DEFAULT_FREE, tie=(), *, targets=None, masks=None,
        loss: str = "rgb", full: bool = False, dtype=jnp.float64, prior: State | str | None = None,
        prior_weight: float = 1e-2, solver: str = "lm", max_steps: int = 200,
        start: bool | np.ndarray = True, outliers: bool = True, profile: bool = True,
        progress=None, nuisance=()) -> Fit:
    """Fit the values matching `free` (and `tie`) of `scene` to its targets.

    targets/masks: per fitted view, arrays or image paths (default: the views' files);
    loss "rgb" | "lab" | "robust"; full: the per-pixel residual even where the reduction is
    exact; prior: a State or "thesis" (the thesis' constants), pulled toward with
    `prior_weight`; start: True for the shininess scan, False for the scene's values, or
    physical start values; outliers: leave out the pixels no lighting explains and solve
    again; profile: check each free shininess along its cost profile; progress: a callable
    receiving the cost at every residual evaluation; nuisance: patterns of held-out views' own
    values (`views[3].exposure`, `views[*].lights[0].diffuse`) fitted per held-out view after
    the fit, the shared values held (calib.results.nuisance; a pattern that reaches a fitted
    view is refused before anything is fitted).

    Returns a Fit: problem, solution, start, diagnosis, images, outliers, holdout,
    holdout_images, holdout_nuisance, notes, failure, options, and the properties scene,
    values, state, success (help(calib.Fit), docs/api.md)."""
    nuisance = list(nuisance)
    wanted = nuisance_paths(scene, nuisance) if nuisance else {}
    prior, prior_name = prior_of(scene, prior)
    problem = setup(scene, list(free), list(tie), targets=targets, masks=masks, loss=loss,
                    reduce=False if full else None, dtype=dtype, prior=prior,
                    prior_weight=prior_weight)
    held = holdout_shots(problem)  # rendered with the fitted views, by one program
    check_gauge(scene, wanted, held)
    solution, start_values, note, images, held_images, found = solved(
        problem, held, solver, max_steps, start, outliers, progress)
    options = fit_options(free, tie, loss, full, dtype, prior_name, prior_weight, solver,
                          max_steps, start, outliers, profile, targets is not None, nuisance)
    result = concluded(solution, start_values, images, held, held_images, found,
                       [note] if note else [], options)
    if result.success:
        for i, paths in wanted.items():
            result.holdout_nuisance[i] = fit_nuisance(result.problem, result.state, i, paths,
                                                      solver, max_steps)
    return result


def prior_of(scene: Scene, prior) -> tuple:
    """(the prior State or None, its name for the record): "thesis" is the thesis' constants
    (`thesis_prior`); ValueError for another name."""
    if isinstance(prior, str):
        if prior not in PRIORS:
            raise ValueError(f"prior {prior!r}; valid: {', '.join(PRIORS)}")
        return thesis_prior(scene), prior
    return prior, None if prior is None else "state"


def fit_options(free, tie, loss, full, dtype, prior_name, prior_weight, solver, max_steps,
                start, outliers, profile, targets_given: bool, nuisance=()) -> dict:
    """The options a fit ran with, as its record keeps them (Fit.options)."""
    return {"free": list(free), "tie": list(tie), "loss": loss, "full": full,
            "dtype": str(np.dtype(dtype)), "prior": prior_name, "prior_weight": prior_weight,
            "solver": solver, "max_steps": max_steps,
            "start": start if isinstance(start, bool) else "values",
            "outliers": outliers, "profile": profile, "nuisance": list(nuisance),
            "targets": "given" if targets_given else "scene"}


def solved(problem: Problem, held: dict, solver: str, max_steps: int, start, outliers: bool,
           progress) -> tuple:
    """`fit`'s stages from the start to the last solve, for a prepared `problem` and the
    held-out views' Shots `held`: (solution, its start values, a note or None, the fitted
    images, {index: held-out image}, the Outliers or None). The later stages' programs
    compile on a background thread while the start scan runs; the outlier refit and the
    record start where the kept solve started."""
    compile_ahead(problem, solver, max_steps, progress=progress)
    images_ahead(problem, held)
    linearize_ahead(problem)
    start_values = start_of(problem, start)
    solve_from = lambda x: solve(problem, solver, max_steps, start=x, progress=progress)
    solution, start_values, note = best_of_starts(problem, solve_from(start_values),
                                                  start_values, solve_from)
    images, held_images = fitted_images(problem, solution.state, held)
    found = None
    if solution.success and outliers:
        found = find(solution, images)
        if found.excluded:
            solution = refit(solution, found, start_values, max_steps=max_steps,
                             progress=progress)
            images, held_images = fitted_images(solution.problem, solution.state, held)
    return solution, start_values, note, images, held_images, found


def checked(solution: Solution, images) -> tuple:
    """(the solution, why it is no fit or None): a converged solve that `degenerate` finds no
    fit is marked so (status "degenerate", not a success)."""
    failure = None if not solution.success else degenerate(solution.problem, solution.state,
                                                            images)
    if failure:
        solution = replace(solution, status="degenerate", success=False,
                           stages=solution.stages + [failure])
    return solution, failure


def start_of(problem: Problem, start) -> np.ndarray:
    """The physical start values `fit`'s `start` names: the shininess scan (True), the
    scene's values (False), or the given values."""
    if isinstance(start, bool):
        return initial_values(problem) if start else problem.params.start_values()
    return start


def concluded(solution, start, images, held: dict, held_images: dict, found, notes: list,
              options: dict) -> Fit:
    """The Fit of a finished solve: the check that it is a fit (`degenerate`), the diagnosis
    (with the profiles where options["profile"] and the solve converged), the codec's
    intervals for JPEG targets, the errors of the held-out views (`held`: their Shots,
    `held_images` their fitted images). images: the fitted views' images."""
    problem = solution.problem
    # (a solve that did not converge is diagnosed where it stopped; profiles there say little)
    solution, failure = checked(solution, images)
    diagnosis = diagnose(solution, images=images,
                         profile=options["profile"] and solution.success)
    result = Fit(problem, solution, np.asarray(start), diagnosis, images, found, notes=notes,
                 failure=failure, options=options)
    if result.success and any(codecs_of(problem)):     # JPEG targets: the codec's intervals
        result = with_codec_intervals(result)
    holdout_errors(result, held, held_images)
    return result


def holdout_errors(result: Fit, held: dict, held_images: dict) -> None:
    """Fill `result.holdout` and `holdout_images` from the held-out views' Shots `held` and
    their fitted images `held_images` ({scene view index: ...}), at the fitted exposures."""
    for i, image in held_images.items():
        target = load_target(result.scene, i)
        shown = target.display(float(result.state.views[i].exposure))
        covered = held[i].geometry.frags.coverage()
        result.holdout[i] = image_errors(image, shown, target.counted, covered)
        result.holdout_images[i] = image
