"""Pixels no lighting explains (calib.results.outliers): found, left out, and the fit as if
they were never there."""

import json

import imageio.v3 as iio
import numpy as np
import pytest
import tomli_w

from calib import DEFAULT_FREE, Params, initial_values, make_state, setup, solve
from calib.results import fitted_images, outliers
from calib.solve import programs
from calib.solve import least_squares as solve_module
from calib.tables.io import write_png
from examples.scenes import at_defaults, doc
from model import loads_scene, render, to_uint8

ALL, SPOT = list(DEFAULT_FREE), doc("spot")



@pytest.fixture(scope="module")
def spot(tmp_path_factory):
    """The spot scene's 8-bit target, and a copy with 40 pixels on the spheres painted over."""
    tmp = tmp_path_factory.mktemp("spot")
    truth = loads_scene(tomli_w.dumps(SPOT), tmp)
    clean = to_uint8(render(truth)) / 255.0
    on = np.argwhere(clean.max(-1) > 0.2)
    rng = np.random.default_rng(3)
    painted = clean.copy()
    spots = on[rng.choice(len(on), 40, replace=False)]
    painted[spots[:, 0], spots[:, 1]] = rng.choice([0.0, 1.0], size=(40, 3))
    bad = np.zeros(clean.shape[:2], bool)
    bad[spots[:, 0], spots[:, 1]] = np.abs(painted - clean)[spots[:, 0], spots[:, 1]].max(-1) > 0.05
    return truth, clean, painted, bad, tmp


def find(solution):
    return outliers.find(solution, fitted_images(solution.problem, solution.state))


def _fit(truth, target):
    problem = setup(at_defaults(truth), ALL, targets=[target])
    start = initial_values(problem)
    return solve(problem, start=start), start


def test_painted_pixels_are_found_and_the_refit_is_the_clean_fit(spot):
    truth, clean, painted, bad, _ = spot
    true = Params(make_state(truth), setup(truth, ALL, targets=[clean]).params.groups).start_values()
    clean_fit, _ = _fit(truth, clean)
    dirty_fit, start = _fit(truth, painted)
    found = find(dirty_fit)
    assert found.excluded and found.threshold == pytest.approx(outliers.FLOOR)
    # every painted pixel that differs is found, and few others (where the pulled fit misses)
    assert np.all(found.masks[0][bad])
    assert found.pixels - bad.sum() <= 0.25 * bad.sum()
    assert find(clean_fit).pixels == 0
    solves = programs.count(solve_module.fit_program)
    refit = outliers.refit(dirty_fit, found, start)
    assert refit.success
    assert programs.count(solve_module.fit_program) == solves  # the reduced residual kept its shape
    fresh = setup(at_defaults(truth), ALL, targets=[painted], masks=[~found.masks[0]])
    np.testing.assert_allclose(refit.values, solve(fresh, start=start).values, atol=1e-6)
    err = lambda r: np.abs(r.values - true).max()
    assert err(dirty_fit) > 3 * err(clean_fit)          # the painted pixels do pull the fit
    assert err(refit) <= 2 * err(clean_fit) + 1e-3       # and without them it is clean again
    assert refit.problem.n_values == dirty_fit.problem.n_values - 3 * found.pixels


def test_a_clean_fit_leaves_nothing_out_and_a_wrong_scene_keeps_its_pixels(spot):
    truth, clean, *_ = spot
    fit, start = _fit(truth, clean)
    none = find(fit)
    assert none.pixels == 0 and not none.excluded and outliers.refit(fit, none, start) is fit
    # a target from another scene: far more than MAX_FRACTION of the pixels miss; keep them all
    wrong = clean[:, ::-1]
    problem = setup(at_defaults(truth), ALL, targets=[wrong])
    mismatch = find(solve(problem, start=initial_values(problem)))
    assert mismatch.fraction > outliers.MAX_FRACTION and not mismatch.excluded


def test_calib_fit_reports_and_leaves_out_the_painted_pixels(spot, capsys, monkeypatch):
    """`calib fit` (in this process, sharing its compiled programs with the tests above)."""
    import calib.cli

    monkeypatch.setenv("CALIB_CACHE", "off")  # main() leaves the cache conftest.py set
    truth, _, painted, bad, tmp = spot
    write_png(tmp / "painted.png", np.rint(painted * 255).astype(np.uint8))
    doc = json.loads(json.dumps(SPOT))
    doc["materials"] = {m: {} for m in doc["materials"]}
    (tmp / "fit.toml").write_text(tomli_w.dumps(doc))
    reports = {}
    for flag in (("--convergence-plot", str(tmp / "conv.png")), ("--keep-outliers",)):
        rep = tmp / f"report{len(flag)}.json"
        code = calib.cli.main(["fit", str(tmp / "fit.toml"), "--target", str(tmp / "painted.png"),
                               "-o", str(tmp / "f.toml"), "--report", str(rep), *flag])
        out, err = capsys.readouterr()
        assert code == 0, err
        reports[flag] = (json.loads(rep.read_text()), out)
    rep, out = reports[("--convergence-plot", str(tmp / "conv.png"))]
    assert rep["outliers"]["excluded"] and rep["outliers"]["pixels"] >= bad.sum()
    assert f"left out {rep['outliers']['pixels']} pixels" in out
    assert iio.imread(tmp / "conv.png").ndim == 3        # the refit with a progress callback
    kept, _ = reports[("--keep-outliers",)]
    assert "outliers" not in kept
    assert rep["image_errors"]["rmse_255"] < kept["image_errors"]["rmse_255"]
