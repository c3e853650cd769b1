"""Whether a solver's end is a stationary point of the bounded least-squares problem.

optimistix calls a solve converged when an accepted step changed the values and the residual
little. After many rejected steps (LM on the kink that the reflection of
calib.problem.params puts on a bound an optimum would lie beyond) a tiny step is accepted and
passes that test wherever it is. The first-order conditions with bounds say more: no value
off its bound, nor one on it whose descent points into its range, may lower the cost alone.

    gain = one_value_gain(values, r, J, params.bounds())
    stationary(gain, cost, n_values)
"""

from __future__ import annotations

import numpy as np

NOT_STATIONARY = "not_stationary"   # the status of a "successful" end that is not stationary
STATIONARY = 1e-6   # the fraction of the cost one value alone may still remove at an optimum
AT_BOUND = 1e-9     # a value this close to a bound (a fraction of its range) is on it
EXACT = 1e-7        # a residual this small per observed value (RMS) is a target matched exactly


def one_value_gain(values: np.ndarray, r: np.ndarray, J: np.ndarray, bounds) -> float:
    """The most that one value alone, moved within its bounds, would lower Σr² by, by
    Gauss–Newton's model at `values` (n,): max_i (J_iᵀr)² / ‖J_i‖² over the values the
    gradient does not hold at a bound (a value on its bound whose descent points out of range
    counts 0). r (rows,), J (rows, n) ∂r/∂values; bounds: n (lo, hi) pairs (±inf where open).

    0 at a stationary point of the bounded problem (its first-order conditions): what
    `stationary` checks a solver's "successful" against."""
    values, r, J = (np.asarray(x, np.float64) for x in (values, r, J))
    lo, hi = (np.asarray(b, np.float64) for b in zip(*bounds))
    with np.errstate(invalid="ignore"):
        span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
        g = J.T @ r                          # ½ ∂Σr²/∂values
        held = ((values <= lo + AT_BOUND * span) & (g > 0)) | \
            ((values >= hi - AT_BOUND * span) & (g < 0))
    norm2 = np.sum(J * J, axis=0)
    gain = np.where(held | (norm2 <= 0), 0.0, g * g / np.where(norm2 > 0, norm2, 1.0))
    return float(np.max(gain, initial=0.0))


def stationary(gain: float, cost: float, n_values: int = 1) -> bool:
    """Whether an end whose `one_value_gain` is `gain` and whose Σr² (all rows, the reduced
    residual's constant included) is `cost`, over `n_values` observed values, is stationary:
    gain ≤ STATIONARY·cost, or the cost itself at the rounding of an exact match (RMS residual
    ≤ EXACT; there r is rounding, whose projection on one column need not vanish, and a gain
    is at most the cost)."""
    cost = max(cost, 0.0)
    return gain <= STATIONARY * cost or cost <= n_values * EXACT ** 2
