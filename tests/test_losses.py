"""The non-quadratic losses (CIELAB ΔE00, robust), the thesis prior, and the fit's pictures."""

import json

import imageio.v3 as iio
import numpy as np
import tomli_w

from calib import Params, diagnose, make_state, setup, solve, thesis_prior
from examples.scenes import at_defaults, doc
from model import loads_scene, render, to_uint8

SPOT = doc("spot")

SMALL = {**SPOT, "viewport": {"width": 80, "height": 60}}
FREE = ["materials.*.ambient", "materials.*.diffuse"]


def _truth(tmp_path):
    truth = loads_scene(tomli_w.dumps(SMALL), tmp_path)
    return truth, to_uint8(render(truth)) / 255.0


def test_lab_and_robust_losses_recover_the_colors(tmp_path):
    truth, target = _truth(tmp_path)
    for loss in ("lab", "robust"):
        problem = setup(at_defaults(truth, ["ambient", "diffuse"]), FREE, targets=[target], loss=loss)
        assert not problem.reduce  # non-quadratic losses keep the full residual
        result = solve(problem)
        true = Params(make_state(truth), problem.params.groups).start_values()
        assert result.status == "successful", loss
        np.testing.assert_allclose(result.values, true, atol=0.01, err_msg=loss)


def test_robust_loss_shrugs_off_outliers(tmp_path):
    """Paint 3% of the pixels white: the robust loss stays close, least squares moves more."""
    truth, target = _truth(tmp_path)
    bad = target.copy()
    rng = np.random.default_rng(0)
    idx = rng.choice(bad.shape[0] * bad.shape[1], bad.shape[0] * bad.shape[1] * 3 // 100, replace=False)
    bad.reshape(-1, 3)[idx] = 1.0
    err = {}
    for loss in ("rgb", "robust"):
        problem = setup(at_defaults(truth, ["ambient", "diffuse"]), FREE, targets=[bad], loss=loss)
        true = Params(make_state(truth), problem.params.groups).start_values()
        err[loss] = np.abs(solve(problem).values - true).max()
    assert err["robust"] < 0.5 * err["rgb"], err


def test_thesis_prior_fixes_the_rig_gauge(tmp_path):
    """rig.diffuse against the materials' diffuse: with the prior the fit is identified."""
    doc = {"viewport": {"width": 96, "height": 72},
           "camera": {"fovy": 30.0, "near": 1.0, "far": 9999999.0, "eye": [20.0, 14.0, 26.0],
                      "center": [0.0, 3.0, 0.0]},
           "light_model": {"preset": "thesis"}, "rig": {"preset": "thesis"},
           "materials": {m: {"preset": m} for m in ("masonry", "concrete", "aluminum", "wood", "steel")},
           "objects": [{"mesh": "frame"}]}
    truth = loads_scene(tomli_w.dumps(doc), tmp_path)
    target = to_uint8(render(truth)) / 255.0
    free = ["materials.*.diffuse", "rig.diffuse"]
    plain = diagnose(solve(setup(truth, free, targets=[target])))
    assert plain.unidentified
    held = diagnose(solve(setup(truth, free, targets=[target], prior=thesis_prior(truth))))
    assert not held.unidentified and held.identified.all()


def test_cli_draws_residual_image_and_convergence_plot(tmp_path, capsys, monkeypatch):
    import calib.cli

    monkeypatch.setenv("CALIB_CACHE", "off")  # main() leaves the cache conftest.py set
    truth, target = _truth(tmp_path)
    (tmp_path / "s.toml").write_text(tomli_w.dumps(
        {**SMALL, "materials": {k: {} for k in SMALL["materials"]},
         "views": [{"target": "t.png"}]}))
    iio.imwrite(tmp_path / "t.png", to_uint8(target))
    code = calib.cli.main(["fit", str(tmp_path / "s.toml"), "-o", str(tmp_path / "f.toml"),
                           "--report", str(tmp_path / "r.json"),
                           "--residual-image", str(tmp_path / "res.png"),
                           "--convergence-plot", str(tmp_path / "conv.png"),
                           "--comparison", str(tmp_path / "cmp.png"), "--quiet"])
    assert code == 0, capsys.readouterr().err
    # the fit's comparison picture is the one `calib render --compare` draws of FITTED.toml
    code = calib.cli.main(["render", str(tmp_path / "f.toml"), "--compare", "-o",
                           str(tmp_path / "again.png")])
    assert code == 0, capsys.readouterr().err
    fitted, again = (iio.imread(tmp_path / n).astype(int) for n in ("cmp.png", "again.png"))
    assert fitted.shape == again.shape and (fitted != again).any(-1).mean() < 0.005
    for name in ("res.png", "conv.png", "cmp.png"):
        img = iio.imread(tmp_path / name)
        assert img.ndim == 3 and img.shape[0] > 100 and img.std() > 5
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["solver"]["status"] == "successful"
    assert loads_scene((tmp_path / "f.toml").read_text(), tmp_path).lighting.materials
