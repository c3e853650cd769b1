"""Stress tests: random valid OpenGL states with every boundary, against the model and Mesa.

Hypothesis draws lighting states with every boundary value GL admits (shininess and spot exponent
0 and 128, cutoff 0, 90 and 180, zero and unit colors, zero attenuation terms, axis-aligned and
zero directions, local and infinite viewer, one- and two-sided, eye- and world-frame lights) and
geometry with the boundaries of the lighting equation built in: a vertex exactly at a positional
light, a vertex at the eye, normals perpendicular to a light direction, to the half vector and to
the view vector (grazing), vertices on a spot's axis, perpendicular to it and on its cone edge,
zero normals, zero-area triangles, edge-on views, scene scales from 1e-3 to 1e4 and the far plane
9999999. The number of examples is in each test's docstring; STRESS_FACTOR=k in the environment
multiplies every count (a soak run), the CI run uses the counts as written.

Discontinuities of the lighting function itself (documented and pinned with exact expectations in
tests/test_edges.py): the spot cone edge (Mesa's strict test t > cos(cutoff), cos clamped at
0) and the n·VP = 0 edge (f_i: no diffuse and no highlight where n·VP <= 0, even with n·h > 0).
"""

from __future__ import annotations

from dataclasses import replace
from functools import partial

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st

from model.agreement import agreement
from model import (Camera, Fragments, Light, Lighting, LightModel, Mesh, Scene, View,
                   ViewGeometry, astype, generic_key, image, lighting_key, prepare,
                   shade_vertices, to_uint8)
from model.mesh import merge
from model.shapes import box, sphere

from strategies import (COMPONENT, RGBA, SCALE, SHININESS, all_finite, bad_leaves, eye_light,
                        light, material, near_edges, rounded_to_f32, stress, unit)

F32, F64 = jnp.float32, jnp.float64


# --------------------------------------------- 1. vertex colors: finite values and gradients
NAMES = ("a", "b")  # material "a" has a back material, "b" has none: one pytree structure
V = 40              # vertices per example: one shape, so each key compiles once


@partial(jax.jit, static_argnums=0)
def _colors(key, lighting, pos, nrm, mat, mv):
    return shade_vertices(key, lighting, pos, nrm, mat, mv, NAMES)


@partial(jax.jit, static_argnums=0)
def _colors_and_gradients(key, lighting, pos, nrm, mat, mv, wf, wb):
    """(front, back) colors, and d/d(lighting arrays, positions, normals) of a weighted sum of
    both sides' colors (one compilation for both)."""
    arrays, static = eqx.partition(lighting, eqx.is_array)

    def loss(arrays, pos, nrm):
        f, b = shade_vertices(key, eqx.combine(arrays, static), pos, nrm, mat, mv, NAMES)
        return jnp.sum(wf * f) + jnp.sum(wb * b), (f, b)

    (_, colors), grads = jax.value_and_grad(loss, argnums=(0, 1, 2), has_aux=True)(arrays, pos, nrm)
    return colors, grads


def _rigid(rng, scale):
    """A random viewing matrix (rotation and a translation of about `scale`)."""
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.linalg.det(q))
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = q, rng.uniform(-2, 2, 3) * scale
    return rounded_to_f32(m)


@st.composite
def vertex_case(draw):
    """A lighting state of fixed structure (light 0 directional eye-frame, light 1 positional
    world-frame, light 2 positional eye-frame: the generic key, two-sided, viewer drawn) and
    V eye-space vertices with the boundaries of the lighting equation built in."""
    scale = draw(SCALE)
    local_viewer = draw(st.booleans())
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1)))
    mv = np.eye(4) if draw(st.booleans()) else _rigid(rng, scale)
    lights = (draw(light(0, True, "eye", scale)), draw(light(1, False, "world", scale)),
              draw(light(2, False, "eye", scale)))
    mats = {"a": draw(material(back=True)), "b": draw(material())}
    lighting = Lighting(lights, mats, LightModel.make(ambient=draw(RGBA), local_viewer=local_viewer, two_side=True))

    P = rng.uniform([-1, -1, -3], [1, 1, -0.5], (V, 3)) * scale
    N = rng.normal(size=(V, 3)) * rng.uniform(0.1, 10.0, (V, 1))  # GL_NORMALIZE: any length
    r = unit(rng.normal(size=(V, 3)))
    vp0 = unit(eye_light(lights[0], mv)[0][:3])
    pos1 = eye_light(lights[1], mv)[0]
    pos2, sd2 = eye_light(lights[2], mv)
    p1, p2, sd2 = pos1[:3] / pos1[3], pos2[:3] / pos2[3], unit(sd2)
    ve = lambda p: unit(-p) if local_viewer else np.array([0.0, 0.0, 1.0])
    P[0] = p2                                     # exactly at the eye-frame light
    P[1] = p1                                     # at the world-frame light (to rounding)
    N[2] = 0.0                                    # zero normal
    N[3] = np.cross(vp0, r[3])                    # perpendicular to the directional light
    N[4] = np.cross(unit(vp0 + ve(P[4])), r[4])  # perpendicular to its half vector
    N[5] = np.cross(unit(p2 - P[5]), r[5])       # perpendicular to a positional light
    N[6] = np.cross(ve(P[6]), r[6])               # grazing: perpendicular to the view vector
    P[7] = 0.0                                    # at the eye (local viewer: VE = 0)
    N[8], N[9] = vp0, -vp0                        # facing the light, facing away
    c = np.radians(float(np.asarray(lights[2].spot_cutoff)) % 180.0)
    perp = unit(np.cross(sd2, r[12])) if np.any(sd2) else r[12]
    P[10] = p2 + scale * sd2                      # on the spot axis (t = 1)
    P[11] = p2 + scale * perp                     # perpendicular to the axis (t = 0)
    P[12] = p2 + scale * (np.cos(c) * sd2 + np.sin(c) * perp)  # on the cone edge
    P[13] = p2 - scale * sd2                      # behind the spot
    N[10:14] = p2 - P[10:14]                      # facing the spot light
    mat = rng.integers(0, 2, V).astype(np.int32)
    w = rng.normal(size=(2, V, 3))
    return lighting, rounded_to_f32(P), rounded_to_f32(N), mat, mv, w


@stress(150)
@given(vertex_case())
def test_vertex_colors_and_every_gradient_finite(case):
    """150 examples. Both sides' vertex colors are finite and in [0, 1] in float32 and float64;
    the float64 gradient of a weighted color sum with respect to EVERY lighting parameter (and
    the vertex positions and normals) is finite; float32 agrees with float64 within 1/255 except
    at vertices within float32 rounding of a discontinuity (`near_edges`)."""
    lighting, P, N, mat, mv, w = case
    key = generic_key(lighting)  # every light runs its spot, attenuation and highlight code
    colors64, g = _colors_and_gradients(key, astype(lighting, F64), jnp.asarray(P),
                                        jnp.asarray(N), jnp.asarray(mat), jnp.asarray(mv),
                                        jnp.asarray(w[0]), jnp.asarray(w[1]))
    colors32 = _colors(key, astype(lighting, F32), jnp.asarray(P, F32), jnp.asarray(N, F32),
                       jnp.asarray(mat), jnp.asarray(mv, F32))
    out = {}
    for dt, (front, back) in ((F32, colors32), (F64, colors64)):
        c = np.stack([np.asarray(front, np.float64), np.asarray(back, np.float64)])
        assert np.all(np.isfinite(c)), f"{dt.__name__}: non-finite colors at vertices " \
            f"{np.flatnonzero(~np.all(np.isfinite(c), axis=(0, 2)))}"
        assert np.all((c >= 0) & (c <= 1))
        out[dt] = c
    assert all_finite(g), f"non-finite gradients: {bad_leaves(g)}"
    ok = ~near_edges(lighting, mv, P, N, lighting.light_model.local_viewer)
    diff = np.abs(out[F32] - out[F64]).max(axis=(0, 2))
    worst = int(np.argmax(np.where(ok, diff, -1)))
    assert diff[ok].max(initial=0) <= 1 / 255, f"float32-float64 at vertex {worst}: {diff[worst]}"


@stress(15)
@given(vertex_case(), st.data())
def test_specialized_keys_match_the_generic_code(case, data):
    """15 examples. The specialized code (`lighting_key`: a 180° spot skips the cone, (1, 0, 0)
    skips the attenuation, zero specular skips the highlight, disabled lights vanish) computes the
    same colors as the generic code, in float64, with lights switched to those special values."""
    lighting, P, N, mat, mv, _ = case
    lights = []
    for i, l in enumerate(lighting.lights):
        if data.draw(st.booleans(), f"plain {i}"):
            l = replace(l, spot_cutoff=jnp.asarray(180.0, F32),
                        constant_attenuation=jnp.asarray(1.0, F32),
                        linear_attenuation=jnp.asarray(0.0, F32),
                        quadratic_attenuation=jnp.asarray(0.0, F32))
        if data.draw(st.booleans(), f"no specular {i}"):
            l = replace(l, specular=jnp.zeros(4, jnp.float32))
        lights.append(replace(l, enabled=i == 0 or data.draw(st.booleans(), f"enabled {i}")))
    lighting = astype(Lighting(tuple(lights), lighting.materials, lighting.light_model), F64)
    args = (lighting, jnp.asarray(P), jnp.asarray(N), jnp.asarray(mat), np.asarray(mv))
    special = shade_vertices(lighting_key(lighting), *args, NAMES)
    generic = shade_vertices(generic_key(lighting), *args, NAMES)
    np.testing.assert_allclose(np.asarray(special), np.asarray(generic), rtol=0, atol=1e-12)


# ------------------------------------------------------- 2. images: float32 against float64
def _base_meshes():
    s = sphere(1.0, 16, 8, material="a")
    b = box(0.8, material="b")
    return s, replace(b, positions=b.positions + [1.9, -0.2, 0.3])


SPHERE, BOX = _base_meshes()


def boundary_mesh(light_point, mesa: bool = False) -> Mesh:
    """Open quad in the plane y = -1.2 (edge-on from an elevation of 0), a triangle with a zero
    normal, a triangle with a vertex exactly at `light_point` (world), and zero-area triangles:
    a repeated vertex and three collinear vertices. For Mesa (`mesa`) the zero normal and the
    vertex at the light are left out: Mesa normalizes them to NaN, GL leaves that undefined."""
    q = [(-1.5, -1.2, -1.5), (1.5, -1.2, -1.5), (1.5, -1.2, 1.5), (-1.5, -1.2, 1.5)]
    t = [(-1.8, 0.6, 0.9), (-1.0, 0.4, 1.1), (-1.4, 1.3, 1.0)]
    lp = [tuple(light_point), tuple(np.asarray(light_point) + [0.3, 0.0, 0.0]),
          tuple(np.asarray(light_point) + [0.0, 0.3, 0.05])]
    deg = [(0.0, 0.0, 1.5), (0.5, 0.2, 1.5), (0.5, 0.2, 1.5), (1.0, 0.4, 1.5)]  # 4 points
    pos = np.array(q + t + lp + deg + [(1.5, 0.6, 1.5)], np.float64)
    nrm = np.array([(0, 1, 0)] * 4 + [(0, 0, 0), (0.3, 0.2, 1.0), (0, 0, 1)] + [(0, 0, 1)] * 3
                   + [(0, 0, 1)] * 5, np.float64)
    tri = np.array([(0, 2, 1), (0, 3, 2), (4, 5, 6), (7, 8, 9), (10, 11, 12), (10, 12, 14),
                    (10, 11, 14)], np.int32)  # the last three: a repeated vertex, collinear
    if mesa:
        tri = tri[[0, 1, 4, 5, 6]]
    return Mesh(pos, nrm, np.zeros(len(pos), np.int32), tri, np.full(len(tri), 2, np.int8),
                np.arange(len(tri), dtype=np.int32), ("a",))


def mesa_light(index: int, scale: float):
    """Random lights without the vertex-exact boundaries that Mesa's float32 matrices cannot
    reproduce: axis-aligned light directions against the box's axis-aligned normals would put
    whole faces on the n·VP = 0 edge, where Mesa and the model may round to different sides; a
    zero spot direction, which Mesa normalizes to NaN; attenuation (0, 0, 0) of a positional
    light, where GL divides by zero (Mesa's inf · 0 is NaN; the model saturates finitely)."""
    generic = st.tuples(COMPONENT, COMPONENT, COMPONENT).filter(lambda v: np.linalg.norm(v) > 0.1)
    return light(index, scale=scale, spot_direction=generic).filter(
        lambda l: np.all(np.abs(unit(np.asarray(l.position[:3], np.float64))) > 1e-3)
        and (float(l.position[3]) == 0 or float(l.constant_attenuation) > 0
             or float(l.linear_attenuation) > 0 or float(l.quadratic_attenuation) > 0))


def _attenuated_or_spot(light: Light) -> bool:
    att = (float(light.constant_attenuation), float(light.linear_attenuation),
           float(light.quadratic_attenuation))
    return float(light.spot_cutoff) != 180.0 or (float(light.position[3]) != 0
                                                 and att != (1.0, 0.0, 0.0))


MESA_VIEWS = [(0.6, 0.35), (2.4, -0.5), (4.0, 0.0), (5.3, 1.0)]  # (azimuth, elevation)


@st.composite
def image_case(draw, width=40, height=30, mesa=False):
    """A sphere, a box, and the boundary mesh at scale `scale` (1e-3 .. 1e4), seen from a random
    direction (elevation 0 sees the quad edge-on) with gluPerspective(40, aspect, near, 9999999);
    1-3 lights of any kind, some disabled; viewer, sidedness and shade model drawn. `mesa`: what
    Mesa can be compared on (`mesa_light`, no NaN-normalized vertices, and shininess > 0 where a
    light is attenuated or a spot, the Mesa deviation in docs/opengl.md)."""
    scale = draw(SCALE)
    make = (lambda i: mesa_light(i, scale)) if mesa else (lambda i: light(i, scale=scale))
    lights = [draw(make(i)) for i in range(draw(st.integers(1, 3)))]
    lights = [replace(l, enabled=(i == 0 or draw(st.booleans()))) for i, l in enumerate(lights)]
    pos = next((np.asarray(l.position, np.float64) for l in lights if l.frame == "world"
                and float(l.position[3]) != 0), np.array([0.5, 1.5, 1.0, 1.0]))
    mesh = merge([SPHERE, BOX, boundary_mesh(rounded_to_f32(pos[:3] / pos[3] / scale), mesa)], NAMES)
    mesh = replace(mesh, positions=mesh.positions * scale)
    if mesa:  # a few fixed views: the model's eager JAX compiles once per array shape
        azimuth, elevation = draw(st.sampled_from(MESA_VIEWS))
    else:
        azimuth = draw(st.floats(0, 2 * np.pi))
        elevation = draw(st.one_of(st.just(0.0), st.floats(-1.2, 1.2)))  # 0: the quad edge-on
    d = np.array([np.cos(elevation) * np.sin(azimuth), np.sin(elevation),
                  np.cos(elevation) * np.cos(azimuth)])
    center = np.array([0.3, -1.2 if elevation == 0 else 0.0, 0.2]) * scale
    cam = Camera.make("perspective", width=width, height=height, fovy=40.0,
                      near=min(1.0, 0.5 * scale), far=9999999.0, eye=center + 7.0 * scale * d,
                      center=center, up=(0.0, 1.0, 0.0))
    shin = SHININESS
    if mesa and any(l.enabled and _attenuated_or_spot(l) for l in lights):
        # not 0, nor what float32 flushes to 0 (found: 1.4e-110 became 0 in glMaterialf) or
        # holds as a denormal (llvmpipe may flush that to 0 inside pow)
        shin = st.one_of(st.just(128.0), st.floats(1e-6, 128.0))
    mats = {"a": draw(material(shin, back=True)), "b": draw(material(shin))}
    lighting = Lighting(tuple(lights), mats,
                        LightModel.make(ambient=draw(RGBA), local_viewer=draw(st.booleans()),
                                        two_side=draw(st.booleans())))
    shade_model = draw(st.sampled_from(["smooth", "flat"]))
    return Drawn(Scene(width, height, lighting, mesh, (View(cam),), shade_model, (0.1, 0.2, 0.3)),
                 scale=scale, azimuth=azimuth, elevation=elevation, shade_model=shade_model)


class Drawn:
    """A drawn scene, reported by what was drawn (a failure report without the mesh arrays)."""

    def __init__(self, scene: Scene, **drawn):
        self.scene, self.drawn = scene, drawn

    def __repr__(self):
        return f"Drawn({self.drawn}, lighting={self.scene.lighting!r})"


def padded(g: ViewGeometry, vertices: int, fragments: int) -> ViewGeometry:
    """The same view with its vertex and fragment arrays padded to fixed lengths by repeating
    entry 0 (a repeated fragment writes the same color to the same pixel): eager JAX then reuses
    its compiled operations from example to example instead of compiling them per shape."""
    u, p = len(g.eye_positions), len(g.frags.pixel)
    iu = np.concatenate([np.arange(u), np.zeros(vertices - u, np.int64)])
    ip = np.concatenate([np.arange(p), np.zeros(fragments - p, np.int64)])
    f = g.frags
    frags = Fragments(f.width, f.height, f.pixel[ip], f.tri[ip], f.vertex[ip], f.bary[ip],
                      f.ndc[ip], f.front)
    return ViewGeometry(frags, g.eye_positions[iu], g.eye_normals[iu], g.material[iu],
                        g.clip[iu], g.modelview, None if g.flat_vertex is None else
                        g.flat_vertex[ip], g.background, g.material_names)


@stress(20)
@given(image_case())
def test_images_float32_float64_and_image_gradients(case):
    """20 examples. Images are finite; the float64 gradient of an image loss with respect to
    every lighting parameter is finite; float32 and float64 images agree within 1/255 (and their
    8-bit framebuffers within 1) at every pixel whose triangle has no vertex within float32
    rounding of a discontinuity (`near_edges`). Zero-area triangles draw nothing."""
    scene = case.scene
    geometry = prepare(scene)
    assume(len(geometry.frags.pixel) > 0)
    fixed = padded(geometry, len(scene.mesh.positions), scene.width * scene.height)
    lighting = scene.lighting
    key = lighting_key(lighting)
    imgs = {dt: np.asarray(image(fixed, astype(lighting, dt), key, dt), np.float64)
            for dt in (F32, F64)}
    for dt, img in imgs.items():  # interpolation with barycentrics summing to 1 ± ulp
        eps = 4 * np.finfo(dt).eps
        assert np.all(np.isfinite(img)) and np.all((img >= -eps) & (img <= 1 + eps)), dt.__name__
    lm = lighting.light_model
    flag = near_edges(lighting, geometry.modelview, geometry.eye_positions,
                      geometry.eye_normals, lm.local_viewer)
    # (the back color, lit with -n, has the same edges: |n·VP| and |n·h| do not change)
    frags = geometry.frags
    bad = np.zeros(frags.height * frags.width, bool)
    bad[frags.pixel] = flag[frags.vertex].any(axis=1)
    bad = bad.reshape(frags.height, frags.width)
    diff = np.abs(imgs[F32] - imgs[F64]).max(axis=-1)
    assert diff[~bad].max(initial=0) <= 1 / 255, f"float32-float64 difference {diff[~bad].max()}"
    q = np.abs(to_uint8(imgs[F32]).astype(int) - to_uint8(imgs[F64]).astype(int)).max(axis=-1)
    assert q[~bad].max(initial=0) <= 1
    assert not np.isin(frags.tri, len(scene.mesh.triangles) - np.array([1, 2, 3])).any(), \
        "a zero-area triangle produced fragments"

    arrays, static = eqx.partition(astype(lighting, F64), eqx.is_array)
    target = np.random.default_rng(0).uniform(0, 1, imgs[F64].shape)
    grad = jax.grad(lambda a: jnp.sum((image(fixed, eqx.combine(a, static), key, F64)
                                       - target) ** 2))(arrays)
    assert all_finite(grad), f"non-finite image gradients: {bad_leaves(grad)}"


# -------------------------------------------------------------------- 3. against Mesa
@stress(25)
@given(image_case(48, 36, mesa=True))
def test_against_mesa(gl, case):
    """25 examples: random lights (all kinds, boundary exponents and cutoffs 0, 90, 180),
    random materials (shininess 0 only without attenuation or spots), both viewer models, one-
    and two-sided, smooth and flat, scales 1e-3 to 1e4, far plane 9999999, a 48x36 viewport: the
    model's 8-bit image agrees with Mesa's (helpers.agreement)."""
    agreement(case.scene, gl(case.scene)).assert_ok("model against Mesa")
