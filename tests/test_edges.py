"""The lighting equation's edges, pinned with exact hand-computed expectations: the spot cone
(Mesa's strict test t > cos(cutoff), cos clamped at 0), the n·VP = 0 edge (no diffuse and no
highlight where n·VP <= 0), shininess 0 and pow(0, s), a vertex exactly at a positional light,
a zero normal, zero-area triangles. Each in float32 and float64 where it matters; some found
by the stress tests (tests/test_stress.py) and kept here as regressions."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from model.agreement import agreement
from model import (Camera, Light, Lighting, LightModel, Material, Mesh, Scene, View, astype,
                   generic_key, image, lighting_key, prepare, shade_vertices, vertex_colors)
from model.lighting import ATTENUATION_FLOOR, safe_pow
from strategies import all_finite, bad_leaves, unit

F32, F64 = jnp.float32, jnp.float64

BLACK = (0.0, 0.0, 0.0, 1.0)
WHITE = (1.0, 1.0, 1.0, 1.0)


def shade1(lights, P, N, mat: Material, dtype, local_viewer=False, two_side=False,
           global_ambient=BLACK):
    """Colors of eye-space vertices P (V, 3), normals N (V, 3), through the specialized and the
    generic code (which must agree exactly); returns (front, back or None) as float64 numpy."""
    lighting = astype(Lighting(tuple(lights), {"m": mat},
                               LightModel.make(ambient=global_ambient, local_viewer=local_viewer,
                                               two_side=two_side)), dtype)
    v = len(P)  # padded to 8 vertices: eager JAX compiles its operations once per shape
    P = np.concatenate([P, np.repeat(np.asarray(P)[-1:], 8 - v, 0)])
    N = np.concatenate([N, np.repeat(np.asarray(N)[-1:], 8 - v, 0)])
    out = []
    for key in (lighting_key(lighting), generic_key(lighting)):
        f, b = shade_vertices(key, lighting, jnp.asarray(P, dtype), jnp.asarray(N, dtype),
                              jnp.zeros(8, jnp.int32), np.eye(4), ("m",))
        out.append((np.asarray(f, np.float64)[:v],
                    None if b is None else np.asarray(b, np.float64)[:v]))
    np.testing.assert_array_equal(out[0][0], out[1][0])
    return out[0]


DIFFUSE_ONLY = Material.make(ambient=BLACK, diffuse=WHITE, specular=BLACK, emission=BLACK)


def _spot_colors(cutoff, exponent, directions, dtype):
    """A spot at the eye-space origin pointing down -z (no attenuation, white diffuse), vertices
    at unit distance along `directions` with normals facing it: the color is the spot factor."""
    u = unit(directions)
    spot = Light.make(0, position=(0, 0, 0, 1), spot_direction=(0, 0, -1), spot_cutoff=cutoff,
                      spot_exponent=exponent, specular=BLACK)
    return shade1([spot], u, -u, DIFFUSE_ONLY, dtype)[0][:, 0]


@pytest.mark.parametrize("dtype", [F32, F64], ids=["float32", "float64"])
def test_spot_cone_edge_is_strict(dtype):
    """Mesa's cone: spot = t^exponent where t > cos(cutoff) (strict), cos clamped at 0, else 0.
    Exact cases: cutoff 0 and t = 1 (on the axis), cutoff 90 and t = 0 (perpendicular): on the
    edge, unlit; just inside, t^exponent; behind a 90° spot, unlit (regression: float32's
    cos 90° = -4.4e-8 used to admit t = 0, lighting the whole half-space behind the spot when
    the exponent was 0); cutoff 180, lit everywhere."""
    axis, perp, behind = (0, 0, -1), (1, 0, 0), (0, 0, 1)
    np.testing.assert_array_equal(_spot_colors(0.0, 0.0, [axis, perp, behind], dtype), 0.0)
    for e in (0.0, 1.0, 128.0):
        c = _spot_colors(90.0, e, [perp, behind, (0.0, 1.0, 0.0), (1e-3, 0.0, -1.0),
                                   (1.0, 0.0, -1e-3), axis], dtype)
        np.testing.assert_array_equal(c[:3], 0.0)          # on the edge and behind: unlit
        t = np.array([1 / np.sqrt(1 + 1e-6), 1e-3 / np.sqrt(1 + 1e-6), 1.0])
        np.testing.assert_allclose(c[3:], np.clip(t ** e, 0, 1), rtol=1e-5, atol=1e-30)
    c = _spot_colors(60.0, 3.0, [(0.9, 0.0, -0.3), (0.6, 0.0, -0.8), (np.sqrt(3), 0, -1.0 - 1e-5)],
                     dtype)
    t_edge = (1.0 + 1e-5) / np.hypot(np.sqrt(3), 1.0 + 1e-5)  # cos 60° + 4.3e-6: just inside
    np.testing.assert_allclose(c, [0.0, 0.8 ** 3, t_edge ** 3], rtol=1e-5)
    np.testing.assert_array_equal(_spot_colors(180.0, 128.0, [axis, perp, behind], dtype), 1.0)
    # within float32 rounding of the edge the dtype decides: cos(0.001°) = 1 - 1.5e-10 rounds to
    # 1 in float32 (as Mesa's cosf does), so the on-axis vertex is on the edge there, inside in
    # float64.
    assert _spot_colors(1e-3, 0.0, [axis], dtype)[0] == (0.0 if dtype == F32 else 1.0)


@pytest.mark.parametrize("dtype", [F32, F64], ids=["float32", "float64"])
def test_n_dot_l_edge_has_no_diffuse_and_no_highlight(dtype):
    """n·VP = 0 exactly (light along +x, normal +z, infinite viewer: n·h = 0.707 > 0): no diffuse
    and no highlight (f_i = 0), whatever the shininess, on both sides of a two-sided vertex;
    just over the edge (n·VP = 1e-3) the highlight is on, (n·h)^s, 1 at shininess 0."""
    light = Light.make(0, position=(1, 0, 0, 0), ambient=(0.2, 0.2, 0.2, 1), diffuse=WHITE,
                       specular=WHITE)
    P = np.zeros((3, 3)) + [0, 0, -5]
    N = np.array([(0, 0, 1), (-1e-3, 0, 1), (1e-3, 0, 1)], np.float64)
    for s in (0.0, 10.0, 128.0):
        m = Material.make(ambient=(0.1, 0.2, 0.3, 1), diffuse=(0.5, 0.5, 0.5, 1),
                          specular=(0.25, 0.25, 0.25, 1), emission=(0.05, 0.05, 0.05, 1),
                          shininess=s)
        front, back = shade1([light], P, N, m, dtype, two_side=True,
                             global_ambient=(0.1, 0.1, 0.1, 1))
        ambient_only = 0.05 + np.array([0.1, 0.2, 0.3]) * (0.1 + 0.2)  # (0.08, 0.11, 0.14)
        np.testing.assert_allclose(front[:2], [ambient_only] * 2, rtol=1e-6)
        np.testing.assert_allclose(back[[0, 2]], [ambient_only] * 2, rtol=1e-6)
        n = unit(N[2])
        ndh = n @ unit([1.0, 0.0, 1.0])
        lit = ambient_only + 0.5 * n[0] + 0.25 * (1.0 if s == 0 else ndh ** s)
        np.testing.assert_allclose(front[2], lit, rtol=2e-5)
        # the back of N[1] has n·VP = +1e-3 but n·h < 0: diffuse, and a highlight only at
        # shininess 0 (factor 1 wherever n·VP > 0)
        np.testing.assert_allclose(back[1], ambient_only + 0.5 * n[0] + 0.25 * (s == 0), rtol=2e-5)


@pytest.mark.parametrize("dtype", [F32, F64], ids=["float32", "float64"])
def test_shininess_zero_and_pow_zero(dtype):
    """Shininess 0: the highlight factor is 1 wherever n·VP > 0, even where n·h <= 0; shininess
    s > 0 and n·h = 0 exactly: pow(0, s) = 0. Light along +x, infinite viewer, normal
    (1, 0, -1)/√2: n·VP = 0.7071, h = (1, 0, 1)/√2, n·h = 0 exactly."""
    light = Light.make(0, position=(1, 0, 0, 0), diffuse=WHITE, specular=WHITE)
    P, N = np.array([(0, 0, -5.0), (0, 0, -5.0)]), np.array([(1, 0, -1.0), (3, 0, 4.0)])
    for s, highlight in ((0.0, [1.0, 1.0]), (5.0, [0.0, None]), (128.0, [0.0, None])):
        m = Material.make(ambient=BLACK, diffuse=(0.5, 0.5, 0.5, 1), specular=(0.3, 0.3, 0.3, 1),
                          emission=BLACK, shininess=s)
        c = shade1([light], P, N, m, dtype)[0][:, 0]
        ndh1 = unit([3, 0, 4.0]) @ unit([1, 0, 1.0])
        expect = [0.5 / np.sqrt(2) + 0.3 * highlight[0],
                  0.5 * 0.6 + 0.3 * (1.0 if s == 0 else ndh1 ** s)]
        np.testing.assert_allclose(c, expect, rtol=2e-6, atol=1e-7)


@pytest.mark.parametrize("dtype", [F32, F64], ids=["float32", "float64"])
def test_safe_pow_edges_and_gradients(dtype):
    """pow(0, s) = 0 for s > 0, pow(x, 0) = 1 (pow(0, 0) = 1), pow(x, s) = x^s; gradients at the
    edges are finite (0 at x = 0, where the true derivative in x may be infinite)."""
    x = jnp.asarray([0.0, 0.0, 0.0, 0.25, 1.0, 0.5], dtype)
    s = jnp.asarray([0.0, 1e-3, 128.0, 0.5, 128.0, 0.0], dtype)
    np.testing.assert_allclose(np.asarray(safe_pow(x, s)), [1, 0, 0, 0.5, 1, 1], rtol=1e-6)
    gx, gs = jax.grad(lambda x, s: jnp.sum(safe_pow(x, s)), argnums=(0, 1))(x, s)
    assert all_finite((gx, gs))
    np.testing.assert_array_equal(np.asarray(gx)[:3], 0.0)


@pytest.mark.parametrize("dtype", [F32, F64], ids=["float32", "float64"])
def test_vertex_at_a_positional_light_and_zero_normal(dtype):
    """A vertex exactly at a positional light: VP = 0, so no diffuse, no highlight, outside any
    spot (t = 0); only the ambient term, attenuated by 1/k_c. With k_c = 0 GL divides by zero;
    the model floors the denominator at ATTENUATION_FLOOR, saturating (finitely) the channels
    the light's ambient reaches (regression: it used to give NaN). A zero normal: no diffuse and
    no highlight. Values and float64 gradients finite."""
    m = Material.make(ambient=(0.5, 0.4, 0.0, 1), diffuse=WHITE, specular=WHITE,
                      emission=(0.1, 0.0, 0.0, 1), shininess=20.0)
    at = np.array([(1.0, 2.0, -3.0)] * 2)
    N = np.array([(0, 0, 1.0), (0, 0, 0.0)])
    for kc, spot, expect_ambient in ((0.5, 180.0, 0.3 / 0.5), (0.0, 180.0, np.inf),
                                     (0.0, 45.0, 0.0)):
        light = Light.make(0, position=(1, 2, -3, 1), ambient=(0.3, 0.3, 0.3, 1),
                           constant_attenuation=kc, quadratic_attenuation=1.0, spot_cutoff=spot,
                           spot_direction=(0, 0, -1))
        c = shade1([light], at, N, m, dtype, global_ambient=(0.2, 0.2, 0.2, 1))[0]
        a_total = 0.2 + expect_ambient
        expect = np.clip([0.1 + 0.5 * a_total, 0.4 * a_total, 0.0], 0, 1)
        np.testing.assert_allclose(c, [expect, expect], rtol=1e-6)
        lighting = astype(Lighting((light,), {"m": m}, LightModel.make()), F64)
        arrays, static = eqx.partition(lighting, eqx.is_array)
        key = generic_key(lighting)

        def loss(a, p, n, key=key, static=static):
            return jnp.sum(shade_vertices(key, eqx.combine(a, static), p, n,
                                          jnp.zeros(2, jnp.int32), np.eye(4), ("m",))[0])

        g = jax.grad(loss, argnums=(0, 1, 2))(arrays, jnp.asarray(at), jnp.asarray(N))
        assert all_finite(g), bad_leaves(g)
    assert 1 / ATTENUATION_FLOOR < np.finfo(np.float32).max ** 0.5  # att² stays finite in float32


def test_only_zero_area_triangles_draw_nothing():
    """A mesh of zero-area triangles only (a repeated vertex, collinear vertices, an edge-on
    one): no fragments, the image is the background, nothing fails."""
    pos = np.array([(0, 0, 0), (1, 0, 0), (2, 0, 0), (0, 1, 0), (0, 0, 1)], np.float64)
    tri = np.array([(0, 1, 2), (0, 0, 3), (3, 3, 3)], np.int32)
    mesh = Mesh(pos, np.array([(0, 0, 1.0)] * 5), np.zeros(5, np.int32), tri,
                np.full(3, 2, np.int8), np.arange(3, dtype=np.int32), ("m",))
    cam = Camera.make(width=16, height=12, eye=(0.5, 0.5, 5), center=(0.5, 0.5, 0))
    scene = Scene(16, 12, Lighting((Light.make(0),), {"m": Material.make()}, LightModel.make()),
                  mesh, (View(cam),), background=(0.1, 0.2, 0.3))
    geometry = prepare(scene)
    assert len(geometry.frags.pixel) == 0
    front, back = vertex_colors(geometry, scene.lighting)
    assert front.shape == (0, 3) and back is None
    img = np.asarray(image(geometry, scene.lighting))
    np.testing.assert_allclose(img, np.broadcast_to([0.1, 0.2, 0.3], img.shape), rtol=1e-6)


def test_cutoff_90_exponent_0_against_mesa(gl):
    """Regression, against Mesa: a 90° spot with exponent 0 lights exactly the half-space in
    front of it (Mesa clamps cos(cutoff) at 0); float32 once lit the half behind it too."""
    quad = Mesh(np.array([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)], np.float64),
                np.array([(0, 0, 1.0)] * 4), np.zeros(4, np.int32),
                np.array([(0, 1, 2), (0, 2, 3)], np.int32), np.zeros(2, np.int8),
                np.zeros(2, np.int32), ("m",))
    cam = Camera.make("ortho", width=32, height=32, near=0.5, far=10.0, eye=(0, 0, 5),
                      center=(0, 0, 0))
    for sd in ((0, 0, 1.0), (1.0, 0, 0), (1.0, 0.3, 0.2)):
        spot = Light.make(0, position=(0, 0, 1, 1), spot_direction=sd, spot_cutoff=90.0,
                          spot_exponent=0.0, frame="world")
        scene = Scene(32, 32, Lighting((spot,), {"m": Material.make()},
                                       LightModel.make(ambient=BLACK)), quad, (View(cam),))
        agreement(scene, gl(scene)).assert_ok(f"spot direction {sd}")


def test_normalize_of_tiny_vectors_under_jit_is_unit():
    """Regression (the stress test's float32 case: a vertex 1.7e-7 from the eye with an
    eye-frame light straight ahead of it, so VP + VE is 3.5e-8 long): XLA's vectorized
    1/sqrt went wrong for such tiny lengths (2.1 times too long, n·h = 2.1, (n·h)^128 = inf,
    inf·0 = NaN). Normalized in a batch under jit, float32 and float64, every length."""
    from model.lighting import normalize

    lengths = np.array([3.5457134e-08, 1e-12, 1e-19, 1e-30, 1e-37, 0.0, 1.0, 1e20])
    v = np.stack([lengths, 0.3 * lengths, 0 * lengths], axis=1)
    for dtype in (F32, F64):
        u, n = jax.jit(normalize)(jnp.asarray(np.repeat(v, 4, axis=0), dtype))
        u, n = np.asarray(u, np.float64), np.asarray(n, np.float64)[:, 0]
        live = np.repeat(lengths, 4) > float(jnp.finfo(dtype).tiny)  # the largest component
        np.testing.assert_allclose(np.linalg.norm(u[live], axis=1), 1.0, rtol=1e-6)
        np.testing.assert_allclose(n[live], np.repeat(np.hypot(lengths, 0.3 * lengths), 4)[live],
                                   rtol=1e-6)
        assert np.all(u[~live] == 0) and np.all(np.isfinite(u))


def test_vertex_at_the_eye_with_an_eye_frame_spot_ahead_is_finite():
    """Regression of tests/test_stress.py::test_vertex_colors_and_every_gradient_finite's
    float32 failure: three black lights with attenuation (0, 0, 0) (the model's attenuation
    floor makes their factor 1e15), a material of shininess 128, a local viewer, two-sided; the
    vertex 1.7e-7 from the eye, facing the eye-frame spot straight ahead at (8.98, 0, 0)."""
    black = dict(ambient=BLACK, diffuse=BLACK, specular=BLACK, constant_attenuation=0.0,
                 linear_attenuation=0.0, quadratic_attenuation=0.0, spot_direction=(1, 0, 0))
    lights = (Light.make(0, position=(1, 0, 0, 0), frame="eye", spot_cutoff=0.0, **black),
              Light.make(1, position=(8.9768715, 0, 0, 1), frame="world", spot_cutoff=0.0,
                         **black),
              Light.make(2, position=(8.9768715, 0, 0, 1), frame="eye", spot_cutoff=0.0,
                         **black))
    m = Material.make(ambient=BLACK, diffuse=BLACK, specular=BLACK, emission=BLACK,
                      shininess=128.0)
    lighting = Lighting(lights, {"m": m}, LightModel.make(local_viewer=True, two_side=True))
    P = np.tile([1.66005378e-07, 0.0, 0.0], (16, 1))
    N = np.tile([8.97687149, 0.0, 0.0], (16, 1))
    key = generic_key(lighting)
    for dtype in (F32, F64):
        shade = jax.jit(lambda l, p, n: shade_vertices(key, l, p, n, jnp.zeros(16, jnp.int32),
                                                       np.eye(4), ("m",)))
        front, back = shade(astype(lighting, dtype), jnp.asarray(P, dtype), jnp.asarray(N, dtype))
        assert np.all(np.isfinite(np.asarray(front))) and np.all(np.isfinite(np.asarray(back)))
        np.testing.assert_array_equal(np.asarray(front), 0.0)
