"""An optimum on a kink of the cost: a vertex color a hair above 1 is clamped, so the residual's
derivative there is one-sided. Gauss–Newton's model, taken on the saturated side, promises a
gain that any step loses (it crosses to the other side), and the fit used to call such an end
"not stationary" and then "failed". The steel reference on the fitted rig, subdivided, ends
so. The end is judged by the cost itself, here by finite differences."""

import re
from pathlib import Path

import numpy as np
import pytest

from calib import DEFAULT_FREE, setup
from calib.solve.least_squares import solve
from calib.solve.rows import linearize
from calib.solve.stationary import STATIONARY, one_value_gain, realized_gain, trials
from model import loads_scene

FOLDER = Path(__file__).resolve().parents[1] / "examples" / "references" / "steel"


def _kinked(x: np.ndarray) -> np.ndarray:
    """A residual of two values with a clamp: r0 = min(x0, 1) - 1.5 pulls x0 up to 1 and no
    further, r1 = x0 - 0.6 + x1 pulls it down, r2 = x1 - 0.1. Its minimum is on the kink:
    x0 = 1, x1 = -0.15 (the best x1 there), where the cost falls toward x0 = 1 from either
    side."""
    return np.array([min(x[0], 1.0) - 1.5, x[0] - 0.6 + x[1], x[1] - 0.1])


def _jacobian(x: np.ndarray) -> np.ndarray:
    """∂r/∂x as a forward-mode derivative takes it: 0 for min(x0, 1) at x0 >= 1."""
    return np.array([[float(x[0] < 1.0), 0.0], [1.0, 1.0], [0.0, 1.0]])


def _gains(x):
    r, J = _kinked(x), _jacobian(x)
    bounds = [(0.0, 2.0), (-1.0, 1.0)]
    costs = [float(np.sum(_kinked(t) ** 2)) for t in trials(x, r, J, bounds)]
    return one_value_gain(x, r, J, bounds), realized_gain(np.array(costs))


def test_the_trials_tell_a_kink_from_a_slope():
    """At the minimum on the kink the model, on the clamped side, promises a gain and no
    trial realizes it; beside it (x1 off its best) the trials lower the cost as the model
    says."""
    model, (realized, cost) = _gains(np.array([1.0 + 1e-12, -0.15]))
    assert model > 0.01 * cost and realized <= STATIONARY * cost
    model, (realized, cost) = _gains(np.array([1.0 + 1e-12, 0.3]))
    assert realized > 0.5 * model > STATIONARY * cost


# where a fit of that scene (calib.fit, its shininess scan's start) ended in one process:
# LM from here ends on the kink again
END = [0.4911887316, 0.4806171425, 0.4588552612, 0.0294538357, 0.0203954103, 0.0072113714,
       0.8877438660, 0.8863424749, 0.8557308625, 25.6224535818]


@pytest.fixture(scope="module")
def steel():
    """The steel reference on the fitted rig (pbr_fitted) with every object subdivided 4x,
    solved from END: an optimum with a vertex on its clamp. (Whether a fit from the scan's
    start lands exactly on the kink depends on the last bits of its arithmetic.)"""
    text = (FOLDER / "scene.toml").read_text()
    text = re.sub(r'\[rig\]\npreset = "thesis"', '[rig]\npreset = "pbr_fitted"', text)
    text = text.replace('preset = "steel"', 'preset = "pbr_fitted_steel"')
    text = text.replace('material = "steel"', 'material = "steel"\nsubdivide = 4')
    problem = setup(loads_scene(text, FOLDER, name=str(FOLDER / "scene.toml")), DEFAULT_FREE)
    return solve(problem, start=np.array(END))


def test_a_fit_ending_on_a_kink_is_successful_and_a_minimum(steel):
    """The solve says successful and where: the model at its end would lower the cost by moving
    one value alone, but finite differences of the cost (each value ±1e-4 of its range, and
    ±1e-6) find nothing lower."""
    assert steel.success and steel.status == "successful", steel.stages
    assert "on a kink" in " ".join(steel.stages)
    problem, v = steel.problem, steel.values
    r, J = linearize(problem, v)
    base = float(r @ r)
    assert one_value_gain(v, r, J, problem.params.bounds()) > STATIONARY * (base + problem.const)
    for i, (lo, hi) in enumerate(problem.params.bounds()):
        span = hi - lo if np.isfinite(hi - lo) else max(abs(v[i]), 1.0)
        for h in (1e-4 * span, 1e-6 * span):
            for step in (-h, h):
                w = v.copy()
                w[i] = np.clip(w[i] + step, lo, hi)
                rw, _ = linearize(problem, w)
                assert float(rw @ rw) >= base - STATIONARY * (base + problem.const), (i, step)
