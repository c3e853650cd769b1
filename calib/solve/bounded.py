"""Bounded linear least squares of a few unknowns, exactly, in compiled code that maps over a
batch (the shininess grid of calib.solve.scan):

    x = bounded_lstsq(H, g, blocks)     # argmin ½ xᵀH x − gᵀx over x in [0, 1]^k

H = AᵀA (k × k, positive semidefinite) and g = Aᵀb are the normal equations of ‖A x − b‖.
The unknowns fall into independent `blocks` (static index tuples: H has no entry between two
blocks, e.g. a material's red, green and blue colors, which share no residual row). Per block
of b unknowns, every one of its 3^b active sets (each unknown free, at 0 or at 1) is solved at
once: the unknowns at a bound are fixed there, the free ones solve H_FF x_F = g_F − H_FA x_A
(by Cholesky, with a ridge of 1e-14 of H's scale: an unknown with no effect is solved as 0).
The minimizer of a convex quadratic over a box solves the system of its own active set, so
the feasible candidate of least cost is the minimizer (Lawson & Hanson's BVLS finds the same
point by pivoting, one active set after another; here there is no loop, no data-dependent
branch and nothing that a batch axis cannot map over). A block of more than MAX_BLOCK unknowns
takes SWEEPS projected coordinate-descent sweeps instead (convergent for a convex quadratic).

Everything is in float64: the normal equations square the condition number of A.
"""

from __future__ import annotations

import itertools

import jax
import jax.numpy as jnp
import numpy as np

from .cholesky import psd_solve

MAX_BLOCK = 6   # unknowns per block solved by enumeration (3^6 = 729 active sets)
SWEEPS = 200


def _patterns(b: int) -> np.ndarray:
    """(3^b, b) every active set: 0 free, 1 at the lower bound, 2 at the upper."""
    return np.array(list(itertools.product((0, 1, 2), repeat=b)), np.int32).reshape(-1, b)


def _cost(H, g, x):
    return 0.5 * x @ H @ x - g @ x


def _enumerate(H: jax.Array, g: jax.Array, lo: float, hi: float) -> jax.Array:
    """The exact minimizer of one block (H (b, b), g (b,)) over [lo, hi]^b."""
    b = H.shape[0]
    pat = jnp.asarray(_patterns(b))
    free = pat == 0
    fixed = jnp.where(pat == 1, lo, jnp.where(pat == 2, hi, 0.0)).astype(H.dtype)

    # a ridge of 1e-14 of H's scale on the free unknowns: an unknown with no effect (a zero
    # column) is solved as 0, as a pseudo-inverse would, and the others move by ~1e-14/λ_min
    ridge = 1e-14 * jnp.maximum(jnp.trace(H) / b, 1e-300)

    def candidate(free, fixed):
        both = free[:, None] & free[None, :]
        eye = jnp.eye(b, dtype=H.dtype)
        M = jnp.where(both, H, eye) + ridge * eye * free[:, None]
        rhs = jnp.where(free, g - H @ fixed, fixed)
        x = jnp.where(free, psd_solve(M, rhs, rtol=0.0), fixed)
        span = hi - lo
        ok = jnp.all((x >= lo - 1e-9 * span) & (x <= hi + 1e-9 * span))
        x = jnp.clip(x, lo, hi)
        return x, jnp.where(ok, _cost(H, g, x), jnp.inf)

    xs, costs = jax.vmap(candidate)(free, fixed)
    return xs[jnp.argmin(costs)]  # (the all-fixed sets are always feasible: never all inf)


def _sweeps(H: jax.Array, g: jax.Array, lo: float, hi: float, x0: jax.Array) -> jax.Array:
    """Projected coordinate descent on one block, SWEEPS sweeps from x0."""
    d = jnp.where(jnp.diag(H) > 0, jnp.diag(H), 1.0)

    def sweep(_, x):
        for j in range(H.shape[0]):
            x = x.at[j].set(jnp.clip(x[j] - (H[j] @ x - g[j]) / d[j], lo, hi))
        return x

    return jax.lax.fori_loop(0, SWEEPS, sweep, jnp.clip(x0, lo, hi))


def bounded_lstsq(H: jax.Array, g: jax.Array, blocks: tuple, x0: jax.Array | None = None,
                  lo: float = 0.0, hi: float = 1.0) -> jax.Array:
    """(k,) argmin ½ xᵀH x − gᵀx over [lo, hi]^k for H (k, k) positive semidefinite with no
    entry between the `blocks` (a tuple of index tuples covering 0..k−1); x0 (k,): where the
    coordinate sweeps of a block larger than MAX_BLOCK start (default: lo)."""
    H, g = jnp.asarray(H, jnp.float64), jnp.asarray(g, jnp.float64)
    x = jnp.full(g.shape, lo, jnp.float64) if x0 is None else jnp.asarray(x0, jnp.float64)
    by_size: dict = {}
    for block in blocks:
        by_size.setdefault(len(block), []).append(block)
    for size, same in by_size.items():  # blocks of one size: one batched solve
        idx = np.asarray(same, int)                                   # (blocks, size)
        Hb, gb = H[idx[:, :, None], idx[:, None, :]], g[idx]
        if size <= MAX_BLOCK:
            xb = jax.vmap(lambda h, q: _enumerate(h, q, lo, hi))(Hb, gb)
        else:
            xb = jax.vmap(lambda h, q, z: _sweeps(h, q, lo, hi, z))(Hb, gb, x[idx])
        x = x.at[idx].set(xb)
    return x
