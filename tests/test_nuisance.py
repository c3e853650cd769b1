"""Held-out views scored with their own nuisance values fitted (`fit(nuisance=...)`,
`calib fit --nuisance`), on shots drawn by Mesa: a held-out shot whose light is brighter than
the fitted shots', or whose linear target has another exposure, scores poorly on the shared
values alone and near zero error with its nuisance fitted, which recovers the
truth; patterns that reach a fitted view are refused before anything is fitted."""

import copy
import json
import sys
import tomllib

import numpy as np
import png
import pytest
import tomli_w

from calib import FitError, ParamError, fit
from calib.problem.color import srgb_to_linear
from calib.results.nuisance import nuisance_paths
from calib.tables.io import write_png
from examples.oracle import BASE
from model import load_scene

N = 48
EYES = [[2.5, 1.8, 4.0], [-2.0, 1.5, 4.0], [0.5, 3.0, 4.2]]
LIGHT = {**BASE["lights"][0], "diffuse": [0.5, 0.5, 0.5, 1]}
BRIGHT = [0.8, 0.75, 0.7]           # the held-out shot's own light (its lamp turned up)
START = {"warm": [0.4, 0.4, 0.4, 1], "cool": [0.4, 0.4, 0.4, 1]}
FREE = ["materials.*.diffuse"]


def _doc(views) -> dict:
    d = copy.deepcopy(BASE) | {"viewport": {"width": N, "height": N}, "lights": [LIGHT]}
    return d | {"views": [{"eye": e} | v for e, v in zip(EYES, views)]}


def _write(d, path, start=True):
    """`d` written to `path`, its materials' diffuse at START (what the fit does not know)."""
    d = copy.deepcopy(d)
    if start:
        for name, c in START.items():
            d["materials"][name]["diffuse"] = c
    path.write_text(tomli_w.dumps(d))
    return load_scene(path)


@pytest.fixture(scope="module")
def lamp(gl, tmp_path_factory):
    """Three shots drawn by Mesa; the last, held out, under its own brighter light. Returns
    the fitting scene (the held-out view's light not given: the scene's)."""
    tmp = tmp_path_factory.mktemp("lamp")
    truth = _doc([{}, {}, {"lights": [{"diffuse": BRIGHT + [1]}]}])
    drawn = _write(truth, tmp / "truth.toml", start=False)
    for v in range(3):
        write_png(tmp / f"v{v}.png", gl(drawn, v))
    d = _doc([{"target": f"v{v}.png"} for v in range(3)])
    d["views"][2]["holdout"] = True
    return _write(d, tmp / "fit.toml")


def test_a_held_out_shot_s_own_light_is_fitted_and_scored_both_ways(lamp):
    result = fit(lamp, FREE, start=False, outliers=False, profile=False,
                 nuisance=["views[*].lights[0].diffuse"])
    assert result.success and list(result.holdout_nuisance) == [2]
    np.testing.assert_allclose(result.values, BASE["materials"]["warm"]["diffuse"][:3]
                               + BASE["materials"]["cool"]["diffuse"][:3], atol=0.01)
    shared, own = result.holdout[2], result.holdout_nuisance[2]
    assert shared["rmse_255"] > 8, shared                  # the shared light is too dim
    assert own.success and own.errors["rmse_255"] < 1.0 and own.errors["delta_e_mean"] < 0.5
    assert own.labels == [f"views[2].lights[0].diffuse[{c}]" for c in "rgb"]
    np.testing.assert_allclose(own.values, BRIGHT, atol=0.01)
    np.testing.assert_allclose(own.start, LIGHT["diffuse"][:3])     # what the view showed
    # the shared values are as fitted, in the fit and in the nuisance fit
    assert float(result.state.views[2].exposure) == 1.0
    assert own.solution.state.lighting.materials["warm"].diffuse[0] == \
        result.state.lighting.materials["warm"].diffuse[0]
    assert not np.array_equal(own.image, result.holdout_images[2])


def _png16(path, linear):
    h, w, _ = linear.shape
    img = np.rint(np.clip(linear, 0, 1) * 65535).astype(np.uint16)
    with open(path, "wb") as f:
        png.Writer(w, h, greyscale=False, bitdepth=16).write(f, img.reshape(h, -1))


@pytest.fixture(scope="module")
def exposed(gl, tmp_path_factory):
    """Four views drawn by Mesa: views 0, 1 fitted (its 8-bit frames), views 2 and 3 held
    out, linear 16-bit targets of the frame's radiance / 2 and / 1.5 (exposure 1 in the
    file)."""
    tmp = tmp_path_factory.mktemp("exposed")
    eyes = EYES + [[1.0, -1.5, 4.0]]
    d = _doc([{}] * 3) | {"views": [{"eye": e} for e in eyes]}
    truth = _write(d, tmp / "truth.toml", start=False)
    gains = {2: 2.0, 3: 1.5}
    for v in range(4):
        frame = gl(truth, v)
        if v in gains:
            _png16(tmp / f"v{v}.png", np.asarray(srgb_to_linear(frame / 255.0)) / gains[v])
            d["views"][v] |= {"target": f"v{v}.png", "encoding": "linear", "holdout": True}
        else:
            write_png(tmp / f"v{v}.png", frame)
            d["views"][v]["target"] = f"v{v}.png"
    return _write(d, tmp / "fit.toml"), gains, tmp


def test_a_held_out_linear_target_s_exposure_is_fitted(exposed):
    scene, gains, _ = exposed
    result = fit(scene, FREE, start=False, outliers=False, profile=False,
                 nuisance=["views[3].exposure", "views[*].exposure"])   # (one path, once)
    assert list(result.holdout_nuisance) == [2, 3]
    for v, gain in gains.items():
        shared, own = result.holdout[v], result.holdout_nuisance[v]
        assert shared["rmse_255"] > 8, (v, shared)
        assert own.success and own.errors["rmse_255"] < 1.0, (v, own.errors)
        assert own.labels == [f"views[{v}].exposure"]
        np.testing.assert_allclose(own.values, [gain], rtol=5e-3)


def test_a_nuisance_pattern_that_reaches_a_fitted_view_is_refused(exposed):
    scene, _, _ = exposed
    paths = nuisance_paths(scene, ["views[*].lights[0].diffuse"])
    assert {i: [str(p) for p in ps] for i, ps in paths.items()} == \
        {2: ["views[2].lights[0].diffuse"], 3: ["views[3].lights[0].diffuse"]}
    refusals = {
        "views[1].exposure": r"reaches views\[1\]\.exposure: .*fit\.toml: views\[1\] is fitted "
                             r"\(not held out\)",
        "views[0].lights[0].diffuse": r"reaches views\[0\]\.lights\[0\]\.diffuse: .*is fitted",
        "materials.warm.diffuse": r"reaches materials\.warm\.diffuse, a value every view shares",
        "views[7].exposure": r"matches nothing",
    }
    for pattern, message in refusals.items():
        with pytest.raises(ParamError, match=message):
            fit(scene, FREE, nuisance=[pattern])       # refused before anything is fitted
    alone = load_scene(scene.path.parent / "truth.toml")
    with pytest.raises(ParamError, match=r"matches no held-out view's value; the held-out "
                                         r"views with a target: none"):
        nuisance_paths(alone, ["views[*].exposure"])


def test_an_exposure_that_can_collapse_with_the_shot_s_light_is_refused_before_the_fit(
        exposed, monkeypatch):
    """With no global ambient, an exposure freed with every colour of the view's only light
    trades with them down to black (calib.problem.gauge): refused before anything is fitted."""
    scene, _, tmp = exposed
    d = tomllib.loads(scene.path.read_text()) | {"light_model": {"ambient": [0, 0, 0, 1]}}
    (tmp / "dark.toml").write_text(tomli_w.dumps(d))
    dark = load_scene(tmp / "dark.toml")
    monkeypatch.setattr(sys.modules["calib.fit"], "compile_ahead",
                        lambda *a, **k: pytest.fail("it fitted"))
    colors = [f"views[*].lights[0].{c}" for c in ("ambient", "diffuse", "specular")]
    with pytest.raises(FitError, match=r"views\[2\]\.exposure is free together with every "
                                       r"color that lights the view"):
        fit(dark, FREE, nuisance=["views[2].exposure"] + colors)
    with pytest.raises(pytest.fail.Exception, match="it fitted"):   # the exposure alone is fine
        fit(dark, FREE, nuisance=["views[2].exposure"] + colors[1:2] + ["views[3].exposure"])


def test_calib_fit_nuisance_writes_both_scores(exposed, job):
    scene, gains, tmp = exposed
    rep, out = tmp / "REPORT.json", tmp / "FITTED.toml"
    code, err = job("fit", scene.path, "--free", FREE[0], "--nuisance", "views[*].exposure",
                    "--no-init", "--keep-outliers", "-o", out, "--report", rep, ok=True)
    assert code == 0, err
    record = json.loads(rep.read_text())
    assert [e["view"] for e in record["holdout"]] == [2, 3]            # the shared-only score
    assert record["options"]["nuisance"] == ["views[*].exposure"]
    for e, (v, gain) in zip(record["holdout_nuisance"], gains.items()):
        assert e["view"] == v and e["success"]
        assert e["rmse_255"] < 1.0 < record["holdout"][v - 2]["rmse_255"]
        assert e["values"].keys() == e["start"].keys() == {f"views[{v}].exposure"}
        assert e["values"][f"views[{v}].exposure"] == pytest.approx(gain, rel=5e-3)
    assert record["holdout_nuisance_errors"]["rmse_255"] < 1.0
    # refused in one line, nothing written
    code, err = job("fit", scene.path, "--free", FREE[0], "--nuisance", "views[0].exposure",
                    "-o", tmp / "other.toml")
    assert code == 2 and "views[0] is fitted (not held out)" in err[0]
