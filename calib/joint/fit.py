"""One fit over several scene files: the values they share (the rig, the lights, the light
model, a material two files name alike) are one value, fitted to every file's targets at once.

    joint = fit_joint([load_scene(a), load_scene(b)], free=["rig.factors",
                                                            "materials.*.diffuse"])
    joint.values, joint.diagnosis          # the joint vector, its uncertainty
    joint.parts[k]                         # file k's calib.Fit: its values, images, held-out
                                           # errors, as `calib fit` records a fit

The files' views are numbered one after another (`views[N]` patterns count them so; file k's
view j is `joint.merged.offsets[k] + j`), each file keeps its own viewport, mesh, shading and
targets, and a pattern need only match in some file. The steps are `calib.fit`'s (start scan,
solve, outliers left out and solved again, diagnosis) on the joint problem; each part is the
joint fit seen from one file: its values, standard errors and intervals are the joint's (what
every file's images say together), its image errors its own views'.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ..fit import Fit, Solved, checked, fit_options, holdout_errors, solved
from ..problem.gauge import check_exposure_gauge
from ..problem.params import DEFAULT_FREE, select
from ..problem.problem import (Problem, check_exposed, generic_flags, prepare_views,
                               reduction)
from ..problem.targets import FitError
from ..results.diagnosis import Diagnosis, diagnose
from ..results.images import fitted_images, holdout_shots
from ..results.outliers import Outliers
from ..solve.least_squares import Solution
from model.budget import check_view

from .merge import Merged, merge, name_of, part_params, part_state


@dataclass(slots=True)
class JointFit(Solved):
    """A finished joint fit: `merged` (the files, their joint State, where each file's views
    start), problem, solution, start, diagnosis, images, outliers, notes, failure, options as
    a calib.Fit has them for the joint vector, and `parts`: per file, its calib.Fit."""

    merged: Merged
    problem: Problem
    solution: Solution
    start: np.ndarray
    diagnosis: Diagnosis
    images: list
    outliers: Outliers | None = None
    notes: list = field(default_factory=list)
    failure: str | None = None
    options: dict = field(default_factory=dict)
    parts: tuple = ()


def setup_joint(scenes, free, tie=(), loss: str = "rgb", reduce: bool | None = None,
                dtype=jnp.float64) -> tuple[Problem, Merged, list[str]]:
    """(the Problem of every file's fitted views at once, the Merged files, notes): a joint
    fit's `calib.setup`. JointError where the files disagree on a value the fit holds."""
    if len(scenes) < 2:
        raise FitError("a joint fit takes two or more scene files")
    merged = merge(scenes)
    state = merged.state
    held = frozenset(o + j for s, o in zip(scenes, merged.offsets)
                     for j, v in enumerate(s.views) if v.holdout)
    params = select(state, list(free), list(tie), held)
    notes = merged.check(params)
    exposed = {p.owner for g in params.groups for p in g.paths if p.kind == "view"}
    reduce = reduction(scenes, loss, exposed, reduce)
    keep = generic_flags(params, state)
    fitted = [(s, j) for s in scenes for j, v in enumerate(s.views) if not v.holdout]
    if not fitted:
        raise FitError("every view of every file is held out; at least one must be fitted")
    mean_weight = float(np.mean([s.views[j].weight for s, j in fitted]))
    views, targets, ids = [], [], []
    for scene, offset in zip(scenes, merged.offsets):
        check_exposed(scene, exposed, offset)
        mine = [j for j, v in enumerate(scene.views) if not v.holdout]
        check_view(scene.width, scene.height, len(scene.mesh.triangles), "fit", len(mine),
                   scene.path)
        v, t, shown = prepare_views(scene, state, keep, exposed, mean_weight=mean_weight,
                                    offset=offset)
        check_exposure_gauge(scene, state, params, shown)
        views += v
        targets += t
        ids += [offset + j for j in mine]
    problem = Problem(scenes[0], params, tuple(views), tuple(targets), tuple(ids), loss,
                      reduce, dtype)
    return problem, merged, notes


def fit_joint(scenes, free=DEFAULT_FREE, tie=(), *, loss: str = "rgb", full: bool = False,
              dtype=jnp.float64, solver: str = "lm", max_steps: int = 200,
              start: bool | np.ndarray = True, outliers: bool = True, profile: bool = True,
              progress=None) -> JointFit:
    """Fit the values matching `free` (and `tie`) of every scene in `scenes` at once, to all
    their targets; the options are `calib.fit`'s. Returns a JointFit (its `parts`: one
    calib.Fit per file)."""
    problem, merged, notes = setup_joint(list(scenes), free, tie, loss,
                                         False if full else None, dtype)
    solution, start_values, note, images, _, found = solved(problem, {}, solver, max_steps,
                                                            start, outliers, progress)
    notes += [note] if note else []
    solution, failure = checked(solution, images)
    diagnosis = diagnose(solution, images=images, profile=profile and solution.success)
    options = fit_options(free, tie, loss, full, dtype, None, 1e-2, solver, max_steps, start,
                          outliers, profile, False)
    options["joint"] = [name_of(s) for s in merged.scenes]
    joint = JointFit(merged, solution.problem, solution, np.asarray(start_values), diagnosis,
                     images, found, notes, failure, options)
    joint.parts = tuple(_part(joint, k) for k in range(len(merged.scenes)))
    return joint


def _part(joint: JointFit, k: int) -> Fit:
    """File k's calib.Fit of a joint fit: the groups that reach it, its views (indices its
    own), the joint's values, uncertainty and status, its own image and held-out errors."""
    scene, offset = joint.merged.scenes[k], joint.merged.offsets[k]
    problem, solution = joint.problem, joint.solution
    params, comps = part_params(problem.params, scene, offset)
    mine = [n for n, i in enumerate(problem.view_ids) if joint.merged.scene_of(i) == k]
    local = lambda v: eqx.tree_at(lambda x: x.index, v, np.int32(int(v.index) - offset))
    part = replace(problem, scene=scene, params=params,
                   views=tuple(local(problem.views[n]) for n in mine),
                   targets=tuple(problem.targets[n] for n in mine),
                   view_ids=tuple(problem.view_ids[n] - offset for n in mine))
    state = part_state(solution.state, scene, offset)
    sol = replace(solution, problem=part, values=solution.values[comps], state=state,
                  linearized=None)
    held = holdout_shots(part)
    images, held_images = fitted_images(part, state, held)
    result = Fit(part, sol, joint.start[comps], _restricted(joint.diagnosis, comps,
                                                             params.labels(), mine),
                 images, notes=list(joint.notes), failure=joint.failure,
                 options=dict(joint.options))
    holdout_errors(result, held, held_images)
    return result


def _restricted(d: Diagnosis, comps: np.ndarray, labels: list, views: list) -> Diagnosis:
    """The joint diagnosis `d` on value components `comps` (named `labels` in their file) and
    fitted views `views` (positions in the joint's fitted views)."""
    rename = dict(zip((d.labels[c] for c in comps), labels))
    keep = lambda names: [rename[n] for n in names if n in rename]
    gauges = [{**g, "combination": [[rename.get(n, n), w] for n, w in g["combination"]]}
              for g in d.unidentified if any(n in rename for n, _ in g["combination"])]
    return replace(d, labels=list(labels), values=d.values[comps], stderr=d.stderr[comps],
                   ci_low=d.ci_low[comps], ci_high=d.ci_high[comps],
                   identified=d.identified[comps], unidentified=gauges,
                   no_effect=keep(d.no_effect), views=[d.views[n] for n in views],
                   flat=keep(d.flat), profiles={rename[n]: v for n, v in d.profiles.items()
                                                if n in rename},
                   at_bound=keep(d.at_bound))
