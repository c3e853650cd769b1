"""Fit robustness: from random starts inside the bounds, identifiable fits reach one optimum.

The experiment (experiments/robustness.py, docs/experiments.md) runs 100 starts per case at
full size; here the two identifiable cases run at a smaller viewport with the same 100 starts
each (about 30 s in all on a 2-core box) and the same floor: at least 95% of the starts reach
the best run's optimum (cost within 1e-6 relative, every value within 1e-3·max(1, |v|)), one
compiled solve serves them all, and that optimum is the truth up to what 8-bit rounding of
the target moves it.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "experiments"))

import robustness

N_STARTS = 100
FLOOR = 0.95


@pytest.mark.parametrize("case, size, truth_tol", [("spot", (64, 48), 0.03),
                                                   ("highlight", (48, 48), 0.05)])
def test_random_starts_reach_one_optimum(case, size, truth_tol):
    r = robustness.study(case, N_STARTS, seed=1, size=size)
    assert r["same_optimum"] >= FLOOR, (r["same_optimum"], r["first_misses"])
    assert r["converged"] >= FLOOR
    assert r["compiles"] <= 1  # every start reuses the one compiled solve
    # the common optimum is the truth, up to 8-bit rounding of the target (relative for the
    # shininess, absolute for colors)
    best, truth = np.array(r["best"]), np.array(r["truth"])
    err = np.abs(best - truth) / np.maximum(1.0, np.abs(truth))
    assert err.max() <= truth_tol, dict(zip(r["labels"], err.round(4)))


def test_same_optimum_criterion():
    values = np.array([[0.5, 24.0], [0.5004, 24.01], [0.5, 30.0], [0.6, 24.0]])
    costs = np.array([1.0, 1.0 + 1e-7, 1.0, 1.5])
    ok, best = robustness.same_optimum(values, costs)
    assert ok.tolist() == [True, True, False, False]
    assert best.tolist() == [0.5, 24.0]


def test_random_starts_lie_inside_the_bounds():
    problem, _ = robustness.make_problem(robustness.with_size(robustness.HIGHLIGHT, 16, 16),
                                         robustness.ALL)
    starts = robustness.random_starts(problem, 200, seed=3)
    b = np.array(problem.params.bounds())
    assert np.all((starts >= b[:, 0]) & (starts <= b[:, 1]))
    assert starts[:, -1].max() > 64  # shininess drawn over all of [0, 128]
