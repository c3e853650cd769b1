"""The thesis' light rig (seed, section 3.3.1): five positional lights placed around the eye.

With `d` the unit vector from the scene center C toward the eye, D the eye distance and S the
view scale::

    L_k = C + (σx_k dx 1.05, σy_k dy 1.05, σz_k dz 0.85) D / S
    σ = (+,+,+), (−,−,−), (−,+,+), (+,−,+), (+,+,−)   for GL_LIGHT0..4
    atten = S^(−1/3) if S > 1 else 1/S
    light 0: constant attenuation = atten; lights 1–4: constant = linear = atten

All five share ambient, diffuse and specular. The thesis claims atten >= 1; the formula gives
less than 1 for S > 1, and the project follows the formula. Positions are world-frame.

`falloff = "inverse_square"` keeps the placement and colors but attenuates as physical light
does: light k has only a quadratic term, k_q = 1 / (a_k D_k²), where D_k is its distance to C
and a_k the thesis rule's attenuation there, so at the scene center both rigs light alike
and away from it the light falls off as 1/d² (a point light's).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .state import Light, leaves

SIGNS = np.array([[1, 1, 1], [-1, -1, -1], [-1, 1, 1], [1, -1, 1], [1, 1, -1]], dtype=np.float32)
RIG_LIGHTS = len(SIGNS)  # the rig's lights are GL_LIGHT0..4; a scene's own lights follow


@jax.jit   # one fused program (on the host, not one per operation)
def thesis_attenuation(view_scale: jax.Array) -> jax.Array:
    """The thesis' rule: S^(−1/3) for S > 1, else 1/S (S > 0)."""
    s = jnp.asarray(view_scale)
    safe = jnp.maximum(s, 1e-30)
    return jnp.where(s > 1.0, safe ** (-1.0 / 3.0), 1.0 / safe)


class Rig(eqx.Module):
    """Shared colors (4,), placement `factors` (3,) = (1.05, 1.05, 0.85), `view_scale` () and
    `attenuation` (): None follows the thesis rule from `view_scale`; `falloff` "thesis" or
    "inverse_square" (static)."""

    ambient: jax.Array
    diffuse: jax.Array
    specular: jax.Array
    factors: jax.Array
    view_scale: jax.Array
    attenuation: jax.Array | None = None
    falloff: str = eqx.field(static=True, default="thesis")

    @staticmethod
    def make(**values) -> "Rig":
        """The rig with the thesis' values for every field not given (model.fields)."""
        return Rig(**leaves("rig", values))

    def atten(self) -> jax.Array:
        return thesis_attenuation(self.view_scale) if self.attenuation is None else self.attenuation

    def lights(self, eye, center) -> tuple[Light, ...]:
        """GL_LIGHT0..4 for a camera at `eye` looking at `center` (world coordinates (3,),
        numbers or traced arrays). One compiled program: on the host (a fit's setup, every
        view) the placement would otherwise run as some forty small programs of one op."""
        return _placed(self, eye, center)


@jax.jit
def _placed(rig: Rig, eye, center) -> tuple[Light, ...]:
    """`Rig.lights`, traced once per rig structure."""
    atten = rig.atten()
    eye, center = (jnp.asarray(x, atten.dtype) for x in (eye, center))
    dist = jnp.sqrt(jnp.sum((eye - center) ** 2))
    d = (eye - center) / dist
    zero = jnp.zeros_like(atten)
    out = []
    for k, sigma in enumerate(SIGNS):
        offset = jnp.asarray(sigma, atten.dtype) * d * rig.factors * dist / rig.view_scale
        pos = jnp.concatenate([center + offset, jnp.ones((1,), atten.dtype)])
        linear = zero if k == 0 else atten
        constant, quadratic = atten, zero
        if rig.falloff == "inverse_square":
            reach = jnp.sqrt(jnp.sum(offset * offset))         # D_k, light k to the center
            quadratic = (atten + linear * reach) / (reach * reach)
            constant, linear = zero, zero
        out.append(eqx.tree_at(
            lambda l: (l.ambient, l.diffuse, l.specular, l.position, l.constant_attenuation,
                       l.linear_attenuation, l.quadratic_attenuation),
            Light.make(k, frame="world"),
            (rig.ambient, rig.diffuse, rig.specular, pos, constant, linear, quadratic)))
    return tuple(out)
