"""Many fits of one scene: noise trials, photos of one rig, starts from many points.

    fits = fit_many(scene, targets=[[trial] for trial in trials])     # one Fit per member
    fits = fit_many(scene, starts=np.stack([x0, x1, x2]))             # the scene's targets

Each member is the fit `calib.fit` makes of it (the same stages, the same Fit), with the work
that does not depend on its targets done once: the views are rasterized once, the held-out
views prepared once, and every solve of the members (their first solves, the other starts of a
free exposure, the refits without the outliers) runs through one compiled program, built per
batch size and kept (calib.batch.solve). The start scan, the fitted images and the diagnosis
run per member through the programs a single fit compiles (compiled once, run per member).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from model.scene import Scene

from ..fit import Fit, concluded, fit_options, prior_of, start_of
from ..problem.params import DEFAULT_FREE, State
from ..results.images import compile_ahead as images_ahead
from ..results.images import fitted_images, holdout_shots
from ..results.outliers import find, joined, without
from ..solve import SolveError
from ..solve.rows import linearize_ahead
from ..solve.multistart import best_of_starts
from ..solve.multistart import starts as other_starts
from . import members
from .budget import lockstep_within
from .solve import solve_ahead, solve_many


def lockstep_of(lockstep, n: int) -> int:
    """Members solved in lockstep: `lockstep`, or by default one on a CPU (members one after
    another in the program: a vmap of all members was no faster there and compiled about
    twice as long, docs/benchmarks.md) and all of them on an accelerator."""
    if lockstep is None:
        return 1 if jax.default_backend() == "cpu" else n
    if isinstance(lockstep, bool) or not isinstance(lockstep, int) or lockstep < 1:
        raise SolveError(f"lockstep = {lockstep!r}: must be an integer >= 1")
    return min(lockstep, n)


def fit_many(scene: Scene, free=DEFAULT_FREE, tie=(), *, targets=None, starts=None,
             masks=None, loss: str = "rgb", full: bool = False, dtype=jnp.float64,
             prior: State | str | None = None, prior_weight: float = 1e-2, solver: str = "lm",
             max_steps: int = 200, outliers: bool = True, profile: bool = True,
             lockstep: int | None = None) -> list[Fit]:
    """Fit N members of one scene; returns N Fits, member by member, each the Fit that
    `calib.fit(scene, free, tie, targets=targets[m], masks=masks[m], start=starts[m], ...)`
    returns (its values to the solver's rounding: 1e-6 relative or better).

    targets: a sequence over members, each what `fit`'s `targets` takes (per fitted view an
    (H, W, 3) array or an image path); None: every member fits the scene's own targets.
    starts: an (N, n) array of physical start values, one row per member (in the fit's value
    order, `problem.params`); None: each member's own shininess scan. masks: None (the
    scene's) or a sequence over members like targets. The other options are `fit`'s.

    Each member has its own status, steps and values: the solves run with optimistix's
    throw=False, so a member that fails or diverges returns its status and leaves the others'
    alone. lockstep: how many members the program solves at once (`jax.vmap`); default 1 on a
    CPU, all of them elsewhere. A vmapped while_loop runs until the slowest member of its
    group is done (the finished ones masked, still computed): each solve is bounded by
    `max_steps`, a member that runs out goes on with L-BFGS-B by itself, as a single fit
    does, and the refits are grouped by the steps their first solves took.

    Refused before anything is read: a member whose target or mask differs in size from the
    viewport (FitError naming the member), a batch whose results would not fit in memory
    (BudgetError with the estimate and the limit; fewer members are solved at once where
    the lockstep group would not). Refused before any solve: starts of the wrong shape
    (SolveError), a target calib.fit refuses (FitError naming the member)."""
    n = members.count(targets, starts)
    targets_m = members.per_member(targets, n, "targets")
    masks_m = members.per_member(masks, n, "masks")
    view_ids = tuple(i for i, v in enumerate(scene.views) if not v.holdout)
    held_ids = [i for i, v in enumerate(scene.views) if v.holdout and v.target is not None]
    members.check_sizes(scene, view_ids, targets_m, masks_m)
    per_pixel = full or loss != "rgb" or scene.shade_model == "phong" or any(
        "exposure" in f for f in free)
    width = lockstep_within(scene, n, lockstep_of(lockstep, n), len(view_ids),
                            len(held_ids), per_pixel)
    prior_state, prior_name = prior_of(scene, prior)
    base = members.base_problem(scene, targets_m[0], masks_m[0], free=list(free),
                                tie=list(tie), loss=loss, reduce=False if full else None,
                                dtype=dtype, prior=prior_state, prior_weight=prior_weight)
    problems = [base] + [members.problem_of(base, targets_m[m], masks_m[m], m)
                         for m in range(1, n)]
    given = members.check_starts(starts, n, base.params.size)
    held = holdout_shots(base)
    solve_args = dict(solver=solver, max_steps=max_steps, lockstep=width, capacity=n)
    solve_ahead(problems, **solve_args)   # compiles while the start scans run
    images_ahead(base, held)
    linearize_ahead(base)
    start_values = [start_of(p, True) if given is None else given[m]
                    for m, p in enumerate(problems)]
    solutions, start_values, notes = _first_solves(problems, start_values, solve_args)
    images = [fitted_images(s.problem, s.state, held) for s in solutions]
    found = [find(s, im[0]) if s.success and outliers else None
             for s, im in zip(solutions, images)]
    redo = sorted((m for m in range(n) if found[m] is not None and found[m].excluded),
                  key=lambda m: solutions[m].steps)   # lockstep groups of like difficulty
    again = solve_many([without(solutions[m], found[m]) for m in redo],
                       [start_values[m] for m in redo], **solve_args) if redo else []
    for m, a in zip(redo, again):
        solutions[m] = joined(solutions[m], a)
        images[m] = fitted_images(a.problem, a.state, held)
    options = fit_options(free, tie, loss, full, dtype, prior_name, prior_weight, solver,
                          max_steps, True if given is None else "values", outliers, profile,
                          targets is not None)
    return [concluded(s, x, im[0], held, im[1], f, note, options)
            for s, x, im, f, note in zip(solutions, start_values, images, found, notes)]


def _first_solves(problems: list, start_values: list, solve_args: dict) -> tuple:
    """(Solutions, starts kept, notes) per member: its solve from its start and, where an
    exposure is free, from the other starts (calib.solve.multistart), all in one batch of
    solves; the lowest cost kept as a single fit keeps it."""
    rows = [(m, x) for m, (p, s) in enumerate(zip(problems, start_values))
            for x in [np.asarray(s, np.float64)] + other_starts(p.params, s)]
    solved = solve_many([problems[m] for m, _ in rows], [x for _, x in rows], **solve_args)
    by_member: dict = {}
    for (m, _), solution in zip(rows, solved):
        by_member.setdefault(m, []).append(solution)
    out, kept, notes = [], [], []
    for m, problem in enumerate(problems):
        first, *others = by_member[m]
        more = iter(others)
        best, start, note = best_of_starts(problem, first, start_values[m], lambda _: next(more))
        out.append(best)
        kept.append(start)
        notes.append([note] if note else [])
    return out, kept, notes
