"""Levenberg–Marquardt's damped step from the grouped columns (calib.solve.jacobian).

Rows of one class (the material set they read) see at most one value per group, so with the
grouped columns J_S = J S (rows × g), JᵀJ = Σ_k P_kᵀ (J_S,kᵀ J_S,k) P_k and Jᵀr = Σ_k P_kᵀ
J_S,kᵀ r_k, formed once per accepted point (rows·g² work). The step solves
(JᵀJ + λI) δ = −Jᵀr by Cholesky; a failed or non-finite factorization is passed on to the
solver as `RESULTS.singular`, as optimistix passes on its linear solves' results.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl
import optimistix as optx

from .jacobian import Units


class _GroupedState(eqx.Module):
    gram: jax.Array  # (n, n) JᵀJ
    grad: jax.Array  # (n,) Jᵀr


def damped_step(gram: jax.Array, grad: jax.Array, lam: jax.Array):
    """(δ (n,), RESULTS) for (gram + λI) δ = grad by Cholesky: `singular` where the factor
    or the step is not finite (the system is not positive definite in floating point)."""
    n = grad.shape[0]
    delta = jsl.cho_solve(jsl.cho_factor(gram + lam * jnp.eye(n, dtype=lam.dtype)), grad)
    ok = jnp.all(jnp.isfinite(delta))
    return jnp.where(ok, delta, 0.0), optx.RESULTS.where(ok, optx.RESULTS.successful,
                                                          optx.RESULTS.singular)


class GroupedDampedNewton(optx.AbstractDescent):
    """Levenberg–Marquardt's damped step (JᵀJ + λI) δ = −Jᵀr, λ = 1/step size, as optimistix's
    DampedNewtonDescent takes it, with JᵀJ and Jᵀr formed once per accepted point from the
    grouped columns instead of materializing [J; √λI] at every trial step.
    seeds (g, n) the groups' tangents; units: the residual's `Units`; P (classes, g, n)
    `selection`."""

    seeds: jax.Array
    units: Units
    P: jax.Array

    def init(self, y, f_info_struct):
        n = y.shape[0]
        return _GroupedState(jnp.zeros((n, n), y.dtype), jnp.zeros(n, y.dtype))

    def query(self, y, f_info, state):
        js = jax.vmap(f_info.jac.mv)(self.seeds.astype(y.dtype)).T  # (rows, g)
        k, g = self.P.shape[:2]
        blocks, proj = jnp.zeros((k, g, g), js.dtype), jnp.zeros((k, g), js.dtype)
        for (b, cls), (res, _) in zip(self.units.blocks(js), self.units.blocks(f_info.residual)):
            # each unit's rows summed first, then one scatter of units into classes
            outer = jnp.sum(b[..., :, None] * b[..., None, :], axis=1)  # (units, g, g)
            blocks += jax.ops.segment_sum(outer, cls, k)
            proj += jax.ops.segment_sum(jnp.sum(b * res[..., None], axis=1), cls, k)
        P = self.P.astype(y.dtype)
        gram = jnp.einsum("kab,kaj,kbl->jl", blocks, P, P)
        return _GroupedState(gram, jnp.einsum("ka,kaj->j", proj, P))

    def step(self, step_size, state):
        eps = jnp.finfo(step_size.dtype).eps
        lam = jnp.where(step_size > eps, 1 / jnp.where(step_size > eps, step_size, 1),
                        jnp.finfo(step_size.dtype).max)
        delta, result = damped_step(state.gram, state.grad, lam)
        return -delta, result
