"""The per-triangle reduction of a view whose framebuffer encodes (GL_FRAMEBUFFER_SRGB).

Such a pixel stores V(β·c), V the sRGB curve, β its barycentric weights and c its triangle's
clamped corner colors: no linear function of c, so the fixed statistics of the quadratic
reduction (calib.problem.residual) do not apply. What a least-squares solver reads of a
residual is its cost Σ r², the Gauss–Newton matrix JᵀJ and the gradient Jᵀr. Per channel,
with s_p = √w_p V'(β_p·c) and r_p = √w_p (V(β_p·c) − y_p), the pixels of triangle t give

    JᵀJ = Σ_t Cᵀ M_t C,   M_t = Σ_p s_p² β_p β_pᵀ,     Jᵀr = Σ_t Cᵀ g_t,   g_t = Σ_p s_p β_p r_p

(C: the corner colors' derivatives). With M_t = L Lᵀ, taken at the current point, the rows

    Lᵀ (c − c₀) + L⁻¹ g_t      and      e_t = (Σ_p r_p² − |L⁻¹ g_t|²)^½

(three per channel, their derivative Lᵀ ∂c, and one of no derivative) have exactly the
per-pixel residual's cost, JᵀJ and Jᵀr at c = c₀, and every point is such a c₀: a solver
takes the same steps as on the per-pixel rows, at a length that follows the visible mesh,
not the pixels (a triangle's rows are R + 1 per channel, R its corners: 3, or 1 flat). The
per-pixel pass is a value only; no derivative goes through the encoding or the factoring.
M_t is semidefinite (a triangle of one or two pixels has rank 1 or 2):
`calib.solve.cholesky.psd_cholesky` gives a pivot that vanishes a zero column, and L⁻¹ g
then a zero row there (g lies in M's range); it is written out elementwise, with no LAPACK
call (that module says why).

    slot, beta = pixel_arrays(frags, sel, inv, flat)    # prepare_view's, once
    M, g, rr = statistics(view, c, dtype)               # the start scan's normal equations
    r = encoded_rows(view, c, dtype)                    # (K, R + 1, 3), traced
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from model.framebuffer import srgb_encode

from ..solve.cholesky import forward, psd_cholesky


def pixel_arrays(frags, sel: np.ndarray, inv: np.ndarray, flat: bool) -> tuple:
    """(slot (Q,) int32, beta (Q, R)): each counted fragment's triangle slot (`inv`, into the
    view's sorted slots) and its weights on the slot's corners (its barycentrics; one weight
    of 1 on the provoking vertex in flat shading)."""
    beta = np.ones((len(sel), 1)) if flat else np.asarray(frags.bary, np.float64)[sel]
    return np.asarray(inv, np.int32), beta


def slot_rows(view) -> int:
    """Residual rows per triangle slot and channel of a reduced view: its corners R (the
    quadratic reduction), R + 1 where its framebuffer encodes."""
    return int(np.shape(view.corner)[-1]) + (view.slot is not None)


def statistics(view, c: jax.Array, dtype, usable=None) -> tuple:
    """(M (K, 3, R, R), g (K, 3, R), Σ r² (K, 3)) per triangle slot and channel of a view
    whose framebuffer encodes, at its slots' corner colors c (K, R, 3), from one value-only
    pass over its pixels: slot (Q,), beta (Q, R), target (Q, 3), sqrt_w (Q,) (padded pixels
    have weight 0). usable (Q, 3): the channels M and g count (every one where None; Σ r²
    counts every one)."""
    K = c.shape[0]
    slot = jnp.asarray(view.slot)
    beta = jnp.asarray(view.beta, dtype)
    sw = jnp.asarray(view.sqrt_w, dtype)[:, None]
    u = jnp.einsum("qr,qrc->qc", beta, c[slot])
    value, slope = jax.jvp(srgb_encode, (u,), (jnp.ones_like(u),))
    r = sw * (value - jnp.asarray(view.target, dtype))                     # (Q, 3)
    s = sw * slope
    us = s if usable is None else jnp.asarray(usable, dtype) * s
    total = lambda x: jax.ops.segment_sum(x, slot, K)
    M = total((us * s)[:, :, None, None] * (beta[:, :, None] * beta[:, None, :])[:, None])
    g = total((us * r)[:, :, None] * beta[:, None, :])
    return M, g, total(r ** 2)


def encoded_rows(view, c: jax.Array, dtype) -> jax.Array:
    """The rows of a view whose framebuffer encodes, (K, R + 1, 3) [row, channel]; c (K, R, 3)
    its slots' corner colors (`statistics` reads the view's pixels)."""
    c0 = jax.lax.stop_gradient(c)
    M, g, rr = statistics(view, c0, dtype)                                  # (K, 3, R, R), (K, 3, R)
    L, inv = psd_cholesky(M)                                                # (K, 3, R, R), (K, 3, R)
    fitted = forward(L, inv, g)                                             # L⁻¹ g (K, 3, R)
    left = jnp.sqrt(jnp.maximum(rr - jnp.sum(fitted ** 2, axis=-1), 0.0))
    moved = jnp.einsum("kcji,kjc->kci", L, c - c0)                          # Lᵀ (c − c₀)
    rows = jnp.concatenate([moved + fitted, left[:, :, None]], axis=-1)     # (K, 3, R + 1)
    return jnp.swapaxes(rows, 1, 2)
