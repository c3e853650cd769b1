"""Hypothesis strategies for valid OpenGL lighting states with every boundary value GL
admits, and float64 numpy helpers that say where float32 may legitimately differ (the
stress tests, tests/test_stress.py). STRESS_FACTOR=k in the environment multiplies every
test's example count (a soak run)."""

from __future__ import annotations

import os
from dataclasses import replace

import jax
import jax.numpy as jnp
import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from model import Light, Lighting, Material

FACTOR = max(1, int(os.environ.get("STRESS_FACTOR", "1")))
HEALTH = [HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much]


def stress(n: int):
    """hypothesis settings for a test of n examples (times STRESS_FACTOR), no deadline."""
    return settings(max_examples=n * FACTOR, deadline=None, suppress_health_check=HEALTH,
                    print_blob=True)


# ------------------------------------------------------------------------------- strategies
def bounded(lo: float, hi: float, *edges: float):
    """A float in [lo, hi], the edges (default lo and hi) drawn often on their own."""
    return st.one_of(st.sampled_from(edges or (lo, hi)),
                     st.floats(lo, hi, allow_nan=False, allow_infinity=False))


UNIT = bounded(0.0, 1.0)
RGBA = st.tuples(UNIT, UNIT, UNIT).map(lambda c: (*c, 1.0))
SHININESS = bounded(0.0, 128.0, 0.0, 128.0, 1.0)
EXPONENT = bounded(0.0, 128.0, 0.0, 128.0, 1.0)
CUTOFF = st.one_of(st.sampled_from([0.0, 90.0, 180.0, 180.0]), st.floats(0.0, 90.0))
ATTEN = bounded(0.0, 2.0, 0.0, 1.0)
SCALE = st.one_of(st.sampled_from([1e-3, 1.0, 1e4]), st.floats(-3.0, 4.0).map(lambda e: 10.0 ** e))
AXES = [(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, 1.0),
        (0.0, 0.0, -1.0)]
COMPONENT = st.floats(-1.0, 1.0, allow_nan=False)
DIRECTION = st.one_of(st.sampled_from(AXES),
                      st.tuples(COMPONENT, COMPONENT, COMPONENT).filter(
                          lambda v: np.linalg.norm(v) > 1e-3))
SPOT_DIRECTION = st.one_of(DIRECTION, st.just((0.0, 0.0, 0.0)))  # valid GL; the model: no cone


def material(shininess=SHININESS, back: bool = False):
    inner = st.builds(lambda a, d, s, e, n: Material.make(ambient=a, diffuse=d, specular=s,
                                                          emission=e, shininess=n),
                      RGBA, RGBA, RGBA, RGBA, shininess)
    if not back:
        return inner
    return st.builds(lambda m, b: replace(m, back=b), inner, inner)


@st.composite
def light(draw, index: int, directional: bool | None = None, frame: str | None = None,
          scale: float = 1.0, spot_direction=SPOT_DIRECTION, cutoff=CUTOFF, atten=ATTEN):
    """A GL light; positional lights at about `scale` from the origin, their point exactly
    P/w (w a power of two or -1), attenuation scaled so images look alike at every scale."""
    if directional is None:
        directional = draw(st.booleans())
    if frame is None:
        frame = draw(st.sampled_from(["eye", "world"]))
    d = np.asarray(draw(DIRECTION))
    if directional:
        position = (*d, 0.0)
    else:
        w = draw(st.sampled_from([1.0, 2.0, 0.5, -1.0]))
        p = d * scale * draw(st.sampled_from([1.0, 2.5]))
        position = (*(p * w), w)
    k = [draw(atten), draw(atten), draw(atten)]
    return Light.make(index, ambient=draw(RGBA), diffuse=draw(RGBA), specular=draw(RGBA),
                      position=position, spot_direction=draw(spot_direction),
                      spot_exponent=draw(EXPONENT), spot_cutoff=draw(cutoff),
                      constant_attenuation=k[0], linear_attenuation=k[1] / scale,
                      quadratic_attenuation=k[2] / scale ** 2, frame=frame)


# ------------------------------------------------------------------ helpers in float64 numpy
def unit(v):
    v = np.asarray(v, np.float64)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(n > 0, v / np.where(n > 0, n, 1.0), 0.0)


def rounded_to_f32(x):
    """x rounded to float32 (kept as float64): the inputs both dtypes see exactly."""
    return np.asarray(np.asarray(x, np.float32), np.float64)


def eye_light(light: Light, modelview) -> tuple[np.ndarray, np.ndarray]:
    """GL_POSITION (4,) and GL_SPOT_DIRECTION (3,) in eye coordinates, float64."""
    p, sd = np.asarray(light.position, np.float64), np.asarray(light.spot_direction, np.float64)
    if light.frame == "world":
        m = np.asarray(modelview, np.float64)
        return m @ p, m[:3, :3] @ sd
    return p, sd


def near_edges(lighting: Lighting, modelview, P, N, local_viewer: bool) -> np.ndarray:
    """(V,) bool: vertices within float32 rounding of a discontinuity of the lighting function,
    where float32 and float64 may legitimately land on different sides of it.

    float32 rounds the eye-space vertex and light positions to ~6e-8 of their magnitude, and
    every dot product to ~1e-7; a vertex is flagged when, for some enabled light,
      - |n·VP| < 1e-4 (the f_i switch: the highlight (n·h)^s jumps on at n·VP = 0),
      - |t - cos(cutoff)| < 1e-4 for a spot (the cone edge; at cutoff >= 90 this is t = 0),
      - |n·h| < 1e-4 (for small shininess s, x^s jumps from 0 to ~1 just above x = 0),
      - |VP + VE| < 1e-3 (the half vector of opposite directions is undefined),
      - its distance to a positional light is below 1% of their eye-space magnitudes (VP is
        then as uncertain as the rounding over that distance, and s up to 128 amplifies it).
    Zero normals and a vertex exactly at a light are not flagged: both dtypes compute the same
    exact zeros there (VP = 0, n = 0), so such vertices are held to 1/255 like any other."""
    P, N = np.asarray(P, np.float64), np.asarray(N, np.float64)
    n = unit(N)
    has_n = np.linalg.norm(N, axis=1) > 0
    ve = unit(-P) if local_viewer else np.broadcast_to([0.0, 0.0, 1.0], P.shape)
    flag = np.zeros(len(P), bool)
    for light in lighting.lights:
        if not light.enabled:
            continue
        pos, sd = eye_light(light, modelview)
        if pos[3] == 0:
            vp = np.broadcast_to(unit(pos[:3]), P.shape)
        else:
            d = pos[:3] / pos[3] - P
            dist = np.linalg.norm(d, axis=1)
            mag = np.maximum(np.linalg.norm(P, axis=1), np.linalg.norm(pos[:3] / pos[3]))
            flag |= (dist > 0) & (dist < 1e-2 * mag)
            vp = unit(d)
        ndl = np.sum(n * vp, axis=1)
        h = vp + ve
        ndh = np.sum(n * unit(h), axis=1)
        flag |= has_n & ((np.abs(ndl) < 1e-4) | (np.abs(ndh) < 1e-4))
        flag |= np.linalg.norm(h, axis=1) < 1e-3
        cutoff = float(np.asarray(light.spot_cutoff))
        if cutoff != 180.0:
            t = np.maximum(np.sum(-vp * unit(sd), axis=1), 0.0)
            flag |= np.abs(t - max(np.cos(np.radians(cutoff)), 0.0)) < 1e-4
    return flag


def all_finite(tree) -> bool:
    return all(bool(jnp.all(jnp.isfinite(x))) for x in jax.tree_util.tree_leaves(tree))


def bad_leaves(tree) -> list[str]:
    """Paths of the non-finite leaves of a pytree."""
    return [jax.tree_util.keystr(p) for p, x in jax.tree_util.tree_flatten_with_path(tree)[0]
            if not bool(jnp.all(jnp.isfinite(x)))]
