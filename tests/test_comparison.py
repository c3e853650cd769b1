"""The comparison picture (`calib render --compare`): the target panel is the target as the
fit compares it (a 16-bit linear target at exposure 2, sRGB-encoded), the fit panel the frame,
the ΔE00 panel grey outside the mask and bright where the target differs."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import png
from export_data import SCENE, run_calib, write_scene

from calib.problem.params import make_state
from calib.results.comparison import draw, from_scene, zoom
from calib.results.images import view_image
from model import load_scene, to_uint8

EXPOSURE = 2.0
PATCH = (slice(40, 56), slice(56, 76))          # target pixels painted red


def _srgb(linear: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 encoding, written out here (not the toolkit's)."""
    return np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * linear ** (1 / 2.4) - 0.055)


def _linear_target_scene(tmp_path):
    """The export tests' scene with a view whose target is a 16-bit linear PNG: its own frame,
    linearized and divided by EXPOSURE, with a red patch; a mask leaves out the left 20
    columns. Returns the scene path, the stored linear values and the frame."""
    plain = load_scene(write_scene(tmp_path, SCENE[:SCENE.index("[fit]")], "plain.toml"))
    frame = view_image(plain, 0, make_state(plain))[0]         # float64, as a fit draws it
    linear = np.where(frame <= 0.04045, frame / 12.92, ((frame + 0.055) / 1.055) ** 2.4)
    linear /= EXPOSURE
    linear[PATCH] = (0.45, 0.0, 0.0)
    stored = np.rint(linear * 65535).astype(np.uint16)
    h, w = stored.shape[:2]
    with open(tmp_path / "linear.png", "wb") as f:
        png.Writer(w, h, bitdepth=16, greyscale=False).write(f, stored.reshape(h, w * 3))
    mask = np.full((h, w), 255, np.uint8)
    mask[:, :20] = 0
    iio.imwrite(tmp_path / "mask.png", mask)
    view = ('\n[[views]]\ntarget = "linear.png"\nmask = "mask.png"\nencoding = "linear"\n'
            f'exposure = {EXPOSURE}\n')
    text = SCENE + view + view + "holdout = true\n"          # view 1: the same, held out
    return write_scene(tmp_path, text), stored / 65535.0, frame


def test_compare_shows_the_target_as_the_fit_compares_it(tmp_path, capsys, monkeypatch):
    scene_path, linear, frame = _linear_target_scene(tmp_path)
    out = tmp_path / "compare.png"
    code, err = run_calib(capsys, monkeypatch, "render", scene_path, "--compare", "-o", out)
    assert code == 0, err
    picture = iio.imread(out)[..., :3]
    rows = from_scene(load_scene(scene_path))
    assert [r.label for r in rows] == [
        "view 0: target in linear, shown as sRGB(clip(2 · target))",
        "view 1 (held out): target in linear, shown as sRGB(clip(2 · target))"]
    layout = draw(rows, tmp_path / "again.png")
    assert [box["view"] for box in layout] == [0, 1]
    assert layout[1]["target"][1] > layout[0]["target"][1] + layout[0]["target"][3]
    z = zoom(linear.shape[0])

    def panel(name):
        left, top, w, h = layout[0][name]
        return picture[top:top + h:z, left:left + w:z]

    shown = panel("target")
    assert np.abs(shown.astype(int) - to_uint8(_srgb(np.clip(EXPOSURE * linear, 0, 1)))
                  .astype(int)).max() <= 1
    assert np.array_equal(panel("fit"), to_uint8(frame))
    # encoding and exposure applied: the stored values viewed as they are are far darker
    assert shown.mean() > to_uint8(linear).mean() + 20
    de = panel("delta_e").astype(int)
    assert np.all(de[:, :20] == 64)                                  # not counted: grey
    bright, rest = de[PATCH].sum(-1).mean(), np.delete(de[:, 20:], np.s_[56:76], 1).sum(-1)
    assert bright > np.median(rest) + 150                           # the patch stands out
    # a picture wide enough for three panels and the scale, two rows high
    assert picture.shape[1] > 3 * linear.shape[1] * z
    assert picture.shape[0] >= 2 * linear.shape[0] * z


def test_compare_without_a_target_is_one_line_and_writes_nothing(tmp_path, capsys, monkeypatch):
    scene_path = write_scene(tmp_path)
    out = tmp_path / "compare.png"
    code, err = run_calib(capsys, monkeypatch, "render", scene_path, "--compare", "-o", out)
    assert code == 2 and "no view has a target image" in err and str(scene_path) in err
    assert len(err.strip().splitlines()) == 1 and not out.exists()
