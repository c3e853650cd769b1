"""Regressions of the hostile-input probes of the newest features (targets, masks, exposure,
weights, phong, subdivision, cylinders, outputs): each is refused in one line naming the file
and key, or handled as documented, never silently wrong (the `job` fixture, tests/conftest.py,
checks the contract: no traceback, one line, nothing written, inputs unchanged)."""

import numpy as np
import png
import pytest
import tomli_w
from PIL import Image

from calib import FitError, fit, setup
from calib.problem.targets import load_mask
from examples.scenes import doc, scene
from model import SceneError, load_scene, loads_scene, render


def _png16(path, img16):
    h, w, _ = img16.shape
    with open(path, "wb") as f:
        png.Writer(w, h, greyscale=False, bitdepth=16).write(f, img16.reshape(h, -1))


def test_an_8_bit_file_as_a_linear_target_is_refused(job):
    def linear(d):
        d["views"][0]["encoding"] = "linear"
    _, err = job("fit", job.dir / "scene.toml", "-o", job.dir / "f.toml", edit=linear)
    assert "target.png" in err[0] and "8-bit" in err[0] and "16-bit" in err[0], err
    _png16(job.dir / "target.png", np.full((24, 24, 3), 3000, np.uint16))   # 16 bits: accepted
    s = load_scene(job.dir / "scene.toml")
    setup(s, ["materials.*.diffuse"])


def _masked(folder):
    """The highlight scene at 24x24 in `folder`, its one view masked by m.png."""
    d = doc("highlight")
    d["viewport"] = {"width": 24, "height": 24}
    d["views"] = [{"mask": "m.png"}]
    (folder / "s.toml").write_text(tomli_w.dumps(d))
    return load_scene(folder / "s.toml")


def test_a_1_bit_mask_and_a_mask_in_the_alpha_channel_count_their_pixels(tmp_path):
    s = _masked(tmp_path)
    want = np.zeros((24, 24), bool)
    want[4:20, 6:12] = True
    Image.fromarray(want).convert("1").save(tmp_path / "m.png")
    np.testing.assert_array_equal(load_mask(s, 0), want)
    rgba = np.zeros((24, 24, 4), np.uint8)
    rgba[..., 3] = want * 255                        # black everywhere, the mask in alpha
    Image.fromarray(rgba, "RGBA").save(tmp_path / "m.png")
    np.testing.assert_array_equal(load_mask(s, 0), want)
    gray_alpha = np.stack([want * 255, np.full((24, 24), 255)], -1).astype(np.uint8)
    Image.fromarray(gray_alpha, "LA").save(tmp_path / "m.png")
    np.testing.assert_array_equal(load_mask(s, 0), want)


def test_an_empty_mask_and_a_mask_off_the_scene_name_the_files(tmp_path):
    s = _masked(tmp_path)
    Image.fromarray(np.zeros((24, 24), np.uint8)).save(tmp_path / "m.png")
    with pytest.raises(FitError, match=r"m\.png.*views\[0\]\.mask.*counts no pixel"):
        load_mask(s, 0)
    corner = np.zeros((24, 24), np.uint8)
    corner[0, 0] = 255
    Image.fromarray(corner).save(tmp_path / "m.png")
    with pytest.raises(FitError, match=r"s\.toml: views\[0\]: no counted pixel"):
        setup(s, ["materials.*.diffuse"], targets=[np.zeros((24, 24, 3))])


def test_an_exposure_on_a_display_target_is_refused():
    d = doc("highlight")
    d["views"] = [{"exposure": 2.0}]
    with pytest.raises(SceneError, match=r"views\[0\]\.exposure = 2.*linear"):
        scene(d)
    d["views"] = [{"exposure": 2.0, "encoding": "linear"}]
    scene(d)


def test_a_one_view_fit_does_not_depend_on_its_weight():
    d = doc("highlight")
    d["viewport"] = {"width": 24, "height": 24}
    target = [np.asarray(render(scene(d)), np.float64)]
    d["materials"]["paint"] = {}
    fits = []
    for weight in (1.0, 1e-20, 1e-300):
        d["views"] = [{"weight": weight}]
        fits.append(fit(scene(d), ["materials.*.diffuse", "materials.*.ambient"],
                        targets=target, outliers=False, profile=False, start=False))
    for f in fits:
        assert f.success and f.solution.steps == fits[0].solution.steps
        np.testing.assert_allclose(f.values, fits[0].values, rtol=1e-9)


def test_target_on_a_multi_view_scene_is_refused(job):
    def two(d):
        d["views"] = [{"target": "target.png"}, {"target": "target.png", "eye": [0, 1, 5]}]
    _, err = job("fit", job.dir / "scene.toml", "--target", job.dir / "target.png", "-o",
                 job.dir / "f.toml", edit=two)
    assert "--target" in err[0] and "2 views" in err[0], err


def test_phong_through_opengl_is_a_user_error(job):
    def phong(d):
        d["render"] = {"shade_model": "phong"}
    code, err = job("render", job.dir / "scene.toml", "-o", job.dir / "o.png", "--backend",
                    "opengl", edit=phong)
    assert code == 2 and "phong" in err[0] and "--backend model" in err[0], err


def test_a_missing_output_folder_is_found_before_the_work(job):
    code, err = job("fit", job.dir / "scene.toml", "-o", job.dir / "no" / "f.toml")
    assert code == 2 and "does not exist" in err[0] and "no" in err[0], err


@pytest.mark.parametrize("obj, words", [
    ({"mesh": "cylinder", "material": "paint", "params": {"material": "nothing"}},
     "params.material"),
    ({"mesh": "sphere", "material": "paint", "max_edge": 1e-9}, "max_edge = 1e-09"),
])
def test_object_keys_are_reported_as_written(obj, words):
    d = doc("highlight")
    d["objects"] = [obj]
    with pytest.raises(SceneError) as e:
        loads_scene(tomli_w.dumps(d))
    assert words in str(e.value) and "objects[0]" in str(e.value)
    assert "subdivide =" not in str(e.value)
