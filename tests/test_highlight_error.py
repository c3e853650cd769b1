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


def test_errors_over_a_mask_are_those_of_the_whole_image_cut_to_the_mask():
    """image_errors works on the counted pixels only (ΔE00 on them, SSIM on their bounding
    box): the numbers are those of the whole image's ΔE00 (colour-science) and SSIM map
    (skimage) taken at the counted pixels, for masks at the image's edges and corners too."""
    from skimage.metrics import structural_similarity

    rng = np.random.default_rng(1)
    for rows, cols in [(slice(0, 3), slice(10, 30)), (slice(20, 48), slice(37, 48)),
                       (slice(5, 6), slice(0, 1)), (slice(0, 48), slice(0, 48))]:
        target = np.rint(rng.random((48, 48, 3)) * 255) / 255
        fitted = np.clip(target + rng.normal(0, 0.03, target.shape), 0, 1)
        counted = np.zeros((48, 48), bool)
        counted[rows, cols] = True
        e = image_errors(fitted, target, counted, counted)
        pred8 = np.rint(fitted * 255) / 255
        de = colour.delta_E(lab(pred8), lab(target), method="CIE 2000")[counted]
        _, ssim_map = structural_similarity(pred8, target, channel_axis=2, data_range=1.0,
                                            full=True)
        np.testing.assert_allclose(e["delta_e_mean"], de.mean(), rtol=1e-6)
        np.testing.assert_allclose(e["delta_e_p95"], np.percentile(de, 95), rtol=1e-6)
        np.testing.assert_allclose(e["ssim"], ssim_map.mean(axis=-1)[counted].mean(),
                                   rtol=1e-10)
        assert e["pixels"] == counted.sum()
