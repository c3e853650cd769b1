"""OpenGL's fixed-function lighting equation per vertex, in eye space (docs/opengl.md).

    c = e_m + a_m * a_global
        + Σ_i att_i · spot_i · [ a_m * a_i + (n⊙VP_i) d_m * d_i + f_i (n⊙h_i)^s_m  s_m * s_i ]

clamped to [0, 1] per vertex. The sum is gathered per light into three (V, 3) accumulators
(ambient, diffuse and specular light reaching the vertex), so the material colors multiply once:

    c = e_m + a_m * (a_global + A) + d_m * D + s_m * S

Which code exists is decided by a static `LightingKey` (Mesa's ffvertex_prog state key): a
disabled light costs nothing, a 180° spot skips the cone, unit attenuation skips the distance
terms, a directional light skips the vertex-to-light vector, a zero specular skips the highlight,
an infinite viewer uses the constant (0, 0, 1), one-sided lighting computes one color per vertex.

Boundaries are NaN-free in values and gradients: a zero normal or a vertex exactly at a light
gives a zero direction (n·VP = 0); pow(x, s) is exp(s log x) for x > 0, 1 for s = 0 and 0 for
x = 0 < s, with the log never evaluated at 0. The attenuation denominator is floored at
ATTENUATION_FLOOR: where it is 0 (a vertex exactly at a light with k_c = 0, or attenuation
(0, 0, 0)) GL divides by zero (inf, saturating), the model's attenuation is a finite 1e15 that
saturates the same channels.

The spot cone is Mesa's: cos(cutoff) clamped to >= 0 (cos 90° is -4.4e-8 in float32, which would
admit t = 0, the whole half-space behind the spot), then the strict test t > cos(cutoff).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .state import Light, Lighting


ATTENUATION_FLOOR = 1e-15  # k_c + k_l d + k_q d² below this counts as this (no 1/0)


class LightKey(NamedTuple):
    """What code one enabled light needs."""

    directional: bool  # position w == 0: VP constant, no attenuation
    spot: bool         # cutoff != 180
    attenuated: bool   # attenuation != (1, 0, 0)
    specular: bool     # light and some material specular non-zero
    eye: bool = False  # frame "eye": position and direction taken as they are, not by the modelview


class LightingKey(NamedTuple):
    """Static configuration of a whole lighting state: one entry per GL light (None = off)."""

    lights: tuple[LightKey | None, ...]
    local_viewer: bool
    two_side: bool


def lighting_key(lighting: Lighting, generic: frozenset[tuple[int, str]] = frozenset()) -> LightingKey:
    """The key of `lighting`. `generic` holds (light index, field) pairs that must keep their
    general code because they will change (free parameters of a fit): "spot", "attenuated",
    "specular". Whether a light is directional (w = 0) is discrete and always read from w."""
    any_material_specular = any(
        np.any(np.asarray(m.specular)[:3] != 0) or np.any(np.asarray(m.back_or_front.specular)[:3] != 0)
        for m in lighting.materials.values())
    keys = []
    for i, light in enumerate(lighting.lights):
        if not light.enabled:
            keys.append(None)
            continue
        g = {f for (j, f) in generic if j == i}
        w = float(np.asarray(light.position)[3])
        att = np.asarray([light.constant_attenuation, light.linear_attenuation,
                          light.quadratic_attenuation], dtype=np.float64)
        directional = w == 0.0
        keys.append(LightKey(
            directional=directional,
            spot="spot" in g or float(light.spot_cutoff) != 180.0,
            attenuated=not directional and ("attenuated" in g or not np.array_equal(att, [1, 0, 0])),
            specular="specular" in g or (any_material_specular and
                                         bool(np.any(np.asarray(light.specular)[:3] != 0))),
            eye=light.frame == "eye"))
    return LightingKey(tuple(keys), lighting.light_model.local_viewer, lighting.light_model.two_side)


def generic_key(lighting: Lighting) -> LightingKey:
    """The unspecialized key: every enabled light runs the spot, attenuation and highlight code."""
    keys = tuple(None if not l.enabled else LightKey(
        directional=(d := float(np.asarray(l.position)[3]) == 0.0), spot=True,
        attenuated=not d, specular=True, eye=l.frame == "eye") for l in lighting.lights)
    return LightingKey(keys, lighting.light_model.local_viewer, lighting.light_model.two_side)


def normalize(v: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(unit v, |v|) along the last axis; a zero vector gives (0, 0) with zero gradients.

    v is first divided by its largest component, so the square root is taken of a number in
    [1, 3]: XLA's CPU code computes 1/sqrt with a fast approximation that goes wrong for tiny
    arguments (float32: |v| = 3.5e-8 came out 2.1 times too long, so n·h = 2.1 and
    (n·h)^128 = inf; a vertex at the eye with the light straight behind it, VP + VE ≈ 0), and
    v·v itself underflows for |v| < 1e-19. A largest component below the smallest normal float
    counts as zero (subnormals are flushed in some operations and not in others)."""
    m = jnp.max(jnp.abs(v), axis=-1, keepdims=True)
    ok = m > jnp.finfo(m.dtype).tiny
    u = v / jnp.where(ok, m, 1.0)
    norm = jnp.sqrt(jnp.where(ok, jnp.sum(u * u, axis=-1, keepdims=True), 1.0))
    return jnp.where(ok, u / norm, 0.0), jnp.where(ok, m * norm, 0.0)


def safe_pow(x: jax.Array, s: jax.Array) -> jax.Array:
    """x**s for x >= 0, s >= 0 as GL/Mesa define it: pow(0, s) = 0 for s > 0, pow(x, 0) = 1."""
    pos = x > 0
    val = jnp.exp(s * jnp.log(jnp.where(pos, x, 1.0)))
    return jnp.where(pos, val, jnp.where(s == 0, 1.0, 0.0))


def materialize(x: jax.Array) -> jax.Array:
    """`x`, computed once: XLA does not fuse across a conditional whose predicate it cannot fold
    (`lax.optimization_barrier` is dropped by XLA:CPU). Without it XLA fuses the last stage of
    the lighting equation (Σ over lights, material products, clamp) into the per-fragment
    gather that follows, recomputing it for every fragment corner instead of once per vertex
    (measured: 2-7x slower re-shading at 512²-1024², docs/benchmarks.md)."""
    if x.shape[0] == 0:
        return x
    return jax.lax.cond(jnp.isfinite(x[0, 0]), lambda: x, lambda: jnp.full_like(x, jnp.nan))


def _eye_light(light: Light, modelview: np.ndarray, dtype) -> tuple[jax.Array, jax.Array]:
    """GL_POSITION (4,) and GL_SPOT_DIRECTION (3,) in eye coordinates."""
    if light.frame == "world":
        m = jnp.asarray(modelview, dtype)
        return m @ light.position, m[:3, :3] @ light.spot_direction
    return light.position, light.spot_direction


def shade_vertices(key: LightingKey, lighting: Lighting, eye_positions: jax.Array,
                   eye_normals: jax.Array, material: jax.Array, modelview: np.ndarray,
                   material_names: tuple[str, ...]) -> tuple[jax.Array, jax.Array | None]:
    """Clamped RGB vertex colors.

    eye_positions, eye_normals: (V, 3) eye space (normals need not be unit); material: (V,) int
    index into `material_names` (names of `lighting.materials`: a pytree dict does not keep
    its order, so the mesh's order is passed explicitly); modelview: (4, 4) viewing matrix for
    world-frame lights. Returns (front (V, 3), back (V, 3) or None): back is lit with −n and
    the back material, computed only with two-sided lighting."""
    sides = (False, True) if key.two_side else (False,)
    out = _shade(key, lighting, eye_positions, eye_normals, material, modelview,
                 material_names, sides)
    return out[0], (out[1] if key.two_side else None)


def shade_points(key: LightingKey, lighting: Lighting, eye_positions: jax.Array,
                 eye_normals: jax.Array, material: jax.Array, modelview: np.ndarray,
                 material_names: tuple[str, ...], back: jax.Array | None = None) -> jax.Array:
    """Clamped (V, 3) colors of points each lit on one side: `back` (V,) bool chooses −n and
    the back material per point (two-sided lighting of the faces the points lie on), None the
    front side for all. Per-fragment lighting uses it; arguments as for `shade_vertices`."""
    side = jnp.asarray(back, bool) if back is not None and key.two_side else False
    return _shade(key, lighting, eye_positions, eye_normals, material, modelview,
                  material_names, (side,))[0]


def _shade(key, lighting, eye_positions, eye_normals, material, modelview, material_names,
           sides: tuple) -> list[jax.Array]:
    """One clamped (V, 3) color per side in `sides`: False (front), True (back) or a (V,)
    bool array (back where True). What does not depend on the side (each light's direction,
    attenuation, spot factor, n·VP and n·h) is computed once."""
    dtype = eye_positions.dtype
    mats = [lighting.materials[n] for n in material_names]

    def table(field, rear):
        return jnp.stack([getattr(m.back_or_front if rear else m, field) for m in mats]
                         ).astype(dtype)[material]

    def gather(field, side):
        if isinstance(side, bool):
            return table(field, side)
        rear, front = table(field, True), table(field, False)
        return jnp.where(jnp.asarray(side).reshape((-1,) + (1,) * (front.ndim - 1)), rear, front)

    def sign(side):
        return (-1.0 if side else 1.0) if isinstance(side, bool) else \
            jnp.where(jnp.asarray(side)[:, None], -1.0, 1.0).astype(dtype)

    n, _ = normalize(eye_normals)
    if key.local_viewer:
        ve, _ = normalize(-eye_positions)
    else:
        ve = jnp.array([0.0, 0.0, 1.0], dtype)
    signs = [sign(side) for side in sides]
    shin = [gather("shininess", side).reshape(-1, 1) for side in sides]
    acc = [[0.0, 0.0, 0.0] for _ in sides]  # A, D, S per side: light reaching each point
    for terms in _each_light(key, lighting, lambda lk, light: _light_terms(
            lk, light, modelview, eye_positions, n, ve, signs, shin)):
        for k, (a, d, s) in enumerate(terms):
            acc[k][0] = acc[k][0] + a
            acc[k][1] = acc[k][1] + d
            if s is not None:
                acc[k][2] = acc[k][2] + s
    g = lighting.light_model.ambient[:3].astype(dtype)
    out = []
    for side, (a_sum, d_sum, s_sum) in zip(sides, acc):
        c = (gather("emission", side)[:, :3] + gather("ambient", side)[:, :3] * (g + a_sum)
             + gather("diffuse", side)[:, :3] * d_sum + gather("specular", side)[:, :3] * s_sum)
        out.append(materialize(jnp.clip(jnp.broadcast_to(c, eye_positions.shape), 0.0, 1.0)))
    return out


def _each_light(key: LightingKey, lighting: Lighting, terms) -> list:
    """[terms(light key, light)] for the enabled lights, in GL's order. Lights of one key are
    computed together, as one batch (`jax.vmap`): the program holds each key's code once, not
    once per light (the thesis' five lights compile as one or two). The caller adds them up
    one by one, in GL's order, as it would the lights' own terms."""
    groups: dict = {}
    for i, (lk, light) in enumerate(zip(key.lights, lighting.lights)):
        if lk is not None:
            groups.setdefault((lk, jax.tree_util.tree_structure(light)), []).append((i, light))
    out = {}
    for (lk, _), members in groups.items():
        if len(members) == 1:
            out[members[0][0]] = terms(lk, members[0][1])
            continue
        stacked = jax.tree_util.tree_map(lambda *xs: jnp.stack(xs), *[l for _, l in members])
        batch = jax.vmap(lambda light, lk=lk: terms(lk, light))(stacked)
        for j, (i, _) in enumerate(members):
            out[i] = jax.tree_util.tree_map(lambda x, j=j: x[j], batch)
    return [out[i] for i in sorted(out)]


def _light_terms(lk: LightKey, light: Light, modelview, eye_positions, n, ve, signs,
                 shin) -> list[tuple]:
    """One light's (ambient (V, 3), diffuse (V, 3), specular (V, 3) or None) reaching the
    points, per side: its attenuation and spot factor times its colors, n·VP and n·h."""
    dtype = eye_positions.dtype
    pos, spot_dir = _eye_light(light, modelview, dtype)
    if lk.directional:
        vp, _ = normalize(pos[:3])
        vp = jnp.broadcast_to(vp, eye_positions.shape)
        dist = None
    else:
        vp, dist = normalize(pos[:3] / pos[3] - eye_positions)
    scale = jnp.ones(eye_positions.shape[:1] + (1,), dtype)
    if lk.attenuated:
        den = (light.constant_attenuation + light.linear_attenuation * dist
               + light.quadratic_attenuation * dist * dist)
        scale = scale / jnp.maximum(den, ATTENUATION_FLOOR)
    if lk.spot:
        sd, _ = normalize(spot_dir)
        t = jnp.maximum(jnp.sum(-vp * sd, axis=-1, keepdims=True), 0.0)
        inside = t > jnp.maximum(jnp.cos(jnp.deg2rad(light.spot_cutoff)), 0.0)
        cone = jnp.where(inside, safe_pow(t, light.spot_exponent), 0.0)
        scale = scale * jnp.where(light.spot_cutoff == 180.0, 1.0, cone)
    ndl = jnp.sum(n * vp, axis=-1, keepdims=True)
    if lk.specular:
        h, _ = normalize(vp + ve)
        ndh = jnp.sum(n * h, axis=-1, keepdims=True)
    out = []
    for k, sg in enumerate(signs):
        a = scale * light.ambient[:3]
        d = scale * jnp.maximum(sg * ndl, 0.0) * light.diffuse[:3]
        s = None
        if lk.specular:
            hl = safe_pow(jnp.maximum(sg * ndh, 0.0), shin[k])
            s = scale * jnp.where(sg * ndl > 0, hl, 0.0) * light.specular[:3]
        out.append((a, d, s))
    return out
