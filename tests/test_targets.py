"""Targets OpenGL did not draw: 16-bit and float files, linear encoding and exposure, opacity
(calib.problem.targets, calib.tables.io)."""

import imageio.v3 as iio
import numpy as np
import png
import pytest
import tomli_w

from calib import FitError, fit, setup
from calib.problem.color import linear_to_srgb, srgb_to_linear
from calib.results.record import fitted_scene_text
from calib.tables.io import read_image
from examples.scenes import doc, scene
from model import load_scene, render


def _png16(path, img16):
    h, w, _ = img16.shape
    with open(path, "wb") as f:
        png.Writer(w, h, greyscale=False, bitdepth=16).write(f, img16.reshape(h, -1))


def test_a_16_bit_png_is_read_as_16_bits(tmp_path):
    """imageio's default PNG plugin (Pillow) returns 8 of the 16 bits; read_image all 16."""
    img = (np.arange(24 * 32 * 3).reshape(24, 32, 3) * 37 % 65536).astype(np.uint16)
    _png16(tmp_path / "t.png", img)
    assert iio.imread(tmp_path / "t.png").dtype == np.uint8          # the trap this avoids
    got = read_image(tmp_path / "t.png", 32, 24)
    np.testing.assert_array_equal(got.rgb, img / 65535.0)
    assert len(np.unique(got.rgb)) > 256 and not got.floating


def _linear_job(tmp_path, exposure_true=2.0, views=2):
    """A two-view scene whose targets are the model's render as linear radiance at a gain of
    1/exposure_true (16-bit PNGs), encoding "linear", exposure 1 in the file."""
    d = doc("highlight")
    d["viewport"] = {"width": 32, "height": 32}
    d["views"] = [{"eye": [0.0, 0.5 * i, 5.0], "center": [0, 0, 0]} for i in range(views)]
    truth = scene(d)
    for i in range(views):
        shown = np.asarray(render(truth, i), np.float64)
        linear = np.asarray(srgb_to_linear(shown)) / exposure_true
        _png16(tmp_path / f"v{i}.png", np.rint(np.clip(linear, 0, 1) * 65535).astype(np.uint16))
        d["views"][i].update(target=f"v{i}.png", encoding="linear")
    path = tmp_path / "fit.toml"
    path.write_text(tomli_w.dumps(d))
    return load_scene(path)


def test_one_exposure_for_every_view_is_fitted_and_kept(tmp_path):
    s = _linear_job(tmp_path)
    result = fit(s, ["views[*].exposure"], ["views[*].exposure"], outliers=False)
    assert result.success and not result.problem.reduce     # exposure moves the display values
    exposures = [float(v.exposure) for v in result.state.views]
    np.testing.assert_allclose(exposures, 2.0, rtol=2e-3)
    assert exposures[0] == exposures[1]
    text = fitted_scene_text(result, tmp_path / "fitted.toml")
    (tmp_path / "fitted.toml").write_text(text)
    again = load_scene(tmp_path / "fitted.toml")
    np.testing.assert_allclose([v.exposure for v in again.views], exposures)
    # the display values a fit compares: sRGB(exposure * linear) of the stored radiance
    t = result.problem.targets[0]
    np.testing.assert_allclose(t.display(2.0), np.asarray(linear_to_srgb(np.clip(2.0 * t.values, 0, 1))))


def test_linear_target_values_above_one_and_display_limits(tmp_path):
    s = scene(doc("highlight"), width=16, height=16)
    hot = np.full((16, 16, 3), 1.5)
    with pytest.raises(FitError, match=r"outside the display range.*encoding = \"linear\""):
        setup(s, ["materials.*.diffuse"], targets=[hot])
    iio.imwrite(tmp_path / "hot.tif", hot.astype(np.float32))
    with pytest.raises(FitError, match="hot.tif.*display range"):
        setup(s, ["materials.*.diffuse"], targets=[tmp_path / "hot.tif"])


def test_an_exposure_on_a_display_target_is_refused():
    s = scene(doc("highlight") | {"views": [{}]}, width=16, height=16)
    with pytest.raises(FitError, match="exposure applies to a linear target"):
        setup(s, ["views[0].exposure"], targets=[np.asarray(render(s), np.float64)])


def test_an_rgba_targets_transparent_pixels_are_not_counted(tmp_path):
    s = scene(doc("highlight"), width=24, height=24)
    rgb = (np.asarray(render(s)) * 255).round().astype(np.uint8)
    alpha = np.full((24, 24, 1), 255, np.uint8)
    alpha[:, :12] = 0                                        # the left half transparent
    iio.imwrite(tmp_path / "t.png", np.concatenate([rgb, alpha], axis=2))
    p = setup(s, ["materials.*.diffuse"], targets=[tmp_path / "t.png"])
    counted = p.targets[0].counted
    assert not counted[:, :12].any() and counted[:, 12:].all()
    alpha[:] = 0
    iio.imwrite(tmp_path / "clear.png", np.concatenate([rgb, alpha], axis=2))
    with pytest.raises(FitError, match="every pixel of the RGBA target is transparent"):
        setup(s, ["materials.*.diffuse"], targets=[tmp_path / "clear.png"])
