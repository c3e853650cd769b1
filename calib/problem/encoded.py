"""The per-triangle reduction of a view whose framebuffer encodes (GL_FRAMEBUFFER_SRGB).

Such a pixel stores V(β·c), V the sRGB curve, β its barycentric weights and c its triangle's
clamped corner colors: no linear function of c, so the fixed statistics of the quadratic
reduction (calib.problem.residual) do not apply. What a least-squares solver reads of a
residual is its cost Σ r², the Gauss–Newton matrix JᵀJ and the gradient Jᵀr. Per channel,
with s_p = √w_p V'(β_p·c) and r_p = √w_p (V(β_p·c) − y_p), the pixels of triangle t give

    JᵀJ = Σ_t Cᵀ M_t C,   M_t = Σ_p s_p² β_p β_pᵀ,     Jᵀr = Σ_t Cᵀ g_t,   g_t = Σ_p s_p β_p r_p

(C: the corner colors' derivatives). With M_t = Q Λ Qᵀ, taken at the current point, the rows

    Λ^½ Qᵀ (c − c₀) + Λ^-½ Qᵀ g_t      and      e_t = (Σ_p r_p² − |Λ^-½ Qᵀ g_t|²)^½

(three per channel, their derivative Λ^½ Qᵀ ∂c, and one of no derivative) have exactly the
per-pixel residual's cost, JᵀJ and Jᵀr at c = c₀, and every point is such a c₀: a solver
takes the same steps as on the per-pixel rows, at a length that follows the visible mesh,
not the pixels (a triangle's rows are R + 1 per channel, R its corners: 3, or 1 flat). The
per-pixel pass is a value only; no derivative goes through the encoding or the
eigendecomposition (their blocks of repeated or zero eigenvalues are no trouble).

    arrays = pixel_arrays(frags, sel, slots, flat)      # prepare_view's, once
    r = encoded_rows(view, c, dtype)                    # (K·(R+1)·3,), traced
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from model.framebuffer import srgb_encode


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


def encoded_rows(view, c: jax.Array, dtype) -> jax.Array:
    """The rows of a view whose framebuffer encodes, (K, R + 1, 3) [row, channel]; c (K, R, 3)
    its slots' corner colors. view: slot (Q,), beta (Q, R), target (Q, 3), sqrt_w (Q,)
    (padded pixels have weight 0)."""
    K, R = c.shape[:2]
    c0 = jax.lax.stop_gradient(c)
    slot = jnp.asarray(view.slot)
    beta = jnp.asarray(view.beta, dtype)
    sw = jnp.asarray(view.sqrt_w, dtype)[:, None]
    u = jnp.einsum("qr,qrc->qc", beta, c0[slot])
    value, slope = jax.jvp(srgb_encode, (u,), (jnp.ones_like(u),))
    r = sw * (value - jnp.asarray(view.target, dtype))                     # (Q, 3)
    s = sw * slope
    total = lambda x: jax.ops.segment_sum(x, slot, K)
    M = total((s ** 2)[:, :, None, None] * (beta[:, :, None] * beta[:, None, :])[:, None])
    g = total((s * r)[:, :, None] * beta[:, None, :])                       # (K, 3, R)
    lam, Q = jnp.linalg.eigh(M)                                             # (K, 3, R), (K, 3, R, R)
    keep = lam > 1e-12 * jnp.maximum(jnp.max(lam, axis=-1, keepdims=True), 1e-300)
    root = jnp.where(keep, jnp.sqrt(jnp.where(keep, lam, 1.0)), 0.0)
    inv_root = jnp.where(keep, 1.0 / jnp.where(keep, root, 1.0), 0.0)
    fitted = inv_root * jnp.einsum("kcji,kcj->kci", Q, g)                  # (K, 3, R)
    left = jnp.sqrt(jnp.maximum(total(r ** 2) - jnp.sum(fitted ** 2, axis=-1), 0.0))
    moved = jnp.einsum("kcji,kjc->kci", Q, c - c0) * root                   # Λ^½ Qᵀ (c − c₀)
    rows = jnp.concatenate([moved + fitted, left[:, :, None]], axis=-1)     # (K, 3, R + 1)
    return jnp.swapaxes(rows, 1, 2)
