"""Cholesky's factorization of small symmetric matrices, written out elementwise.

    L, inv = psd_cholesky(M)            # M (..., R, R) = L Lᵀ; inv = 1 / diag(L), 0 where it vanishes
    y = forward(L, inv, g)              # L⁻¹ g
    x = psd_solve(M, rhs, rtol=0.0)     # M⁻¹ rhs for positive definite M

R is a small static size (a triangle's corners, a block of a bounded solve): the recurrences
are a few scalar operations per entry that map over any leading batch axes. A LAPACK call
instead would be a custom call per batch, and two of them side by side in one program (a
joint fit's files stack as several batches) deadlocked XLA's CPU thread pool on a 2-core box.
A pivot at or below rtol times M's largest diagonal entry is taken as 0 with its column
below: the factor of a semidefinite M, whose substitutions then give 0 in that direction
(what a pseudo-inverse gives where the right-hand side lies in M's range).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def psd_cholesky(M: jax.Array, rtol: float = 1e-12) -> tuple[jax.Array, jax.Array]:
    """(L (..., R, R) lower triangular with L Lᵀ = M, 1 / its diagonal (..., R), 0 where
    the pivot vanishes) of symmetric semidefinite M (..., R, R)."""
    R = M.shape[-1]
    tol = rtol * jnp.max(jnp.diagonal(M, axis1=-2, axis2=-1), axis=-1)
    L = [[jnp.zeros(M.shape[:-2], M.dtype)] * R for _ in range(R)]
    inv = []
    for j in range(R):
        d = M[..., j, j] - sum(L[j][k] ** 2 for k in range(j))
        ok = d > tol
        L[j][j] = jnp.where(ok, jnp.sqrt(jnp.where(ok, d, 1.0)), 0.0)
        inv.append(jnp.where(ok, 1.0 / jnp.where(ok, L[j][j], 1.0), 0.0))
        for i in range(j + 1, R):
            L[i][j] = (M[..., i, j] - sum(L[i][k] * L[j][k] for k in range(j))) * inv[j]
    return jnp.stack([jnp.stack(row, -1) for row in L], -2), jnp.stack(inv, -1)


def forward(L: jax.Array, inv: jax.Array, g: jax.Array) -> jax.Array:
    """L⁻¹ g (..., R) by forward substitution, 0 where L's pivot vanishes."""
    v = []
    for j in range(L.shape[-1]):
        v.append((g[..., j] - sum(L[..., j, k] * v[k] for k in range(j))) * inv[..., j])
    return jnp.stack(v, -1)


def backward(L: jax.Array, inv: jax.Array, y: jax.Array) -> jax.Array:
    """L⁻ᵀ y (..., R) by back substitution, 0 where L's pivot vanishes."""
    R = L.shape[-1]
    x = [None] * R
    for i in reversed(range(R)):
        x[i] = (y[..., i] - sum(L[..., k, i] * x[k] for k in range(i + 1, R))) * inv[..., i]
    return jnp.stack(x, -1)


def psd_solve(M: jax.Array, rhs: jax.Array, rtol: float = 1e-12) -> jax.Array:
    """M⁻¹ rhs (..., R) through `psd_cholesky` (rtol=0: M positive definite)."""
    L, inv = psd_cholesky(M, rtol)
    return backward(L, inv, forward(L, inv, rhs))
