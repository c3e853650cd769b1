"""What the color buffer stores: a fragment's color as it is written, and the cleared color.

OpenGL 1.x writes a fragment's clamped color c in [0, 1] as it is: the 8-bit buffer holds
round(255 c), and the display shows those values, so fixed-function lighting computes display
values. With GL_FRAMEBUFFER_SRGB enabled (GL 3.0, ARB_framebuffer_sRGB) and an sRGB-capable
color buffer, c is taken as linear light and encoded with the sRGB transfer function as it is
written (`srgb_encode`), and the buffer holds round(255 sRGB(c)): lighting in linear light.
The clear color is encoded the same way, as Mesa does it (its state tracker draws and clears
through the buffer's sRGB view while the enable is on: a clear color of (0.2, 0.002, 0.6) is
stored as 124/7/203), so `cleared` encodes the background too. Where the enable is off, or the buffer is not sRGB-capable, nothing changes.

    values = written(colors, srgb)          # (..., 3) what the buffer stores, before rounding
    clear  = cleared(background, srgb)      # (r, g, b) of pixels no fragment covers

Mesa's llvmpipe encodes a fragment with an approximation of the curve (within about 0.16/255
of it) and then rounds: its 8-bit value differs by one from round(255 sRGB(c)) for about 5% of
channel values. The model takes the exact curve, as the GL specification states it.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

#: sRGB's knee in linear units (IEC 61966-2-1): the curve is 12.92 c at and below it.
SRGB_KNEE = 0.0031308


@jax.jit   # one fused program (on the host, not one per operation)
def srgb_encode(c) -> jnp.ndarray:
    """The sRGB transfer function, linear c -> encoded V, elementwise (any shape, its dtype):
    V = 12.92 c for c <= 0.0031308, else 1.055 c^(1/2.4) - 0.055.

    Its gradient is finite everywhere: the power is taken of 1 where the linear segment is
    chosen (so 0^(1/2.4)'s infinite slope is never formed), and at the knee the linear
    side's slope (12.92) is used. Values outside [0, 1] continue their segment."""
    c = jnp.asarray(c)
    high = c > SRGB_KNEE
    safe = jnp.where(high, c, 1.0)
    return jnp.where(high, 1.055 * safe ** (1.0 / 2.4) - 0.055, 12.92 * c)


def written(colors, srgb: bool):
    """(..., 3) the values the color buffer stores for fragment colors `colors` (clamped to
    [0, 1] by lighting), before the 8-bit rounding: sRGB-encoded where `srgb`."""
    return srgb_encode(colors) if srgb else colors


def cleared(background, srgb: bool) -> tuple[float, float, float]:
    """(r, g, b) what glClear leaves in the color buffer for clear color `background`."""
    rgb = np.clip(np.asarray(background, np.float64)[:3], 0.0, 1.0)
    return tuple(float(x) for x in np.asarray(written(rgb, srgb), np.float64))
