"""Lossy targets: a JPEG target warns, naming its file, and the codec-aware intervals
(calib.results.lossy) find what the codec did to a fit of known values."""

import shutil
import warnings

import numpy as np
import pytest
from PIL import Image

from calib import FitWarning, fit, setup
from calib.results.lossy import JpegCodec, codec_intervals, with_codec_intervals
from examples.scenes import at_defaults, doc, scene
from model import load_scene


def _lossy_warnings(scene_, target) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", FitWarning)
        setup(scene_, ["materials.*.diffuse"], targets=[target])
    return [str(w.message) for w in caught
            if issubclass(w.category, FitWarning) and "lossy" in str(w.message)]


def test_a_jpeg_target_warns_naming_the_file(small_fit):
    """A JPEG (also one named .png: the content decides) gets one FitWarning naming the file
    and saying what its intervals mean; the lossless PNG gets none."""
    folder, s = small_fit.parent, load_scene(small_fit)
    Image.open(folder / "target.png").convert("RGB").save(folder / "target.jpg", quality=80)
    shutil.copy(folder / "target.jpg", folder / "disguised.png")
    for name in ("target.jpg", "disguised.png"):
        found = _lossy_warnings(s, folder / name)
        assert len(found) == 1 and str(folder / name) in found[0], found
        assert "JPEG" in found[0] and "intervals" in found[0] and "\n" not in found[0]
    assert _lossy_warnings(s, folder / "target.png") == []


def test_codec_intervals_find_the_jpeg_bias_and_hold_the_truth(tmp_path, gl):
    """The highlight sphere's ambient and diffuse (6 values), drawn by real OpenGL (Mesa),
    stored as a quality-80 JPEG, fitted from OpenGL's defaults: re-running the
    codec at the fit takes the error the JPEG put into the values at least halfway back
    toward the truth, and every codec-aware interval holds the true value. The codec is
    read from the file: re-encoding the decoded frame with it gives the file's bytes'
    image again."""
    d = doc("highlight")
    d["viewport"] = {"width": 64, "height": 64}
    truth_scene = scene(d)
    frame = np.asarray(gl(truth_scene))
    Image.fromarray(frame).save(tmp_path / "target.jpg", quality=80)
    codec = JpegCodec.of(tmp_path / "target.jpg")
    decoded = np.asarray(Image.open(tmp_path / "target.jpg").convert("RGB")) / 255.0
    assert codec is not None and codec.subsampling == 2
    np.testing.assert_array_equal(codec(frame), decoded)
    free = ["materials.*.ambient", "materials.*.diffuse"]
    with pytest.warns(FitWarning, match="lossy JPEG"):
        result = fit(at_defaults(truth_scene, ("ambient", "diffuse")), free,
                     targets=[tmp_path / "target.jpg"], outliers=False, profile=False)
    m = truth_scene.lighting.materials["paint"]
    truth = np.concatenate([np.asarray(m.ambient)[:3], np.asarray(m.diffuse)[:3]])
    assert result.diagnosis.labels == [f"materials.paint.{f}[{c}]" for f in ("ambient", "diffuse")
                                       for c in "rgb"]
    ci = codec_intervals(result)
    error = np.linalg.norm(result.values - truth)
    corrected = np.linalg.norm(result.values - ci.bias - truth)
    assert error > 1e-3 and corrected <= 0.5 * error, (error, corrected)
    assert np.all((ci.ci_low <= truth) & (truth <= ci.ci_high)), (ci.ci_low, truth, ci.ci_high)
    assert np.all(ci.ci_low <= result.values) and np.all(result.values <= ci.ci_high)
    # calib.fit gave the JPEG fit the codec's intervals itself: they hold the truth too
    own = result.diagnosis
    assert np.all((own.ci_low <= truth) & (truth <= own.ci_high)), (own.ci_low, truth, own.ci_high)
    widened = with_codec_intervals(result).diagnosis
    np.testing.assert_allclose(widened.ci_low, ci.ci_low, rtol=1e-6)
    np.testing.assert_allclose(widened.ci_high, ci.ci_high, rtol=1e-6)
