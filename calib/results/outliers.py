"""Pixels no parameter value explains, and the fit without them.

A target can hold pixels that no lighting reproduces: a depth fight that Mesa's z-buffer
settles the other way (the thesis' far/near of 10⁷ leaves the 24-bit depth buffer almost no
resolution), an object the scene lacks, a speckle. Under the quadratic loss a handful of them
can carry most of the cost: in the thesis frame at 512², 23 such pixels (0.01%) hold 70% of
the cost at the true values, and they pull the values the images fix only weakly.

`find` marks them from the fitted image: counted pixels whose largest channel error exceeds
max(K · s, FLOOR), with s = 1.4826 × the median of that error over the counted pixels (a
scale of the noise that the outliers themselves do not inflate). On a noise-free 8-bit target
s is the quantization's and FLOOR (3/255) decides. `refit` fits again without them, from the
first fit's start; when more than MAX_FRACTION of the pixels would go, the model rather than
some pixels is wrong, and nothing is left out.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..solve import solve

K, FLOOR, MAX_FRACTION = 6.0, 3.0 / 255, 0.02


@dataclass
class Outliers:
    """masks: per view (H, W) bool, the pixels left out; threshold: on |fit − target| (0–1);
    pixels: how many; fraction: of the counted pixels; excluded: whether the refit left them
    out (False when they are more than MAX_FRACTION)."""

    masks: list
    threshold: float
    pixels: int
    fraction: float
    excluded: bool


def find(result, images, k: float = K, floor: float = FLOOR) -> Outliers:
    """The counted pixels of `result`'s views that the fit cannot explain; `images`: the
    fitted images (H, W, 3), one per fitted view (calib.results.images)."""
    problem = result.problem
    errors = [np.abs(img - t.display(problem.exposure(i, result.state))).max(-1)
              for i, (img, t) in enumerate(zip(images, problem.targets))]
    counted = np.concatenate([e[c] for e, c in zip(errors, problem.counted)])
    scale = 1.4826 * float(np.median(counted))
    threshold = max(k * scale, floor)
    masks = [(e > threshold) & c for e, c in zip(errors, problem.counted)]
    pixels = int(sum(m.sum() for m in masks))
    fraction = pixels / max(len(counted), 1)
    return Outliers(masks, threshold, pixels, fraction, 0 < pixels and fraction <= MAX_FRACTION)


def refit(result, outliers: Outliers, start=None, **solve_args):
    """`result`'s fit again without the outlier pixels (or `result` itself when nothing is to
    be left out), from `start`: give the first fit's start. Restarted at its own optimum, a
    weakly determined fit can creep along the valley for hundreds of steps; from the same start
    it reuses the compiled solve and takes about as many steps as the first fit. The result
    counts both solves: their steps, seconds and cost histories. solve_args: as for
    `calib.solve.least_squares`."""
    if not outliers.excluded:
        return result
    return joined(result, solve(without(result, outliers), result.solver, start=start,
                                **solve_args))


def without(result, outliers: Outliers):
    """`result`'s Problem counting none of the `outliers`' pixels."""
    problem = result.problem
    return problem.with_targets(counted=[c & ~m for c, m in zip(problem.counted,
                                                                outliers.masks)])


def joined(result, again):
    """The Solution `again` (the refit) counting `result`'s solve too: steps, seconds, cost
    histories and stages."""
    return replace(again, steps=result.steps + again.steps,
                   compile_s=result.compile_s + again.compile_s,
                   run_s=result.run_s + again.run_s, history=result.history + again.history,
                   stages=result.stages + ["without the outliers"] + again.stages)
