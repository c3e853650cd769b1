"""The solves of many Problems of one scene as one compiled program, each member getting the
Solution `calib.solve` gives it.

    solutions = solve_many(problems, starts, "lm", 200, lockstep=1, capacity=16)

Members whose data have one structure and shapes (fits of other targets of a scene: the
reduced residual keeps its triangles when a mask drops pixels) share the program of
calib.solve.least_squares.fit_program mapped over members (calib.batch.mapped); its
optimistix solve runs with throw=False, so a member that diverges or runs out of steps
returns its own status and the others theirs. Where a member ran out of steps, L-BFGS-B goes
on from where it stopped (calib.solve.least_squares.polished), one member after another,
as a single solve does. A member's compile_s and run_s are its share of its program's.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..solve.least_squares import (fit_program, polished, program_static, solution_of,
                                   start_scale, start_u)
from .mapped import Mapped


def _signature(data) -> tuple:
    leaves, tree = jax.tree_util.tree_flatten(data)
    return tree, tuple(np.shape(x) for x in leaves)


def _rows(problems, starts, solver, max_steps, rtol, atol, scaled=True) -> dict:
    """{(static, data signature): [(member, args, its start's Σr²)]}: the members that share
    a program (scaled=False: the start's column norms and cost are not computed, e.g. to
    compile ahead, when only the shapes count)."""
    token = jnp.asarray(0, jnp.int32)
    groups: dict = {}
    for k, (problem, start) in enumerate(zip(problems, starts)):
        static = program_static(problem, solver, max_steps, rtol, atol)
        u0 = start_u(problem, solver, max_steps, start)
        norms, start_cost = start_scale(problem, u0) if scaled else (jnp.ones_like(u0), 0.0)
        groups.setdefault((static, _signature(problem.data)), []).append(
            (k, (u0, norms, problem.data, token), start_cost))
    return groups


def solve_many(problems: list, starts: list, solver: str = "lm", max_steps: int = 200,
               rtol: float = 1e-6, atol: float = 1e-8, lockstep: int = 1,
               capacity: int | None = None, polish: bool = True) -> list:
    """Per member (problems[k] from physical starts[k]), its Solution; `lockstep` members at
    a time in the program, built for `capacity` members (default: as many as share it; more
    run `capacity` at a time)."""
    out = [None] * len(problems)
    for (static, _), rows in _rows(problems, starts, solver, max_steps, rtol, atol).items():
        mapped = Mapped(fit_program, static, lockstep, per_member=2)   # u0, norms
        outs, compile_s, run_s = mapped.run([args for _, args, _ in rows], capacity)
        for (k, _, start_cost), o in zip(rows, outs):
            first = solution_of(problems[k], solver, o, compile_s / len(rows),
                                run_s / len(rows), start_cost)
            out[k] = polished(first, max_steps, rtol) if polish else first
    return out


def solve_ahead(problems: list, solver: str = "lm", max_steps: int = 200, rtol: float = 1e-6,
                atol: float = 1e-8, lockstep: int = 1, capacity: int | None = None) -> None:
    """Start compiling the program `solve_many` will run for these problems (from their
    scene's values; only shapes are read) on a background thread."""
    starts = [p.params.start_values() for p in problems]
    for (static, _), rows in _rows(problems, starts, solver, max_steps, rtol, atol,
                                   scaled=False).items():
        Mapped(fit_program, static, lockstep, per_member=2).ahead([args for _, args, _ in rows],
                                                    capacity or len(rows))
