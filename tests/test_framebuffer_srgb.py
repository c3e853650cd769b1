"""`[render] framebuffer_srgb`: linear-light OpenGL (GL_FRAMEBUFFER_SRGB on an sRGB-capable
framebuffer), the model against Mesa drawing into a GL_SRGB8_ALPHA8 framebuffer object, its
gradients, a fit to such frames, and what the scene file refuses."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import tomli_w

from calib import Params, fit, make_state
from calib.results.record import fitted_scene_text
from examples.oracle import scene_of
from examples.scenes import at_defaults
from model import (Lighting, SceneError, astype, image, lighting_key, load_scene, loads_scene,
                   prepare, render, to_uint8)
from model.agreement import agreement, tri_ids
from model.framebuffer import SRGB_KNEE, srgb_encode

SMALL = {"width": 64, "height": 48}
ON = {"framebuffer_srgb": True}
DIM = [{"position": [1.0, 2.0, 3.0, 0.0], "ambient": [0, 0, 0, 1],
        "diffuse": [0.006, 0.004, 0.3, 1], "specular": [0.002, 0.002, 0.2, 1]}]
CASES = {
    "smooth": scene_of(viewport=SMALL, render=ON),
    "flat": scene_of(viewport=SMALL, render={**ON, "shade_model": "flat"}),
    # red and green lit below sRGB's knee (its linear segment), a dark blue background
    "dark": scene_of(viewport=SMALL, render={**ON, "background": [0.002, 0.0005, 0.03]},
                     light_model={"ambient": [0.0, 0.0, 0.0, 1]}, lights=DIM),
}


def _scene(doc, tmp_path, name="scene.toml"):
    return loads_scene(tomli_w.dumps(doc), tmp_path, name)


@pytest.mark.parametrize("name", sorted(CASES))
def test_matches_mesa_drawing_into_an_srgb_framebuffer(name, gl, tmp_path):
    scene = _scene(CASES[name], tmp_path)
    assert scene.framebuffer_srgb
    drawn = gl(scene)
    agreement(scene, drawn).assert_ok(name)      # >= 99.5% within 1/255, none inside a triangle
    covered = prepare(scene).frags.coverage()
    assert 0.2 < covered.mean() < 0.9            # the background shows, and the objects
    linear = np.asarray(render(_scene(scene_of(**{**CASES[name], "render": {
        **CASES[name]["render"], "framebuffer_srgb": False}}), tmp_path)))
    # the frame really is encoded (a plain frame is far from it) ...
    assert np.abs(drawn.astype(int) - to_uint8(linear).astype(int)).max() > 40
    if name == "dark":
        # ... and the linear segment is what the dark case draws: red and green below the knee
        lit = linear[covered][:, :2]
        assert ((lit > 0) & (lit <= SRGB_KNEE)).mean() > 0.5
        assert (to_uint8(render(scene))[covered][:, :2] > 0).mean() > 0.5


def test_a_lit_diffuse_writes_the_encoded_values(gl, tmp_path):
    """A quad facing a directional light, no ambient: its color is its diffuse (0.5, 0.2,
    0.05), and the buffer holds round(255 sRGB(c)) = 188/124/63 with GL_FRAMEBUFFER_SRGB (the
    curve evaluated here), 128/51/13 without. The model writes exactly that; Mesa 22.3 writes
    187 for the red: sRGB(0.5) is 187.52/255, which llvmpipe's approximation of the curve
    puts just below the half."""
    quad = ("v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvn 0 0 1\n"
            "f 1//1 2//1 3//1\nf 1//1 3//1 4//1\n")
    (tmp_path / "quad.obj").write_text(quad)
    doc = {"viewport": {"width": 8, "height": 8},
           "camera": {"projection": "ortho", "left": -1, "right": 1, "bottom": -1, "top": 1,
                      "near": 0.5, "far": 3, "eye": [0, 0, 1]},
           "light_model": {"ambient": [0, 0, 0, 1]},
           "materials": {"m": {"ambient": [0, 0, 0, 1], "diffuse": [0.5, 0.2, 0.05, 1]}},
           "lights": [{"position": [0, 0, 1, 0], "frame": "eye"}],
           "objects": [{"mesh": "quad.obj", "material": "m"}]}
    c = np.array([0.5, 0.2, 0.05])
    encoded = np.rint(255 * (1.055 * c ** (1 / 2.4) - 0.055)).astype(int)
    assert list(encoded) == [188, 124, 63]
    for srgb, want in ((True, encoded), (False, np.rint(255 * c).astype(int))):
        scene = _scene({**doc, "render": {"framebuffer_srgb": srgb}}, tmp_path)
        ours, mesa = to_uint8(render(scene)).astype(int), gl(scene).astype(int)
        assert np.all(ours == want), (srgb, ours[4, 4])
        assert np.all(np.abs(mesa - want) <= 1), (srgb, mesa[4, 4])
        assert np.all(mesa[..., 1:] == want[1:]) and (srgb or np.all(mesa == want))


def test_the_default_is_off_and_leaves_frames_unchanged(gl, tmp_path):
    plain = scene_of(viewport=SMALL)
    off = scene_of(viewport=SMALL, render={"framebuffer_srgb": False})
    a, b = _scene(plain, tmp_path), _scene(off, tmp_path)
    assert not a.framebuffer_srgb and not b.framebuffer_srgb
    np.testing.assert_array_equal(np.asarray(render(a)), np.asarray(render(b)))
    before = gl(a)
    gl(_scene(CASES["smooth"], tmp_path))          # the same cached renderer, sRGB in between
    np.testing.assert_array_equal(gl(b), before)   # back to OSMesa's own buffer, unencoded
    np.testing.assert_array_equal(to_uint8(render(b)), before)  # as the model draws it


@pytest.mark.parametrize("value", ['"true"', "1", "[true]", "0.0"])
def test_a_value_that_is_not_a_boolean_is_refused(value, tmp_path):
    text = tomli_w.dumps(scene_of(viewport=SMALL)).replace(
        "[render]\n", f"[render]\nframebuffer_srgb = {value}\n")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(SceneError) as e:
        load_scene(path)
    msg = str(e.value)
    assert "\n" not in msg and str(path) in msg and "render.framebuffer_srgb" in msg, msg
    assert "true or false" in msg, msg


def test_the_encoding_has_finite_slopes_at_zero_the_knee_and_one():
    slope = jax.vmap(jax.grad(lambda c: srgb_encode(c)))
    c = jnp.array([0.0, SRGB_KNEE, 1.0, 0.5])
    np.testing.assert_allclose(np.asarray(slope(c)),
                               [12.92, 12.92, 1.055 / 2.4, 1.055 / 2.4 * 0.5 ** (1 / 2.4 - 1)],
                               rtol=1e-12)
    np.testing.assert_allclose(np.asarray(srgb_encode(c))[:3], [0.0, 12.92 * SRGB_KNEE, 1.0],
                               atol=1e-12)


def _with_diffuse(lighting: Lighting, name: str, rgb) -> Lighting:
    """`lighting` with material `name`'s diffuse RGB replaced (alpha kept)."""
    m = lighting.materials[name]
    d = jnp.concatenate([rgb, m.diffuse[3:]])
    return Lighting(lighting.lights, {**lighting.materials, name: dataclasses.replace(
        m, diffuse=d)}, lighting.light_model)


def test_frame_gradient_in_a_diffuse_color_is_finite_and_matches_finite_differences(tmp_path):
    """A frame with channels at 0 (no light reaches them), clamped at 1 (a light brighter
    than white) and in sRGB's linear segment: its gradient in a diffuse color is finite
    everywhere and matches central differences where the frame is smooth in it."""
    black = [0, 0, 0, 1]
    doc = scene_of(viewport=SMALL, render={**ON, "background": [0.0, 0.0, 0.0]},
                   light_model={"ambient": black},
                   materials={"warm": {"ambient": black, "diffuse": [0.9, 0.0, 0.3, 1],
                                       "specular": black},
                              "cool": {"ambient": black, "diffuse": [0.3, 0.4, 0.01, 1],
                                       "specular": black}},
                   lights=[{"position": [1.0, 2.0, 3.0, 0.0], "ambient": black,
                            "diffuse": [2.5, 1.0, 0.2, 1], "specular": black}])
    scene = _scene(doc, tmp_path)
    geometry = prepare(scene)
    lighting = astype(scene.lighting, jnp.float64)
    key = lighting_key(lighting)
    weights = np.random.default_rng(4).uniform(0.5, 1.5, (scene.height, scene.width, 3))
    loss = lambda name: lambda rgb: jnp.sum(weights * image(
        geometry, _with_diffuse(lighting, name, rgb), key, jnp.float64))
    # what the frame holds before encoding: the sphere (warm) clamped red and zero green, the
    # box's (cool) blue in the linear segment
    linear = np.asarray(render(_scene(scene_of(**{**doc, "render": {}}), tmp_path),
                               dtype=jnp.float64))
    ids = tri_ids(geometry.frags)
    warm = scene.mesh.material_names.index("warm")
    on_warm = (ids >= 0) & (np.asarray(scene.mesh.triangle_material)[np.maximum(ids, 0)] == warm)
    on_cool = (ids >= 0) & ~on_warm
    assert (linear[on_warm][:, 0] == 1.0).mean() > 0.3
    assert (linear[on_warm][:, 1] == 0.0).all()
    blue = linear[on_cool][:, 2]
    assert ((blue > 0) & (blue <= SRGB_KNEE)).mean() > 0.5
    for name in ("warm", "cool"):
        rgb = lighting.materials[name].diffuse[:3]
        g = np.asarray(jax.jit(jax.grad(loss(name)))(rgb))
        assert np.all(np.isfinite(g)), (name, g)
        if name == "cool":                       # smooth in it: no channel at 0 or clamped
            f, h = jax.jit(loss(name)), 1e-6
            fd = [(f(rgb.at[i].add(h)) - f(rgb.at[i].add(-h))) / (2 * h) for i in range(3)]
            np.testing.assert_allclose(g, fd, rtol=1e-5)
            assert np.all(g > 0)


def test_a_fit_to_an_srgb_frame_recovers_the_materials_and_keeps_the_key(gl, tmp_path):
    """Both materials' diffuse colors and shininess from OpenGL's defaults (0.8, 0) to Mesa's
    8-bit frame drawn into an sRGB framebuffer. The start's shininess scan projects the colors
    out through the encoding (several Gauss–Newton steps: one from colors of 1e-3 would land
    near y/12.92); the solve runs on the per-triangle reduction taken at each point
    (calib.problem.encoded). Colors within 0.01, shininess within 5%; FITTED.toml keeps the
    key."""
    doc = scene_of(viewport=SMALL, render=ON)
    path = tmp_path / "scene.toml"
    path.write_text(tomli_w.dumps(doc))
    truth = load_scene(path)
    target = gl(truth) / 255.0
    result = fit(at_defaults(truth, ["diffuse", "shininess"]),
                 ["materials.*.diffuse", "materials.*.shininess"], targets=[target],
                 outliers=False, profile=False)
    true = Params(make_state(truth), result.problem.params.groups).start_values()
    assert result.success and result.problem.reduce
    labels = result.diagnosis.labels
    for label, start, v, t in zip(labels, result.start, result.values, true):
        if label.endswith("shininess"):
            assert abs(v - t) <= 0.05 * t, (label, v, t)
        else:
            assert abs(start - t) <= 0.02, (label, "start", start, t)
            assert abs(v - t) <= 0.01, (label, v, t)
    assert result.diagnosis.identified.all()
    out = tmp_path / "FITTED.toml"
    out.write_text(fitted_scene_text(result, out))
    fitted = load_scene(out)
    assert fitted.framebuffer_srgb
    np.testing.assert_allclose(fitted.lighting.materials["warm"].diffuse[:3],
                               result.values[:3], atol=1e-6)
