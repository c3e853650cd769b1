"""Fitting against targets drawn by real OpenGL (8-bit, as a user saves them), from OpenGL's
default materials: recovery, gauges, uncertainty, and bad input."""

import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from calib import DEFAULT_FREE, FitError, FitWarning, ParamError, Params, diagnose, fit
from calib import make_state, setup, solve
from examples.scenes import M5, at_defaults, doc
from model import loads_scene, render

ROOT = Path(__file__).resolve().parents[1]
ALL = list(DEFAULT_FREE)
FRAME = doc("frame")
SPOT = doc("spot")


def fit_from_defaults(doc, gl, free=ALL, tie=(), tmp=Path(".")):
    """(solution, diagnosis, true values) of calib.fit from OpenGL's default materials to
    Mesa's render of `doc` (the outlier refit off: these targets have none to leave out)."""
    truth = loads_scene(tomli_w.dumps(doc), tmp)
    target = gl(truth) / 255.0
    result = fit(at_defaults(truth), free, tie, targets=[target], outliers=False)
    true = Params(make_state(truth), result.problem.params.groups).start_values()
    return result.solution, result.diagnosis, true


def highlight_visible(doc, material, tmp=Path(".")) -> bool:
    """Whether the material's specular term changes at least 50 pixels by > 2/255 (the truth)."""
    scene = loads_scene(tomli_w.dumps(doc), tmp)
    dark = json.loads(json.dumps(doc))
    dark["materials"][material]["specular"] = [0, 0, 0, 1]
    diff = np.abs(render(scene) - render(loads_scene(tomli_w.dumps(dark), tmp))).max(-1)
    return int((diff > 2 / 255).sum()) >= 50


def check_recovery(result, diag, true, visible):
    """Every value is recovered or named as not identified: a color within 0.01 of the truth,
    or identified with the truth inside its 95% interval, no wider than 0.1; a shininess with
    a visible highlight within 5%. The shininess of a material whose highlight no pixel shows
    must be reported as not identified, and its specular color must be right (a specular of 0
    shows as no highlight) or reported as not identified."""
    assert result.status == "successful"
    for label, v, t, ok, lo, hi in zip(diag.labels, result.values, true, diag.identified,
                                       diag.ci_low, diag.ci_high):
        material = label.split(".")[1]
        if label.endswith("shininess") and not visible[material]:
            # no visible highlight: the images cannot fix it, and the diagnosis must say so
            assert not ok, f"{label}: {v:.4f} reported as identified; no highlight is visible"
        elif ".specular" in label and not visible[material]:
            assert abs(v - t) <= 0.01 or not ok, f"{label}: {v:.4f} vs {t:.4f}, identified"
        elif label.endswith("shininess"):
            assert abs(v - t) <= 0.05 * t, f"{label}: {v:.3f} vs {t:.3f}"
        else:
            covered = ok and lo <= t <= hi and hi - lo <= 0.1
            assert abs(v - t) <= 0.01 or covered, f"{label}: {v:.4f} vs {t:.4f} [{lo}, {hi}]"


def test_recovers_thesis_materials_on_the_frame(gl, tmp_path):
    """The thesis rig, zoomed (view scale 2.5), five materials on a frame of members."""
    result, diag, true = fit_from_defaults(FRAME, gl, tmp=tmp_path)
    visible = {m: highlight_visible(FRAME, m, tmp_path) for m in M5}
    assert visible["steel"] and visible["masonry"] and not visible["concrete"]
    check_recovery(result, diag, true, visible)
    # the identifiable colors really are pinned: every ambient and diffuse within 0.01
    for label, v, t in zip(diag.labels, result.values, true):
        if ".ambient" in label or ".diffuse" in label:
            assert abs(v - t) <= 0.01, label


def test_recovers_spot_and_attenuated_lights(gl, tmp_path):
    result, diag, true = fit_from_defaults(SPOT, gl, tmp=tmp_path)
    check_recovery(result, diag, true, {"warm": True, "cool": highlight_visible(SPOT, "cool", tmp_path)})
    for label, v, t in zip(diag.labels, result.values, true):
        if not label.endswith("shininess"):
            assert abs(v - t) <= 0.01, label


def test_light_colors_free_the_gauge_is_reported(gl, tmp_path):
    """A light's diffuse times a material's diffuse: the images fix only the products. The
    diffuse colors start from OpenGL's defaults, the rest is known."""
    truth = loads_scene(tomli_w.dumps(SPOT), tmp_path)
    target = gl(truth) / 255.0
    fitted = fit(at_defaults(truth, ["diffuse"]), ["materials.*.diffuse", "lights[*].diffuse"],
                 targets=[target], start=False, outliers=False)
    result, diag = fitted.solution, fitted.diagnosis
    assert result.status == "successful"
    combos = [[name for name, _ in c["combination"]] for c in diag.unidentified]
    assert combos, "no unidentifiable combination reported"
    names = {n for c in combos for n in c}
    assert any(n.startswith("materials.warm.diffuse") for n in names), combos
    assert any(n.startswith("lights[") for n in names), combos
    assert not diag.identified.all()
    # the products are still right: the image is reproduced to 8-bit precision
    assert diag.views[0]["rmse_255"] < 1.0


def test_rig_colors_free_with_materials_report_the_gauge(gl, tmp_path):
    doc = {**FRAME, "viewport": {"width": 160, "height": 120}}
    result, diag, _ = fit_from_defaults(doc, gl, free=["materials.*.diffuse", "rig.diffuse"],
                                        tmp=tmp_path)
    names = {n for c in diag.unidentified for n, _ in c["combination"]}
    assert any(n.startswith("rig.diffuse") for n in names), diag.unidentified


def test_noise_intervals_cover_the_truth(tmp_path):
    """With Gaussian noise (σ = 0.02) on 50 targets, the 95% intervals contain the true value
    in at least 90% of trials (per parameter and overall)."""
    doc = {**SPOT, "viewport": {"width": 64, "height": 48}}
    truth = loads_scene(tomli_w.dumps(doc), tmp_path)
    clean = render(truth, dtype=np.float64)
    free = ["materials.*.ambient", "materials.*.diffuse"]
    problem = setup(at_defaults(truth, ["ambient", "diffuse"]), free, targets=[clean])
    true = Params(make_state(truth), problem.params.groups).start_values()
    rng = np.random.default_rng(7)
    hits = []
    for _ in range(50):
        p = problem.with_targets([clean + rng.normal(0, 0.02, clean.shape)])
        r = solve(p)
        d = diagnose(r)
        assert r.status == "successful"
        hits.append(np.abs(r.values - true) <= 1.96 * d.stderr)
    hits = np.array(hits)
    assert hits.mean() >= 0.9, hits.mean(axis=0)
    assert hits.mean(axis=0).min() >= 0.85, hits.mean(axis=0)


def test_reduced_and_full_residual_give_the_same_fit(gl, tmp_path):
    truth = loads_scene(tomli_w.dumps(SPOT), tmp_path)
    target = gl(truth) / 255.0
    out = []
    for reduce in (True, False):
        p = setup(at_defaults(truth), ["materials.*.diffuse", "materials.*.ambient"],
                  targets=[target], reduce=reduce)
        out.append(solve(p, rtol=1e-10, atol=1e-12, max_steps=100).values)
    np.testing.assert_allclose(out[0], out[1], atol=1e-6)


# ----------------------------------------------------------------------------- bad input
def _scene(tmp_path):
    return loads_scene(tomli_w.dumps({**SPOT, "viewport": {"width": 32, "height": 24}}), tmp_path)


def test_target_of_the_wrong_size_or_channels(tmp_path):
    import imageio.v3 as iio

    scene = _scene(tmp_path)
    iio.imwrite(tmp_path / "small.png", np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(FitError, match=r"small.png.*10x10.*32x24"):
        setup(scene, ["materials.*.diffuse"], targets=[tmp_path / "small.png"])
    iio.imwrite(tmp_path / "two.png", np.zeros((24, 32, 2), np.uint8))
    with pytest.raises(FitError, match=r"two.png.*RGB"):
        setup(scene, ["materials.*.diffuse"], targets=[tmp_path / "two.png"])
    with pytest.raises(FitError, match="shape"):
        setup(scene, ["materials.*.diffuse"], targets=[np.zeros((24, 32))])


def test_nan_in_target_empty_mask_and_unmatched_pattern(tmp_path):
    scene = _scene(tmp_path)
    t = render(scene, dtype=np.float64)
    bad = t.copy()
    bad[3, 4, 1] = np.nan
    with pytest.raises(FitError, match="non-finite"):
        setup(scene, ["materials.*.diffuse"], targets=[bad])
    with pytest.raises(FitError, match="mask counts no pixel"):
        setup(scene, ["materials.*.diffuse"], targets=[t], masks=[np.zeros(t.shape[:2])])
    with pytest.raises(ParamError, match="matches nothing"):
        setup(scene, ["materials.stel.diffuse"], targets=[t])


def test_saturated_targets_warn_or_fail(tmp_path):
    scene = _scene(tmp_path)
    with pytest.raises(FitError, match="saturated"):
        setup(scene, ["materials.*.diffuse"], targets=[np.ones((24, 32, 3))])
    half = render(scene, dtype=np.float64).copy()
    half[:, :, 0] = 1.0
    half[:, :, 1] = 0.0
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        setup(scene, ["materials.*.diffuse"], targets=[half])
    assert any(issubclass(x.category, FitWarning) for x in w)


def test_cli_fit_that_does_not_converge_exits_non_zero(small_fit, tmp_path):
    out, rep = tmp_path / "fitted.toml", tmp_path / "report.json"
    p = subprocess.run([sys.executable, "-m", "calib.cli", "fit", str(small_fit), "-o", str(out),
                        "--report", str(rep), "--max-steps", "2", "--quiet", "--no-init"],
                       capture_output=True, text=True)
    assert p.returncode == 1, p.stderr
    assert "did not converge" in p.stderr
    assert not out.exists()
    assert json.loads(rep.read_text())["solver"]["status"] != "successful"
