"""Whether a solver's end is a stationary point of the bounded least-squares problem.

optimistix calls a solve converged when an accepted step changed the values and the residual
little. After many rejected steps (LM on the kink that the reflection of
calib.problem.params puts on a bound an optimum would lie beyond) a tiny step is accepted and
passes that test wherever it is. The first-order conditions with bounds say more: no value
off its bound, nor one on it whose descent points into its range, may lower the cost alone.

    gain = one_value_gain(values, r, J, params.bounds())
    stationary(gain, cost, n_values)

Gauss–Newton's model is the cost's only where the residual is smooth. A vertex color a hair
above 1 is clamped, so its derivative is 0 on that side and not on the other, and an optimum
can sit on such a kink (the fit brightens a highlight until a vertex saturates). There the
model promises a gain that any step, however short, loses. `trials` lists steps to try on
the cost itself: each value the model would move, alone, and the Gauss–Newton and steepest
descent steps of all values, each at its full length and ever shorter; `realized_gain` says
what the best of them removed.

    gain = realized_gain(costs(trials(values, r, J, bounds)), cost)
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..problem.residual import rows as plain_rows
from .programs import compiled
from .rows import Config, config

NOT_STATIONARY = "not_stationary"   # the status of a "successful" end that is not stationary
STATIONARY = 1e-6   # the fraction of the cost one value alone may still remove at an optimum
AT_BOUND = 1e-9     # a value this close to a bound (a fraction of its range) is on it
EXACT = 1e-7        # a residual this small per observed value (RMS) is a target matched exactly
FRACTIONS = 4.0 ** -np.arange(8)    # a trial step's lengths: the model's, then 1/4 ... 1/16384


def one_value_gain(values: np.ndarray, r: np.ndarray, J: np.ndarray, bounds) -> float:
    """The most that one value alone, moved within its bounds, would lower Σr² by, by
    Gauss–Newton's model at `values` (n,): max_i (J_iᵀr)² / ‖J_i‖² over the values the
    gradient does not hold at a bound (a value on its bound whose descent points out of range
    counts 0). r (rows,), J (rows, n) ∂r/∂values; bounds: n (lo, hi) pairs (±inf where open).

    0 at a stationary point of the bounded problem (its first-order conditions): what
    `stationary` checks a solver's "successful" against."""
    values, r, J = (np.asarray(x, np.float64) for x in (values, r, J))
    g = J.T @ r                              # ½ ∂Σr²/∂values
    held = _held(values, g, bounds)
    norm2 = np.sum(J * J, axis=0)
    gain = np.where(held | (norm2 <= 0), 0.0, g * g / np.where(norm2 > 0, norm2, 1.0))
    return float(np.max(gain, initial=0.0))


def _held(values: np.ndarray, g: np.ndarray, bounds) -> np.ndarray:
    """(n,) bool: the values on a bound whose descent (-g, g = ½ ∂Σr²/∂values) points out of
    range, which the bound holds where they are."""
    lo, hi = (np.asarray(b, np.float64) for b in zip(*bounds))
    with np.errstate(invalid="ignore"):
        span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
        return ((values <= lo + AT_BOUND * span) & (g > 0)) | \
            ((values >= hi - AT_BOUND * span) & (g < 0))


def stationary(gain: float, cost: float, n_values: int = 1) -> bool:
    """Whether an end whose `one_value_gain` is `gain` and whose Σr² (all rows, the reduced
    residual's constant included) is `cost`, over `n_values` observed values, is stationary:
    gain ≤ STATIONARY·cost, or the cost itself at the rounding of an exact match (RMS residual
    ≤ EXACT; there r is rounding, whose projection on one column need not vanish, and a gain
    is at most the cost)."""
    cost = max(cost, 0.0)
    return gain <= STATIONARY * cost or cost <= n_values * EXACT ** 2


def _moves(values: np.ndarray, r: np.ndarray, J: np.ndarray, bounds) -> list[np.ndarray]:
    """The directions `trials` tries (each its model-optimal length): every value that the
    gradient does not hold on a bound, alone; then the Gauss–Newton step and steepest descent
    over those values together."""
    g = J.T @ r
    free = ~_held(values, g, bounds) & (np.sum(J * J, axis=0) > 0) & (g != 0)
    moves = []
    for i in np.flatnonzero(free):
        d = np.zeros_like(values)
        d[i] = -g[i] / np.sum(J[:, i] ** 2)
        moves.append(d)
    if free.any():
        d = np.zeros_like(values)
        d[free] = np.linalg.lstsq(J[:, free], -r, rcond=None)[0]
        moves.append(d)
        d = np.where(free, -g, 0.0)
        Jd = J @ d
        moves.append(d * (d @ d) / max(Jd @ Jd, np.finfo(float).tiny))
    return moves


def trials(values, r, J, bounds) -> np.ndarray:
    """(m, n) values to try on the cost at a "successful" end the model calls not stationary:
    row 0 `values` itself, then each of `_moves` at every length of FRACTIONS, kept inside
    the bounds. r (rows,), J (rows, n) as in `one_value_gain`."""
    values, r, J = (np.asarray(x, np.float64) for x in (values, r, J))
    lo, hi = (np.asarray(b, np.float64) for b in zip(*bounds))
    steps = [values] + [np.clip(values + f * d, lo, hi) for d in _moves(values, r, J, bounds)
                        for f in FRACTIONS]
    return np.stack(steps)


def realized_gain(costs: np.ndarray, const: float = 0.0) -> tuple[float, float]:
    """(the most that one of the `trials` lowered Σr² by (0 if none did), the cost at row 0,
    `const` added): costs (m,) the trials' Σr² without the reduced residual's constant."""
    costs = np.asarray(costs, np.float64)
    if not np.all(np.isfinite(costs)):
        costs = np.where(np.isfinite(costs), costs, np.inf)
    return max(float(costs[0] - costs.min()), 0.0), float(costs[0]) + const


KINK = (" (on a kink: the linear model, one-sided where a vertex color sits on its clamp, "
        "promised a gain that no step tried on the cost itself gives)")


def _trial_costs(cfg: Config, candidates: jax.Array, data) -> jax.Array:
    """(m,) Σr² at each row of `candidates` (m, n), one after another (one's memory). Not
    `run_once`: its hundreds of residuals run 0.19 s unoptimized against 0.03–0.05 s
    (the thesis frame at 512², 409 trials), more than the 0.22 s of compile it saves, and a
    process with a cache folder pays only the run."""
    return jax.lax.map(lambda v: jnp.sum(plain_rows(cfg.spec, v, data) ** 2), candidates)


def on_kink(problem, values, r, J) -> bool:
    """Whether an end that Gauss–Newton's model at `values` calls not stationary is
    stationary on the cost itself: no step of calib.solve.stationary.trials lowers Σr² by
    more than that test allows. One program per problem shape: the trials are padded to
    their most (every value alone, two joint steps), each at every length."""
    t = trials(values, r, J, problem.params.bounds())
    most = (problem.params.size + 2) * len(FRACTIONS) + 1
    t = np.concatenate([t, np.repeat(t[:1], most - len(t), axis=0)])
    x, data = jnp.asarray(t, problem.dtype), problem.data
    costs = compiled(_trial_costs, config(problem), x, data)(x, data)
    gain, cost = realized_gain(np.asarray(costs), problem.const)
    return stationary(gain, cost, problem.n_values)
