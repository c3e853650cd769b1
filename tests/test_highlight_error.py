"""The highlight's error (calib.results.errors): a mean ΔE00 over every counted pixel hides a
small highlight that a fit paints matte; the error over the target's brightest 5% does not.
Checked against colour-science's CIEDE2000 on pixels chosen by hand."""

import colour
import numpy as np

from calib.results.errors import HIGHLIGHT, highlight, image_errors


def scene_with_a_spot(size=40, spot=3):
    """A dim, noisy diffuse target with a bright `spot` x `spot` highlight, and a fit that
    matches everything but paints the highlight at the diffuse level."""
    rng = np.random.default_rng(0)
    target = np.clip(0.35 + rng.normal(0, 0.02, (size, size, 3)), 0, 1)
    target[5:5 + spot, 7:7 + spot] = (0.97, 0.95, 0.9)
    fitted = np.rint(target * 255) / 255
    fitted[5:5 + spot, 7:7 + spot] = 0.4
    return np.rint(target * 255) / 255, fitted


def lab(display):
    xyz = colour.sRGB_to_XYZ(display)
    return colour.XYZ_to_Lab(xyz, colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"])


def test_the_highlight_is_the_brightest_five_percent_of_the_counted_pixels():
    target, _ = scene_with_a_spot(size=40, spot=3)
    on = np.ones(target.shape[:2], bool)
    on[:, 30:] = False                       # a mask: only counted pixels are ranked
    chosen = highlight(target, on)
    assert chosen.sum() == round(HIGHLIGHT * on.sum())
    assert chosen[5:8, 7:10].all(), "the spot is the brightest"
    assert not chosen[:, 30:].any(), "pixels outside the mask are never chosen"
    assert not highlight(target, np.zeros_like(on)).any()


def test_a_matte_fit_of_a_highlight_scores_well_on_the_mean_and_badly_on_the_highlight():
    target, fitted = scene_with_a_spot()
    on = np.ones(target.shape[:2], bool)
    e = image_errors(fitted, target, on, on)
    chosen = highlight(target, on)
    truth = colour.delta_E(lab(fitted[chosen]), lab(target[chosen]), method="CIE 2000")
    np.testing.assert_allclose(e["delta_e_highlight"], truth.mean(), rtol=1e-6)
    assert e["delta_e_mean"] < 2 and e["delta_e_highlight"] > 5 * e["delta_e_mean"]
    same = image_errors(target, target, on, on)
    assert same["delta_e_highlight"] == 0
