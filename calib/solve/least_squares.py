"""The solve: one compiled optimistix least-squares solve over the unconstrained vector `u`
(calib.problem.params), with derivatives by column groups (calib.solve.jacobian).

    solution = solve(problem, solver="lm", start=initial_values(problem))

The whole solve is one program (Marquardt's column scaling at the start, the iterations, the
costs), compiled once per static configuration and argument shapes and kept across processes
with a cache folder (calib.solve.programs); compile and run times are reported apart.
"""

from __future__ import annotations

import itertools
import threading
import time
from dataclasses import dataclass, field, replace

import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from ..problem.params import Params, State
from .descent import GroupedDampedNewton
from .jacobian import seeds
from .programs import ahead, compiled, run_once
from .rows import Config, config, linearize, rows, structure_of
from .solvers import SOLVERS, method
from .stationary import KINK, NOT_STATIONARY, on_kink, one_value_gain, stationary


class SolveError(ValueError):
    """A solve that cannot start: an unknown solver or a bad option."""


@dataclass
class Solution:
    """values (n,) physical fitted values, in `problem.params` order; state: the fitted State;
    history: the cost at every residual evaluation (when progress was asked for); stages: what
    each solver did (one, or LM then BFGS: see `solve`); linearized: the residual and its
    Jacobian at `values` where the solve took them (the diagnosis needs them too)."""

    problem: object
    values: np.ndarray
    state: State
    status: str
    success: bool
    steps: int
    compile_s: float
    run_s: float
    cost: float
    start_cost: float
    solver: str
    history: list = field(default_factory=list)
    stages: list = field(default_factory=list)
    linearized: tuple | None = None   # (r (rows,), J (rows, n)) at `values`, where known


RESULT_NAMES = ("successful", "max_steps_reached", "nonlinear_divergence", "singular",
                "nonlinear_max_steps_reached", "breakdown", "stagnation", "nonfinite",
                "nonfinite_input", "conlim")
RESULT_NAMES = tuple(n for n in RESULT_NAMES if hasattr(optx.RESULTS, n))

# progress sinks of the solves running now, by token: the compiled program calls back with
# its token and the cost, which reaches the sink its caller passed (re-entrant, thread-safe)
_SINKS: dict[int, object] = {}
_TOKENS = itertools.count(1)
_LOCK = threading.Lock()


def _report(token, cost) -> None:
    sink = _SINKS.get(int(token))
    if sink is not None:
        sink(float(cost))


def fit_program(static: tuple, u0: jax.Array, norms: jax.Array, data, token: jax.Array) -> tuple:
    """The solve as one program: Marquardt's column scaling at u0 (from `norms` (n,), the
    column norms of ∂rows/∂values there: `start_scale`), then the optimistix solve on
    x = u / scale. Returns (u, result code (index into RESULT_NAMES; len = failed), steps).
    The Jacobians at the start and at the end are taken by `linearize`'s program, which the
    diagnosis runs anyway: in here they would make the program that compiles longest longer
    (by some 40%)."""
    cfg, solver, max_steps, rtol, atol, progress = static
    params = Params(data[1], cfg.spec.groups)
    # the rows' classes (from data only) once, not at every linearization inside the loop
    structure = None if cfg.colors is None else structure_of(cfg, data)

    def rows_u(u):
        return rows(cfg, params.values(u), data, structure)

    # the solver then sees columns of unit norm at the start: its damping treats a shininess
    # and a color alike
    # (the values are elementwise in u: ∂rows/∂u = ∂rows/∂values · diag(∂values/∂u))
    dv_du = jax.jvp(params.values, (u0,), (jnp.ones_like(u0),))[1]
    norms = norms * jnp.abs(dv_du)
    live = norms > 1e-12 * jnp.maximum(norms.max(), 1e-300)
    scale = jnp.where(live, 1.0 / jnp.where(live, norms, 1.0), 1.0).astype(u0.dtype)

    def fn(x, _):
        r = rows_u(x * scale)
        if progress:
            jax.debug.callback(_report, token, jnp.sum(r * r))
        return r

    descent = None
    if solver == "lm" and structure is not None:  # LM's JᵀJ from the grouped columns
        unit, P = structure
        descent = GroupedDampedNewton(jnp.asarray(seeds(cfg.colors)), unit,
                                      jnp.asarray(P))
    sol = optx.least_squares(fn, method(solver, rtol, atol, descent), u0 / scale,
                             max_steps=max_steps, throw=False)
    found = jnp.stack([sol.result == getattr(optx.RESULTS, n) for n in RESULT_NAMES])
    code = jnp.where(found.any(), jnp.argmax(found), len(RESULT_NAMES))
    return sol.value * scale, code, sol.stats["num_steps"]


def start_scale(problem, u0) -> tuple[jax.Array, float]:
    """(the column norms (n,) of ∂rows/∂values at the start u0, as `fit_program` takes them;
    Σr² there, the reduced residual's constant left out)."""
    values = problem.params.values(np.asarray(u0, np.float64))
    r, J = linearize(problem, values)
    return jnp.asarray(np.linalg.norm(J, axis=0), problem.dtype), float(r @ r)


MAX_STEPS = ("max_steps_reached", "nonlinear_max_steps_reached")
POLISH = 4
"""L-BFGS-B's iteration limit in the polish, in multiples of `max_steps`. An iteration costs a
gradient, a fraction of an LM step's Jacobian, and a quasi-Newton method needs more of them:
the thesis frame's outlier refit, 50 colors and shininess values, takes some 210 from LM's
end."""


def solve(problem, solver: str = "lm", max_steps: int = 200, rtol: float = 1e-6,
          atol: float = 1e-8, start=None, progress=None, polish: bool = True) -> Solution:
    """Run the fit. `start`: physical start values (default: the scene's); `progress`: a
    callable receiving the cost at every residual evaluation (e.g. to update a progress bar).

    polish: where the solver runs out of steps, or stops "successful" where it is no stationary
    point (calib.solve.stationary: one value alone would still lower the cost), L-BFGS-B goes on
    from where it stopped, in the physical values with their bounds as they are, for at most
    POLISH · max_steps iterations. Where vertex colors clamp and a
    highlight's size trades with its width, the cost has a long curved valley, and where an
    optimum lies on a bound (a specular that would be brighter than 1) the reflection that
    keeps values in range puts a kink there: LM creeps along the one and steps across the
    other for thousands of steps; a quasi-Newton method that projects onto the bounds follows
    both in tens. On the kink itself LM's model is wrong (the Jacobian says a step up
    raises the value; the reflection lowers it): its steps are rejected until the trust
    region is tiny, and optimistix's test (a small change of the values and the residual)
    then calls the tiny step that is accepted convergence, wherever it is. A start with a
    specular on 1 from the shininess scan stops so at once. The Solution counts both
    solves; `stages` says what each did.

    An optimum can also sit on a kink of the cost inside the bounds: a vertex color a hair
    above 1 is clamped, and the model, one-sided there, promises a gain no step gives (and
    L-BFGS-B's line search then finds no lower cost). Such an end is judged on the cost
    itself (calib.solve.stationary.on_kink): where no trial step lowers it, it is
    "successful", and its stage says it ended on a kink.

    The compiled solve is kept per static configuration and argument shapes: fitting other
    targets of the same scene (`Problem.with_targets`) compiles nothing (compile_s = 0); with
    a cache folder (calib.solve.programs) a later process neither traces nor compiles it."""
    first = _solve(problem, solver, max_steps, rtol, atol, start, progress)
    return polished(first, max_steps, rtol, progress) if polish else first


def polished(first: Solution, max_steps: int = 200, rtol: float = 1e-6,
             progress=None) -> Solution:
    """`first` (a Solution of `fit_program`), or where it ran out of steps or stopped where
    it is not stationary, L-BFGS-B from where it stopped (see `solve`), both solves counted."""
    if first.status not in MAX_STEPS + (NOT_STATIONARY,):
        return first
    more = _bounded(first.problem, first.values, POLISH * max_steps, rtol, progress)
    return replace(more, steps=first.steps + more.steps, compile_s=first.compile_s +
                   more.compile_s, run_s=first.run_s + more.run_s, start_cost=first.start_cost,
                   solver=first.solver, history=first.history + more.history,
                   stages=first.stages + more.stages)


def _cost_and_gradient(cfg: Config, values: jax.Array, data) -> tuple:
    """(Σr², ∂Σr²/∂values) at physical `values` (the grouped JVP transposed)."""
    return jax.value_and_grad(lambda v: jnp.sum(rows(cfg, v, data) ** 2))(values)


def _bounded(problem, start, max_steps, rtol, progress) -> Solution:
    """L-BFGS-B (scipy) on Σr² over the physical values within their bounds, from `start`;
    bounded values are scaled to their ranges, so the method sees every value at one scale."""
    from scipy.optimize import minimize

    params, dtype = problem.params, problem.dtype
    bounds = np.array(params.bounds(), np.float64)
    finite = np.isfinite(bounds).all(axis=1)
    lo = np.where(finite, bounds[:, 0], 0.0)
    span = np.where(finite, bounds[:, 1] - bounds[:, 0], 1.0)
    data, cfg = problem.data, config(problem)
    t0 = time.perf_counter()
    x = jnp.asarray(start, dtype)
    program = compiled(_cost_and_gradient, cfg, x, data)
    t1 = time.perf_counter()
    history = []

    def fun(z):
        cost, grad = program(jnp.asarray(lo + span * z, dtype), data)
        cost = float(cost)
        history.append(cost)
        if progress is not None:
            progress(cost)
        return cost, np.asarray(grad, np.float64) * span

    z0 = np.clip((np.asarray(start, np.float64) - lo) / span,
                 np.where(finite, 0.0, -np.inf), np.where(finite, 1.0, np.inf))
    res = minimize(fun, z0, jac=True, method="L-BFGS-B",
                   bounds=[(0.0, 1.0) if f else (None, None) for f in finite],
                   options={"maxiter": max_steps, "ftol": rtol, "gtol": 1e-12})
    t2 = time.perf_counter()
    values = np.clip(lo + span * res.x, bounds[:, 0], bounds[:, 1])
    status = "successful" if res.success else ("max_steps_reached" if res.nit >= max_steps
                                               else "failed")
    stage = f"l-bfgs-b (bounds as they are): {status} after {int(res.nit)} steps"
    r, J = linearize(problem, values)
    if status == "failed":      # its line search found no lower cost along its direction
        if on_kink(problem, values, r, J):
            status = "successful"
            stage = f"l-bfgs-b (bounds as they are): {res.message} after {int(res.nit)} " \
                    f"steps{KINK}"
    elif status == "successful":
        stage += _short_of_stationary(problem, values, r, J)
    return Solution(problem, values, state_of(params, values, dtype), status,
                    status == "successful", int(res.nit), t1 - t0, t2 - t1,
                    float(res.fun) + problem.const,
                    history[0] + problem.const if history else float("nan"), "l-bfgs-b",
                    history if progress is not None else [], [stage], (r, J))


def _left_gain(problem, values, r, J) -> float:
    """The share of the cost that one value alone would still remove at `values`, by the
    one-value test (calib.solve.stationary); 0.0 where that test calls the point stationary.
    r, J: the residual and its Jacobian there."""
    cost = float(r @ r) + problem.const
    gain = one_value_gain(values, r, J, problem.params.bounds())
    return 0.0 if stationary(gain, cost, problem.n_values) else gain / cost


def _short_of_stationary(problem, values, r, J) -> str:
    """What a stage adds where L-BFGS-B stopped on its relative-reduction test (ftol) at a
    point the one-value test calls not stationary: how much of the cost one value alone
    would still remove. An empty string where the end is stationary."""
    left = _left_gain(problem, values, r, J)
    return (f", on its relative-reduction test (ftol); one value alone would still lower the "
            f"cost by {left:.1e} of it") if left else ""


def program_static(problem, solver="lm", max_steps=200, rtol=1e-6, atol=1e-8,
                   progress=None) -> tuple:
    """The static argument of `fit_program` for a solve of `problem`."""
    return (config(problem), solver, max_steps, rtol, atol, progress is not None)


def compile_ahead(problem, solver: str = "lm", max_steps: int = 200, rtol: float = 1e-6,
                  atol: float = 1e-8, progress=None) -> None:
    """Start compiling the program `solve` will run (calib.solve.programs.ahead), e.g. while
    the start is being found; nothing for a solver or option `solve` refuses."""
    if solver not in SOLVERS or isinstance(max_steps, bool) or not isinstance(max_steps, int) \
            or max_steps < 1:
        return
    u0 = jnp.zeros(problem.params.size, problem.dtype)
    ahead(fit_program, program_static(problem, solver, max_steps, rtol, atol, progress), u0,
          u0, problem.data, jnp.asarray(0, jnp.int32), persist=progress is None)


def start_u(problem, solver: str, max_steps: int, start=None) -> jax.Array:
    """The unconstrained start u0 of a solve of `problem` from physical `start` (default the
    scene's values); SolveError for an unknown solver, a bad max_steps or bad start values."""
    if solver not in SOLVERS:
        raise SolveError(f"solver {solver!r}; valid: {', '.join(SOLVERS)}")
    if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1:
        raise SolveError(f"max_steps = {max_steps!r}: must be an integer >= 1")
    params = problem.params
    start = params.start_values() if start is None else np.asarray(start, np.float64)
    if start.shape != (params.size,) or not np.all(np.isfinite(start)):
        raise SolveError(f"start values: expected {params.size} finite numbers, got "
                         f"{start.shape} {'with non-finite values' if start.size else ''}")
    return jnp.asarray(params.u_of(start), problem.dtype)


def _solve(problem, solver, max_steps, rtol, atol, start, progress) -> Solution:
    """One compiled solve with `solver` (see `solve`)."""
    u0 = start_u(problem, solver, max_steps, start)
    data = problem.data
    static = program_static(problem, solver, max_steps, rtol, atol, progress)
    history = []
    with _LOCK:
        token = next(_TOKENS)
    if progress is not None:
        _SINKS[token] = lambda c: (history.append(c), progress(c))
    tok = jnp.asarray(token, jnp.int32)
    try:
        t0 = time.perf_counter()
        # (the start's linearization waits for its program, compiled ahead: counted as compile)
        norms, start_cost = start_scale(problem, u0)
        program = compiled(fit_program, static, u0, norms, data, tok, persist=progress is None)
        t1 = time.perf_counter()
        out = jax.block_until_ready(program(u0, norms, data, tok))
        t2 = time.perf_counter()
    finally:
        _SINKS.pop(token, None)
    return solution_of(problem, solver, out, t1 - t0, t2 - t1, start_cost, history)


def solution_of(problem, solver: str, out, compile_s: float, run_s: float, start_cost: float,
                history=()) -> Solution:
    """The Solution of `fit_program`'s outputs `out` (u, code, steps) for `problem` from a
    start of Σr² `start_cost` (`start_scale`'s), linearized at its end (kept for the
    diagnosis): a "successful" end from which one value alone would still lower the cost
    (calib.solve.stationary) is NOT_STATIONARY (no success)."""
    u, code, steps = out
    params = problem.params
    values = params.values(np.asarray(u, np.float64))
    r, J = linearize(problem, values)
    cost = float(r @ r)
    code = int(code)
    status = RESULT_NAMES[code] if code < len(RESULT_NAMES) else "failed"
    kink = False
    if code == 0 and _left_gain(problem, values, r, J):
        kink = on_kink(problem, values, r, J)
        status = status if kink else NOT_STATIONARY
    stage = f"{solver}: {status} after {int(steps)} steps" + (KINK if kink else "")
    return Solution(problem, values, state_of(params, values, problem.dtype), status,
                    status == "successful",
                    int(steps), compile_s, run_s, cost + problem.const,
                    start_cost + problem.const, solver, list(history), [stage], (r, J))


@run_once
def _state(groups: tuple, base: State, values: jax.Array) -> State:
    return Params(base, groups).state(values)


def state_of(params: Params, values, dtype) -> State:
    """The State with physical `values` (n,) in place (compiled: ~100 leaf updates; its
    output, a State, is no plain tuple, so it is not kept across processes; it holds the
    materials' names, so its key keeps them: calib.solve.programs.compiled's by_place)."""
    x = jnp.asarray(values, dtype)
    return compiled(_state, params.groups, params.base, x, persist=False,
                    by_place=False)(params.base, x)
