"""Several starts along a value whose cost has more than one basin: a free exposure.

A linear target's exposure changes which of its highlights clip: the cost along it can have a
basin per clipping pattern, and a solve settles in the one it starts in (on a steel reference
a fit started at the file's exposure stopped at 5.05 with RMSE 15.8/255, while one started at
8 ends at 8 with 12.3). Where an exposure is free, the solve is run again from the start with
every free exposure scaled by each of FACTORS; the compiled solve is the same program (same
shapes), so each costs only its run. The lowest cost is kept, and where starts end at values
that differ beyond their tolerance, the Solution's stages say that the answer depends on the
start.

    best, kept_start, note = best_of_starts(problem, first, start, solve_from)
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

FACTORS = (0.5, 2.0)
SAME = 1e-3     # relative difference of two ends' values below which they are one basin


def exposure_columns(params) -> np.ndarray:
    """Indices of the value vector that are views' exposures."""
    cols = [s.start for g, s in params.slices() if g.paths[0].kind == "view"]
    return np.asarray(cols, int)


def starts(params, start: np.ndarray, factors=FACTORS) -> list[np.ndarray]:
    """`start` with every free exposure scaled by each of `factors` (none without one)."""
    cols = exposure_columns(params)
    if not len(cols):
        return []
    out = []
    for f in factors:
        x = np.array(start, np.float64)
        x[cols] *= f
        out.append(x)
    return out


def best_of_starts(problem, first, start: np.ndarray, solve_from):
    """(the Solution of lowest cost among `first` (from `start`) and `solve_from(x)` for each
    of `starts`, the start it came from, a note or None): the note names the ends where they
    differ."""
    others = starts(problem.params, start)
    if not others:
        return first, start, None
    cols = exposure_columns(problem.params)
    runs = [(start, first)] + [(x, solve_from(x)) for x in others]
    ok = [(x, s) for x, s in runs if s.success] or runs
    best_x, best = min(ok, key=lambda r: r[1].cost)
    scale = np.maximum(np.abs(best.values), 1e-12)
    apart = [s for _, s in ok if np.max(np.abs(s.values - best.values) / scale) > SAME]
    ends = "; ".join(f"exposure {x[cols][0]:.4g} -> {s.values[cols][0]:.4g} (cost {s.cost:.6g}"
                     f"{'' if s.success else ', ' + s.status})" for x, s in runs)
    note = None
    if apart:
        note = (f"the answer depends on the start: {len(runs)} starts of the exposure ended "
                f"apart ({ends}); the lowest cost is kept")
    stage = f"multi-start over the exposure: {ends}; kept the start at {best_x[cols][0]:.4g}"
    return replace(best, compile_s=sum(s.compile_s for _, s in runs),
                   run_s=sum(s.run_s for _, s in runs),
                   stages=best.stages + [stage]), best_x, note
