"""The optimistix solvers a fit can run, as calib.solve.least_squares configures them.

LM's damped system JᵀJ + λI is positive definite: the normal equations by Cholesky are ~15x
faster per step than optimistix's default QR of [J; √λ I] (docs/benchmarks.md), and with
column groups (calib.solve.descent) JᵀJ itself is formed from the grouped columns.
Gauss–Newton's and the Dogleg's undamped JᵀJ may be singular (gauges): an SVD of the normal
equations (pseudo-inverse), still several times faster than jaxlib's tall QR, whose OpenBLAS
threads oversubscribe a loaded CPU.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import optimistix as optx


def _in_dtype_of(state, y):
    """`state` with its float scalars in the dtype of y: optimistix starts some as
    `jnp.array(1.0)`, float64 under jax_enable_x64, which breaks float32 LM and Dogleg fits."""
    dtype = jax.tree_util.tree_leaves(y)[0].dtype
    return jax.tree_util.tree_map(
        lambda a: a.astype(dtype) if isinstance(a, jax.Array) and a.ndim == 0
        and jnp.issubdtype(a.dtype, jnp.floating) else a, state)


class _TrustRegion(optx.ClassicalTrustRegion):
    def init(self, y, f_info_struct):
        return _in_dtype_of(super().init(y, f_info_struct), y)


class _DoglegDescent(optx.DoglegDescent):
    def init(self, y, f_info_struct):
        return _in_dtype_of(super().init(y, f_info_struct), y)


def _lm(rtol, atol):
    solver = optx.LevenbergMarquardt(rtol=rtol, atol=atol, linear_solver=lx.Normal(lx.Cholesky()))
    return eqx.tree_at(lambda s: s.search, solver, _TrustRegion())


def _dogleg(rtol, atol):
    solver = optx.Dogleg(rtol=rtol, atol=atol)
    return eqx.tree_at(lambda s: (s.search, s.descent), solver,
                       (_TrustRegion(), _DoglegDescent(linear_solver=lx.Normal(lx.SVD()))))


SOLVERS = {
    "lm": _lm,
    "gn": lambda rtol, atol: optx.GaussNewton(rtol=rtol, atol=atol,
                                              linear_solver=lx.Normal(lx.SVD())),
    "dogleg": _dogleg,
    "bfgs": lambda rtol, atol: optx.BFGS(rtol=rtol, atol=atol),
}


def method(solver: str, rtol: float, atol: float, descent=None):
    """The optimistix solver `solver` (a SOLVERS key); `descent` (LM only) replaces its damped
    Newton descent (calib.solve.descent.GroupedDampedNewton)."""
    out = SOLVERS[solver](rtol, atol)
    if descent is not None:
        out = eqx.tree_at(lambda s: s.descent, out, descent)
    return out
