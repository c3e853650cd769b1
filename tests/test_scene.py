"""The scene file: GL defaults, presets, and bad input that names file, key and range."""

import subprocess
import sys

import numpy as np
import pytest

from model import SceneError, load_scene, loads_scene

GOOD = """
[viewport]
width = 32
height = 24
[camera]
eye = [0, 0, 5]
center = [0, 0, 0]
[materials.m]
diffuse = [0.5, 0.5, 0.5, 1]
[[lights]]
position = [0, 0, 1, 0]
[[objects]]
mesh = "box"
material = "m"
"""


def test_defaults_are_opengl_defaults(tmp_path):
    s = loads_scene(GOOD, tmp_path)
    light = s.lighting.lights[0]
    np.testing.assert_array_equal(light.diffuse, [1, 1, 1, 1])
    np.testing.assert_array_equal(light.ambient, [0, 0, 0, 1])
    assert float(light.spot_cutoff) == 180.0 and float(light.constant_attenuation) == 1.0
    m = s.lighting.materials["m"]
    np.testing.assert_array_equal(m.ambient, np.float32([0.2, 0.2, 0.2, 1]))
    np.testing.assert_array_equal(m.specular, [0, 0, 0, 1])
    assert float(m.shininess) == 0.0 and m.back is None
    np.testing.assert_array_equal(s.lighting.light_model.ambient, np.float32([0.2, 0.2, 0.2, 1]))
    assert not s.lighting.light_model.local_viewer and not s.lighting.light_model.two_side
    assert s.shade_model == "smooth" and len(s.views) == 1
    second = loads_scene(GOOD + "[[lights]]\n", tmp_path).lighting.lights[1]
    np.testing.assert_array_equal(second.diffuse, [0, 0, 0, 1])  # only light 0 is white


def test_presets_give_the_thesis_constants(tmp_path):
    text = GOOD.replace('diffuse = [0.5, 0.5, 0.5, 1]', 'preset = "masonry"') + \
        '[rig]\npreset = "thesis"\n[light_model]\npreset = "thesis"\n'
    s = loads_scene(text.replace("[[lights]]\nposition = [0, 0, 1, 0]\n", ""), tmp_path)
    m = s.lighting.materials["m"]
    np.testing.assert_array_equal(m.diffuse, np.float32([0.614, 0.4284, 0.38144, 1.0]))
    assert float(m.shininess) == 10.0
    assert s.lighting.light_model.local_viewer and s.lighting.light_model.two_side
    lights = s.lighting_for(0).lights
    assert len(lights) == 5
    np.testing.assert_array_equal(lights[3].specular, np.float32([0.3, 0.3, 0.3, 1]))


def _bad(text, tmp_path):
    with pytest.raises(SceneError) as e:
        loads_scene(text, tmp_path, "bad.toml")
    return str(e.value)


@pytest.mark.parametrize("edit, words", [
    (("diffuse = [0.5, 0.5, 0.5, 1]", "difuse = [0.5, 0.5, 0.5, 1]"), ["materials.m.difuse", "unknown key", "diffuse"]),
    (("diffuse = [0.5, 0.5, 0.5, 1]", "shininess = 129.0"), ["materials.m.shininess", "[0, 128]"]),
    (("diffuse = [0.5, 0.5, 0.5, 1]", "shininess = -1.0"), ["materials.m.shininess", "[0, 128]"]),
    (("position = [0, 0, 1, 0]", "spot_exponent = 128.5"), ["lights[0].spot_exponent", "[0, 128]"]),
    (("position = [0, 0, 1, 0]", "spot_cutoff = 95.0"), ["lights[0].spot_cutoff", "[0, 90]", "180"]),
    (("position = [0, 0, 1, 0]", "spot_cutoff = -1.0"), ["lights[0].spot_cutoff", "[0, 90]"]),
    (("position = [0, 0, 1, 0]", "linear_attenuation = -0.1"), ["lights[0].linear_attenuation", "inf"]),
    (("position = [0, 0, 1, 0]", "position = [0, nan, 1, 0]"), ["lights[0].position", "finite"]),
    (("position = [0, 0, 1, 0]", "constant_attenuation = inf"), ["lights[0].constant_attenuation", "finite"]),
    (("width = 32", "width = 0"), ["viewport.width", "[1, 16384]"]),
    (("position = [0, 0, 1, 0]", "position = [0, 0, 1]"), ["lights[0].position", "4 numbers"]),
    (('mesh = "box"', 'mesh = "missing.obj"'), ["objects[0]", "missing.obj"]),
    (('mesh = "box"', 'mesh = "pyramid"'), ["objects[0].mesh", "built-in", "building"]),
    (('material = "m"', 'material = "steel"'), ["objects[0]", "steel", "[materials]"]),
    (("[camera]", "[camera]\nprojection = \"fisheye\""), ["camera.projection", "perspective"]),
    (("[camera]", "[camera]\nfovy = 180.0"), ["camera", "fovy", "(0, 180)"]),
    (("[viewport]", "[viewprot]"), ["unknown key 'viewprot'", "viewport"]),
])
def test_bad_values_name_file_key_and_range(edit, words, tmp_path):
    msg = _bad(GOOD.replace(*edit), tmp_path)
    for w in words:
        assert w in msg, f"{w!r} not in {msg!r}"
    assert "bad.toml" in msg


def test_a_ninth_light_is_refused(tmp_path):
    msg = _bad(GOOD + "[[lights]]\n" * 8, tmp_path)
    assert "9 lights" in msg and "at most 8" in msg


def test_rig_lights_count_toward_eight(tmp_path):
    msg = _bad(GOOD + '[rig]\npreset = "thesis"\n' + "[[lights]]\n" * 3, tmp_path)
    assert "5 from the rig" in msg


def test_malformed_obj_names_file_and_line(tmp_path):
    (tmp_path / "bad.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    msg = _bad(GOOD.replace('mesh = "box"', 'mesh = "bad.obj"'), tmp_path)
    assert "bad.obj" in msg and "4" in msg


def test_render_writes_nothing_for_a_bad_scene(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(GOOD.replace("diffuse = [0.5, 0.5, 0.5, 1]", "shininess = 200.0"))
    out = tmp_path / "out.png"
    p = subprocess.run([sys.executable, "-m", "calib.cli", "render", str(scene), "-o", str(out)],
                       capture_output=True, text=True)
    assert p.returncode == 2
    assert "shininess" in p.stderr and "s.toml" in p.stderr
    assert not out.exists() and not list(tmp_path.glob(".*"))  # nor a temporary file


def test_render_cli_writes_png(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(GOOD)
    out = tmp_path / "out.png"
    p = subprocess.run([sys.executable, "-m", "calib.cli", "render", str(scene), "-o", str(out)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    import imageio.v3 as iio

    img = iio.imread(out)
    assert img.shape == (24, 32, 3) and img.max() > 0
    assert load_scene(scene).width == 32
