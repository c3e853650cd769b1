"""A physically based reference fitted end to end (examples/references/masonry: Mitsuba's
render of a brick-textured rough dielectric, 16-bit linear targets, 4 fitting and 2 held-out
views, silhouettes eroded, occluded environment masked).

The fitted preset must beat the thesis' hand-picked constants on the views it never saw, by
the mean and by the highlight (even with the thesis' exposure fitted, to be fair to them), and
reproduce the committed library's preset (model/presets_measured.toml) within its intervals.
"""

from pathlib import Path

import numpy as np
import pytest

from calib import DEFAULT_FREE, fit
from calib.results.errors import summary
from model import load_scene
from model.presets import preset_entry

SCENE = Path(__file__).resolve().parents[1] / "examples" / "references" / "masonry" / "scene.toml"
EXPOSURE = ["views[*].exposure"]
PRESETS = Path(__file__).resolve().parents[1] / "model" / "presets_measured.toml"


@pytest.fixture(scope="module")
def fits():
    scene = load_scene(SCENE)
    return {"preset": fit(scene, DEFAULT_FREE),
            "thesis": fit(scene, EXPOSURE, EXPOSURE)}


def test_the_fitted_preset_beats_the_thesis_constants_on_held_out_views(fits):
    preset, thesis = fits["preset"], fits["thesis"]
    assert preset.success and thesis.success
    assert sorted(preset.holdout) == sorted(thesis.holdout) == [4, 5]
    for view in (4, 5):
        ours, theirs = preset.holdout[view], thesis.holdout[view]
        assert ours["delta_e_mean"] < theirs["delta_e_mean"], (view, ours, theirs)
        assert ours["rmse_255"] < theirs["rmse_255"], (view, ours, theirs)
    # and on the highlight (the reference's brightest 5% of counted pixels), over both
    # held-out views together
    pooled = lambda fit: summary(list(fit.holdout.values()))["delta_e_highlight"]
    assert pooled(preset) < pooled(thesis), (pooled(preset), pooled(thesis))
    # one exposure for every view, fitted for the thesis' constants; the preset keeps the
    # reference's own (masonry's camera exposure is 1, its storage scale 1: the display
    # values are the radiance itself, none of them at 255)
    exposures = {float(v.exposure) for v in thesis.state.views}
    assert len(exposures) == 1 and exposures != {1.0}
    assert {float(v.exposure) for v in preset.state.views} == {1.0}


def test_the_fit_reproduces_the_committed_preset(fits):
    """The library's pbr_masonry was fitted by this same pipeline: the values agree within
    the larger of a tenth of their committed 95% interval and 2e-3."""
    entry = preset_entry("materials", "pbr_masonry")
    state = fits["preset"].state.lighting.materials["masonry"]
    for field in ("ambient", "diffuse", "specular", "shininess"):
        got = np.atleast_1d(np.asarray(getattr(state, field), np.float64))[:3]
        want = np.atleast_1d(np.asarray(entry[field], np.float64))[:3]
        u = entry["uncertainty"][field]
        width = np.nan_to_num(np.asarray(u["ci_high"], float) - np.asarray(u["ci_low"], float))
        tol = np.maximum(0.1 * width, 2e-3 * np.maximum(1.0, np.abs(want)))
        assert np.all(np.abs(got - want) <= tol), (field, got, want, tol)


def test_the_committed_preset_reproduces_its_reference_images():
    """`calib check model/presets_measured.toml`'s score of pbr_masonry: the preset on its
    reference scene (examples/references/masonry, in place of the scene's material) against
    the reference's targets, as its provenance recorded, the ΔE00 mean over the fitting views
    and over the held-out views within 0.05 of the committed values (the fit that made them
    left out 0.1 % of pixels no lighting explains, which this score counts: +0.02)."""
    from calib.check.rerun import score_targets
    from calib.check.subjects import subjects
    from calib.check.thresholds import Thresholds

    found = {s.label: s for s in subjects(PRESETS)}
    assert {"pbr_masonry", "pbr_concrete", "pbr_wood", "pbr_steel"} <= set(found)
    views, _ = score_targets(found["pbr_masonry"].scene, "pbr_masonry", Thresholds())
    held = [v for v in views if "held out" in v.name]
    fitted = [v for v in views if v not in held]
    assert len(fitted) == 4 and len(held) == 2
    pooled = lambda vs: (sum(v.errors["delta_e_mean"] * v.errors["pixels"] for v in vs)
                         / sum(v.errors["pixels"] for v in vs))
    recorded = preset_entry("materials", "pbr_masonry")["provenance"]
    assert abs(pooled(fitted) - recorded["delta_e_fit_views"]) < 0.05
    assert abs(pooled(held) - recorded["delta_e_held_out_views"]) < 0.05


def test_the_references_notebook_runs(fits, notebook):
    """notebooks/references.ipynb fits this reference too (and asserts the held-out
    improvement); after `fits` its kernel finds the programs in the session's cache."""
    notebook("references.ipynb")
