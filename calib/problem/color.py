"""sRGB -> CIE XYZ -> CIE 1976 L*a*b* and the CIEDE2000 colour difference, in JAX.

OpenGL framebuffer values (what a saved PNG holds) are taken as sRGB-encoded display values
V in [0, 1]. Every function takes arrays of shape (..., 3) (channels last, any leading batch
shape, broadcasting between the two arguments of the ΔE functions), is jit/vmap/grad friendly
and preserves the floating dtype (float32 in -> float32 out, float64 in -> float64 out;
integer input is promoted to the default float). Constants follow colour-science 0.4:
IEC 61966-2-1 matrix (4 decimals), D65 white from CIE xy (0.3127, 0.3290).

Gradients are finite everywhere (forward and reverse mode). Singular points are handled with
the double-`where` pattern: the branch that is not selected is fed a harmless dummy input, so
its (inf/NaN) derivative is never formed. At the singular points the gradient is:

* sqrt(s) at s == 0 (chroma C at a = b = 0; ΔE at identical colours): 0. For ΔE this is the
  valid subgradient at its minimum (ΔE is cone-like, ~|x - y|, there). It needs bit-equal L*a*b*:
  colours equal only up to roundoff get a finite gradient of the cone's slope, O(1) to O(100).
* hue h = atan2(b, a') at a' = b = 0 (neutral greys, incl. black): h := 0 (Sharma's rule) with
  gradient 0. Near (not at) C = 0 the true gradient of ΔE is large (ΔH' ~ sqrt(C1 C2)), but finite.
* Lab knee t = (6/29)^3: f is C1 there, so both one-sided slopes equal 1/(3 (6/29)^2) = 841/108.
* sRGB knee V = 0.04045 (L = 0.0031308): the linear side is used, slope 1/12.92 (resp. 12.92);
  the IEC curve is only C0 there (the power branch's slope differs by ~1e-3 relative).
* CIEDE2000 is discontinuous where |h1' - h2'| crosses 180 deg (mean-hue switch, Sharma et al.
  2005, Sec. 3); the gradient is the one-sided one of the branch selected.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from model.framebuffer import srgb_encode

__all__ = [
    "CCS_D65", "D65", "MATRIX_sRGB_TO_XYZ", "srgb_to_linear", "linear_to_srgb", "srgb_to_xyz",
    "xyz_to_lab", "srgb_to_lab", "delta_e_2000", "delta_e_2000_srgb",
]

#: CIE 1931 2° chromaticity of illuminant D65 (as in IEC 61966-2-1 and colour-science).
CCS_D65 = np.array([0.3127, 0.3290])
#: D65 white XYZ with Y = 1: (x / y, 1, (1 - x - y) / y) ≈ (0.95046, 1, 1.08906).
D65 = np.array([CCS_D65[0] / CCS_D65[1], 1.0, (1.0 - CCS_D65[0] - CCS_D65[1]) / CCS_D65[1]])
#: IEC 61966-2-1:1999 linear-sRGB -> XYZ matrix. Its row sums (0.9505, 1, 1.089) differ from
#: D65 in the 5th digit, so sRGB white maps to L*a*b* ≈ (100, 0.0077, 0.0035), not exactly neutral.
MATRIX_sRGB_TO_XYZ = np.array([[0.4124, 0.3576, 0.1805],
                               [0.2126, 0.7152, 0.0722],
                               [0.0193, 0.1192, 0.9505]])

_LAB_EPSILON = 216.0 / 24389.0  # (6/29)^3, the knee of f(t)
_25_POW_7 = 25.0 ** 7


def _float(x) -> jax.Array:
    x = jnp.asarray(x)
    if not jnp.issubdtype(x.dtype, jnp.floating):
        x = x.astype(jax.dtypes.canonicalize_dtype(jnp.float64))
    return x


def _check3(x: jax.Array, name: str) -> None:
    if x.ndim < 1 or x.shape[-1] != 3:
        raise ValueError(f"{name}: expected shape (..., 3), got {x.shape}")


def _safe_sqrt(s: jax.Array) -> jax.Array:
    """sqrt(s) for s > 0, else 0; derivative 1/(2 sqrt(s)) for s > 0, else 0 (never inf/NaN)."""
    pos = s > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, s, 1.0)), 0.0)


@jax.jit   # one fused program (on the host, not one per operation)
def srgb_to_linear(c) -> jax.Array:
    """sRGB EOTF (IEC 61966-2-1): encoded V -> linear L, elementwise (any shape).

    L = V / 12.92 for V <= 0.04045, else ((V + 0.055) / 1.055)^2.4.
    Values outside [0, 1] are allowed (V < 0 continues the linear segment).
    """
    c = _float(c)
    hi = c > 0.04045
    base = jnp.where(hi, (c + 0.055) / 1.055, 1.0)
    return jnp.where(hi, base ** 2.4, c / 12.92)


def linear_to_srgb(c) -> jax.Array:
    """Inverse sRGB EOTF: linear L -> encoded V, elementwise (any shape).

    V = 12.92 L for L <= 0.0031308, else 1.055 L^(1/2.4) - 0.055.
    """
    return srgb_encode(_float(c))        # what an sRGB framebuffer writes (model.framebuffer)


def srgb_to_xyz(c) -> jax.Array:
    """sRGB-encoded (..., 3) -> CIE XYZ (..., 3), D65, Y(white) = 1.

    XYZ = M · srgb_to_linear(V) with M = MATRIX_sRGB_TO_XYZ (written as an elementwise
    product-sum, so no reduced-precision matmul on accelerators).
    """
    c = _float(c)
    _check3(c, "srgb_to_xyz")
    lin = srgb_to_linear(c)
    m = jnp.asarray(MATRIX_sRGB_TO_XYZ, dtype=lin.dtype)
    return jnp.sum(lin[..., None, :] * m, axis=-1)


def xyz_to_lab(xyz, white=D65) -> jax.Array:
    """CIE XYZ (..., 3) -> CIE 1976 L*a*b* (..., 3), relative to `white` XYZ (3,) or (..., 3).

    With t = X/Xn, Y/Yn, Z/Zn and f(t) = t^(1/3) if t > (6/29)^3 else t·841/108 + 16/116:
    L* = 116 f(Y/Yn) - 16,  a* = 500 (f(X/Xn) - f(Y/Yn)),  b* = 200 (f(Y/Yn) - f(Z/Zn)).
    L* is in [0, 100] for 0 <= Y <= Yn. Negative t (out of gamut) stays on the linear branch.
    """
    xyz = _float(xyz)
    _check3(xyz, "xyz_to_lab")
    t = xyz / jnp.asarray(white, dtype=xyz.dtype)
    hi = t > _LAB_EPSILON
    f = jnp.where(hi, jnp.cbrt(jnp.where(hi, t, 1.0)), t * (841.0 / 108.0) + 16.0 / 116.0)
    fx, fy, fz = f[..., 0], f[..., 1], f[..., 2]
    return jnp.stack([116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)], axis=-1)


def srgb_to_lab(c, white=D65) -> jax.Array:
    """sRGB-encoded (..., 3) -> L*a*b* (..., 3): xyz_to_lab(srgb_to_xyz(c), white)."""
    return xyz_to_lab(srgb_to_xyz(c), white)


def _hue_deg(a: jax.Array, b: jax.Array, s: jax.Array) -> jax.Array:
    """atan2(b, a) in degrees, in [0, 360]; 0 (value and gradient) where s = a^2 + b^2 == 0."""
    nz = s > 0
    h = jnp.degrees(jnp.arctan2(jnp.where(nz, b, 0.0), jnp.where(nz, a, 1.0)))
    return jnp.where(nz, jnp.mod(h, 360.0), 0.0)


def delta_e_2000(lab1, lab2) -> jax.Array:
    """CIEDE2000 ΔE00 between L*a*b* arrays (..., 3) (broadcast), kL = kC = kH = 1 -> (...):
    the Euclidean norm of `delta_e_2000_terms`."""
    t = delta_e_2000_terms(lab1, lab2)
    return _safe_sqrt(jnp.sum(t * t, axis=-1))


def delta_e_2000_terms(lab1, lab2) -> jax.Array:
    """(..., 3) terms whose squares sum to ΔE00²: the rotation term completed to a square,
        ( ΔL'/S_L,  ΔC'/S_C + (R_T/2) ΔH'/S_H,  sqrt(1 − R_T²/4) ΔH'/S_H ),
    smooth where ΔE00 itself (a norm) is not, at ΔE00 = 0: a least-squares residual.

    Sharma, Wu & Dalal (2005), Eqs. (1)-(22), hue angles in degrees:
      C_i = |(a_i, b_i)|,  G = (1 - sqrt(C̄^7 / (C̄^7 + 25^7))) / 2,  C̄ = (C_1 + C_2) / 2
      a'_i = (1 + G) a_i,  C'_i = |(a'_i, b_i)|,  h'_i = atan2(b_i, a'_i) mod 360 (0 if C'_i = 0)
      ΔL' = L_2 - L_1,  ΔC' = C'_2 - C'_1,  Δh' = h'_2 - h'_1 wrapped into [-180, 180]
        (0 if C'_1 C'_2 = 0),  ΔH' = 2 sqrt(C'_1 C'_2) sin(Δh'/2)
      h̄' = mean hue on the circle (h'_1 + h'_2 if C'_1 C'_2 = 0),  L̄', C̄' arithmetic means
      T = 1 - 0.17 cos(h̄' - 30) + 0.24 cos(2h̄') + 0.32 cos(3h̄' + 6) - 0.20 cos(4h̄' - 63)
      Δθ = 30 exp(-((h̄' - 275)/25)^2),  R_C = 2 sqrt(C̄'^7 / (C̄'^7 + 25^7))
      S_L = 1 + 0.015 (L̄' - 50)^2 / sqrt(20 + (L̄' - 50)^2),  S_C = 1 + 0.045 C̄',
      S_H = 1 + 0.015 C̄' T,  R_T = -sin(2Δθ) R_C
      ΔE00 = sqrt((ΔL'/S_L)^2 + (ΔC'/S_C)^2 + (ΔH'/S_H)^2 + R_T (ΔC'/S_C)(ΔH'/S_H)).
    Symmetric in its arguments. In float32 chroma must stay below ~3e5 (C^7 overflow).
    """
    lab1, lab2 = _float(lab1), _float(lab2)
    _check3(lab1, "delta_e_2000")
    _check3(lab2, "delta_e_2000")
    dt = jnp.result_type(lab1, lab2)
    lab1, lab2 = lab1.astype(dt), lab2.astype(dt)
    L1, a1, b1 = lab1[..., 0], lab1[..., 1], lab1[..., 2]
    L2, a2, b2 = lab2[..., 0], lab2[..., 1], lab2[..., 2]

    cb7 = ((_safe_sqrt(a1 * a1 + b1 * b1) + _safe_sqrt(a2 * a2 + b2 * b2)) / 2.0) ** 7
    g = 0.5 * (1.0 - _safe_sqrt(cb7 / (cb7 + _25_POW_7)))
    a1p, a2p = (1.0 + g) * a1, (1.0 + g) * a2
    s1, s2 = a1p * a1p + b1 * b1, a2p * a2p + b2 * b2
    c1p, c2p = _safe_sqrt(s1), _safe_sqrt(s2)
    h1p, h2p = _hue_deg(a1p, b1, s1), _hue_deg(a2p, b2, s2)

    cc = c1p * c2p
    achromatic = cc == 0
    d = h2p - h1p
    dh = jnp.where(achromatic, 0.0, jnp.where(d > 180.0, d - 360.0,
                                              jnp.where(d < -180.0, d + 360.0, d)))
    dL, dC = L2 - L1, c2p - c1p
    dH = 2.0 * _safe_sqrt(cc) * jnp.sin(jnp.deg2rad(dh / 2.0))

    lbp, cbp, hs = (L1 + L2) / 2.0, (c1p + c2p) / 2.0, h1p + h2p
    hbp = jnp.where(achromatic, hs, jnp.where(jnp.abs(d) <= 180.0, hs / 2.0,
                                              jnp.where(hs < 360.0, (hs + 360.0) / 2.0,
                                                        (hs - 360.0) / 2.0)))
    rad = jnp.deg2rad
    t = (1.0 - 0.17 * jnp.cos(rad(hbp - 30.0)) + 0.24 * jnp.cos(rad(2.0 * hbp))
         + 0.32 * jnp.cos(rad(3.0 * hbp + 6.0)) - 0.20 * jnp.cos(rad(4.0 * hbp - 63.0)))
    dtheta = 30.0 * jnp.exp(-(((hbp - 275.0) / 25.0) ** 2))
    cbp7 = cbp ** 7
    rc = 2.0 * _safe_sqrt(cbp7 / (cbp7 + _25_POW_7))
    l50 = (lbp - 50.0) ** 2
    sl = 1.0 + 0.015 * l50 / jnp.sqrt(20.0 + l50)
    sc = 1.0 + 0.045 * cbp
    sh = 1.0 + 0.015 * cbp * t
    rt = -jnp.sin(rad(2.0 * dtheta)) * rc

    tl, tc, th = dL / sl, dC / sc, dH / sh
    return jnp.stack([tl, tc + 0.5 * rt * th, jnp.sqrt(1.0 - 0.25 * rt * rt) * th], axis=-1)


def _stacked_lab(c1, c2):
    """Both sRGB colours through one stacked srgb_to_lab call, so bit-equal inputs give
    bit-equal L*a*b* (hence ΔE = 0 and gradient 0) even when only one argument is traced (a
    traced pow can differ from an untraced one in the last ulp)."""
    c1, c2 = _float(c1), _float(c2)
    dt = jnp.result_type(c1, c2)
    return srgb_to_lab(jnp.stack(jnp.broadcast_arrays(c1.astype(dt), c2.astype(dt))))


def delta_e_2000_srgb(c1, c2) -> jax.Array:
    """CIEDE2000 between sRGB-encoded colours (..., 3) (broadcast), via D65 L*a*b* -> (...)."""
    lab = _stacked_lab(c1, c2)
    return delta_e_2000(lab[0], lab[1])


def delta_e_2000_srgb_terms(c1, c2) -> jax.Array:
    """`delta_e_2000_terms` of sRGB-encoded colours (..., 3) -> (..., 3)."""
    lab = _stacked_lab(c1, c2)
    return delta_e_2000_terms(lab[0], lab[1])
