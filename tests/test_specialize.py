"""Specialization by the static state key (Mesa's ffvertex_prog): the specialized kernel
(`lighting_key`) and the generic one (`generic_key`) draw the same images, and only a change
of the key compiles again."""

import copy
import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import tomli_w

from calib import setup, solve
from calib.solve import least_squares as fit
from calib.solve import programs
from model import loads_scene, prepare, render, to_uint8
from model.lighting import LightKey, generic_key, lighting_key
from model.render import image

# Every case the key specializes: a directional light, a disabled one, a positional light with
# a 180° spot, unit attenuation and zero specular, a real attenuated spot, a material with zero
# specular next to a shiny one; infinite viewer and one-sided lighting (the variants below
# switch on the local viewer and two-sided lighting).
MIXED = {
    "viewport": {"width": 48, "height": 36},
    "camera": {"fovy": 40.0, "near": 1.0, "far": 50.0, "eye": [2.5, 1.8, 4.0], "center": [0, 0, 0]},
    "light_model": {"ambient": [0.1, 0.1, 0.1, 1], "local_viewer": False, "two_side": False},
    "materials": {
        "matte": {"ambient": [0.2, 0.15, 0.1, 1], "diffuse": [0.7, 0.45, 0.3, 1],
                  "specular": [0, 0, 0, 1], "shininess": 30.0},
        "shiny": {"ambient": [0.1, 0.15, 0.25, 1], "diffuse": [0.25, 0.45, 0.75, 1],
                  "specular": [0.6, 0.6, 0.5, 1], "shininess": 20.0}},
    "lights": [
        {"position": [0.3, 1.0, 1.0, 0.0], "frame": "eye", "diffuse": [0.6, 0.6, 0.6, 1],
         "specular": [0.8, 0.8, 0.8, 1]},
        {"enabled": False, "position": [0, 2, 2, 1], "frame": "world", "diffuse": [1, 0, 0, 1]},
        {"position": [-2.0, 1.0, 2.0, 1.0], "frame": "world", "diffuse": [0.4, 0.5, 0.6, 1],
         "specular": [0, 0, 0, 1]},
        {"position": [0.0, 3.0, 2.0, 1.0], "frame": "world", "spot_direction": [0, -1.5, -1],
         "spot_cutoff": 35.0, "spot_exponent": 6.0, "diffuse": [1, 0.9, 0.8, 1],
         "specular": [1, 1, 1, 1], "linear_attenuation": 0.1, "quadratic_attenuation": 0.05}],
    "objects": [{"mesh": "sphere", "material": "matte",
                 "params": {"radius": 1.0, "segments": 24, "rings": 12}},
                {"mesh": "sphere", "material": "shiny",
                 "params": {"radius": 0.7, "segments": 20, "rings": 10},
                 "translate": [1.4, -0.3, 0.5]}]}


def _doc(**light_model):
    doc = copy.deepcopy(MIXED)
    doc["light_model"].update(light_model)
    return doc


def _scene(doc, tmp_path):
    return loads_scene(tomli_w.dumps(doc), tmp_path)


VARIANTS = {"infinite viewer, one-sided": _doc(),
            "local viewer, two-sided": _doc(local_viewer=True, two_side=True)}


def test_the_key_specializes_what_the_scene_does_not_need(tmp_path):
    key = lighting_key(_scene(MIXED, tmp_path).lighting_for(0))
    assert key.lights == (LightKey(directional=True, spot=False, attenuated=False, specular=True,
                                   eye=True),
                          None,
                          LightKey(directional=False, spot=False, attenuated=False, specular=False),
                          LightKey(directional=False, spot=True, attenuated=True, specular=True))
    assert (key.local_viewer, key.two_side) == (False, False)
    generic = generic_key(_scene(MIXED, tmp_path).lighting_for(0))
    assert generic.lights[2] == LightKey(False, True, True, True) and generic.lights[1] is None


@pytest.mark.parametrize("dtype", [jnp.float64, jnp.float32], ids=["float64", "float32"])
@pytest.mark.parametrize("variant", list(VARIANTS))
def test_specialized_and_generic_kernels_draw_the_same_image(variant, dtype, tmp_path):
    scene = _scene(VARIANTS[variant], tmp_path)
    geometry, lighting = prepare(scene), scene.lighting_for(0)
    spec, gen = lighting_key(lighting), generic_key(lighting)
    assert spec != gen
    a = np.asarray(image(geometry, lighting, spec, dtype), np.float64)
    b = np.asarray(image(geometry, lighting, gen, dtype), np.float64)
    np.testing.assert_allclose(a, b, atol=1e-6, rtol=0)
    np.testing.assert_array_equal(to_uint8(a), to_uint8(b))
    assert a.std() > 0.05  # the scene is lit, not blank


def test_a_disabled_light_is_no_light(tmp_path):
    doc = copy.deepcopy(MIXED)
    without = copy.deepcopy(MIXED)
    del without["lights"][1]
    a, b = (render(_scene(d, tmp_path), dtype=jnp.float64) for d in (doc, without))
    np.testing.assert_array_equal(a, b)


def _lighting_variants(lighting):
    """(name, lighting, same key?) for changes of values outside and inside the key."""
    at = eqx.tree_at
    f32 = lambda x: jnp.asarray(np.asarray(x, np.float32))
    light2 = lambda l: l.lights[2]
    return [
        ("material diffuse", at(lambda l: l.materials["matte"].diffuse, lighting,
                                f32([0.3, 0.6, 0.2, 1])), True),
        ("positional light's position", at(lambda l: light2(l).position, lighting,
                                           f32([-1.0, 2.0, 3.0, 1.0])), True),
        ("light colors", at(lambda l: (light2(l).diffuse, l.lights[0].ambient), lighting,
                            (f32([0.9, 0.2, 0.2, 1]), f32([0.1, 0.1, 0.1, 1]))), True),
        ("spot cutoff 180 -> 30", at(lambda l: light2(l).spot_cutoff, lighting, f32(30.0)), False),
        ("attenuation (1, 0, 0) -> (1, 0.2, 0)",
         at(lambda l: light2(l).linear_attenuation, lighting, f32(0.2)), False),
        ("light specular 0 -> 0.5", at(lambda l: light2(l).specular, lighting,
                                       f32([0.5, 0.5, 0.5, 1])), False),
        ("positional -> directional", at(lambda l: light2(l).position, lighting,
                                         f32([-2.0, 1.0, 2.0, 0.0])), False),
    ]


def test_only_a_change_of_the_key_compiles_again(tmp_path):
    scene = _scene(MIXED, tmp_path)
    geometry, lighting = prepare(scene), scene.lighting_for(0)
    traces = []

    @functools.partial(jax.jit, static_argnums=2)
    def draw(geometry, lighting, key):
        traces.append(key)  # runs once per trace (compile), not per call
        return image(geometry, lighting, key, jnp.float64)

    key0 = lighting_key(lighting)
    first = np.asarray(draw(geometry, lighting, key0))
    assert len(traces) == 1
    for name, changed, same_key in _lighting_variants(lighting):
        before = len(traces)
        key = lighting_key(changed)
        out = np.asarray(draw(geometry, changed, key))
        assert (key == key0) == same_key, name
        assert len(traces) == before + (0 if same_key else 1), name
        assert not np.array_equal(out, first), f"{name}: the change shows in no pixel"
    assert draw._cache_size() == 1 + sum(not s for *_, s in _lighting_variants(lighting))


def test_fits_with_other_targets_or_other_values_outside_the_key_reuse_the_compiled_solve(tmp_path):
    free = ["materials.*.diffuse"]
    solve_ = functools.partial(solve, solver="bfgs", max_steps=5, polish=False)  # one program
    problem = setup(_scene(MIXED, tmp_path), free, targets=[render(_scene(MIXED, tmp_path),
                                                                    dtype=jnp.float64)])
    solve_(problem)
    n = programs.count(fit.fit_program)
    other = problem.with_targets([np.clip(t.values * 0.9 + 0.02, 0, 1) for t in problem.targets])
    assert solve_(other).compile_s < 0.05 and programs.count(fit.fit_program) == n
    moved = copy.deepcopy(MIXED)  # a positional light moved, a fixed material color changed
    moved["lights"][2]["position"] = [-1.0, 2.0, 3.0, 1.0]
    moved["materials"]["shiny"]["ambient"] = [0.3, 0.1, 0.1, 1]
    scene = _scene(moved, tmp_path)
    again = setup(scene, free, targets=[render(scene, dtype=jnp.float64)])
    assert again.views[0].key == problem.views[0].key
    solve_(again)
    assert programs.count(fit.fit_program) == n
    spot = copy.deepcopy(MIXED)  # the 180° spot becomes a real one: the key changes
    spot["lights"][2]["spot_cutoff"] = 30.0
    scene = _scene(spot, tmp_path)
    changed = setup(scene, free, targets=[render(scene, dtype=jnp.float64)])
    assert changed.views[0].key != problem.views[0].key
    solve_(changed)
    assert programs.count(fit.fit_program) == n + 1


def test_a_generic_fit_gives_the_specialized_fit(tmp_path):
    scene = _scene(VARIANTS["local viewer, two-sided"], tmp_path)
    target = to_uint8(render(scene, dtype=jnp.float64)) / 255.0
    free = ["materials.*.diffuse", "materials.*.ambient"]
    spec, gen = (setup(scene, free, targets=[target], generic=g) for g in (False, True))
    assert gen.views[0].key == generic_key(scene.lighting_for(0))
    assert spec.views[0].key != gen.views[0].key
    a, b = solve(spec), solve(gen)
    assert a.success and b.success
    np.testing.assert_allclose(a.values, b.values, atol=1e-6)
