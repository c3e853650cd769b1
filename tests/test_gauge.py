"""Fits that must not say "successful" when they are not: the exposure gauge (a gain on a
linear target fitted with every color that lights the view), targets saturated at the fitted
exposure, black frames on black targets, values on a bound with no standard error, and
several starts along a free exposure (calib.problem.gauge, calib.fit, calib.solve.multistart).
"""

import numpy as np
import pytest
import tomli_w

import calib.cli
from calib import FitError, fit, setup
from calib.fit import degenerate
from calib.problem.color import srgb_to_linear
from calib.results.images import fitted_images
from calib.solve import multistart
from examples.scenes import doc, scene
from model import render

COLORS = ["materials.*.ambient", "materials.*.diffuse", "materials.*.specular"]
EXPOSURE = ["views[0].exposure"]


def _linear(exposure_true=2.0, size=32):
    """The highlight sphere as a linear target: the model's render as radiance at a gain of
    1/exposure_true; the scene at exposure 1. Returns (scene, [target])."""
    d = doc("highlight")
    d["viewport"] = {"width": size, "height": size}
    d["views"] = [{"encoding": "linear"}]
    s = scene(d)
    shown = np.asarray(render(s), np.float64)
    return s, [np.asarray(srgb_to_linear(shown)) / exposure_true]


def test_exposure_with_every_color_of_the_view_is_refused_before_solving():
    s, target = _linear()
    with pytest.raises(FitError) as e:
        setup(s, EXPOSURE + COLORS, targets=target)
    message = str(e.value)
    for name in ("views[0].exposure", "materials.paint.ambient", "materials.paint.diffuse",
                 "materials.paint.specular", "black"):
        assert name in message, message
    # the light model's ambient is held, but the material's ambient is free: still a gauge;
    # with the diffuse held (one color sets the scale) there is none
    setup(s, EXPOSURE + ["materials.*.ambient", "materials.*.specular"], targets=target)


def test_a_free_light_or_attenuation_counts_as_a_way_to_black():
    s, target = _linear()
    setup(s, EXPOSURE + ["materials.*.diffuse"], targets=target)     # ambient, specular held
    # the light model's ambient times the material's is held: no way to black without the
    # material's ambient; with it, a free attenuation or a free light specular completes one
    setup(s, EXPOSURE + ["materials.*.diffuse", "lights[0].constant_attenuation"],
          targets=target)
    for extra in (["materials.*.ambient", "lights[0].constant_attenuation"],
                  ["materials.*.ambient", "lights[0].specular"]):
        with pytest.raises(FitError, match="views\\[0\\].exposure"):
            setup(s, EXPOSURE + ["materials.*.diffuse"] + extra, targets=target)


def test_the_cli_refuses_the_gauge_in_one_line_and_writes_nothing(tmp_path, capsys):
    d = doc("highlight")
    d["viewport"] = {"width": 16, "height": 16}
    d["views"] = [{"target": "t.png", "encoding": "linear"}]
    import png
    with open(tmp_path / "t.png", "wb") as f:
        png.Writer(16, 16, greyscale=False, bitdepth=16).write(
            f, np.full((16, 48), 9000, np.uint16))
    (tmp_path / "s.toml").write_text(tomli_w.dumps(d))
    code = calib.cli.main(["fit", str(tmp_path / "s.toml"), "-o", str(tmp_path / "f.toml"),
                           "--free", "views[*].exposure", "--tie", "views[*].exposure",
                           "--free", "materials.paint.*"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "views[0].exposure" in err[0], err
    assert str(tmp_path / "s.toml") in err[0]
    assert not (tmp_path / "f.toml").exists()


def test_a_target_saturated_at_the_fitted_exposure_is_no_success():
    s, target = _linear()
    problem = setup(s, EXPOSURE, targets=target)
    images = fitted_images(problem, problem.params.base)
    assert degenerate(problem, problem.params.base, images) is None
    for exposure, words in ((1e4, "saturated"), (1e-9, "both black")):
        state = problem.params.state(np.array([exposure]))
        black = [np.zeros_like(i) for i in images]
        why = degenerate(problem, state, black if exposure < 1 else images)
        assert why is not None and words in why and "views[0]" in why, why


def test_the_exposure_alone_is_fitted_and_its_starts_agree():
    s, target = _linear(exposure_true=2.0)
    result = fit(s, EXPOSURE, targets=target, outliers=False)
    assert result.success and result.failure is None
    np.testing.assert_allclose(result.values, [2.0], rtol=2e-3)
    assert any(st.startswith("multi-start over the exposure") for st in result.solution.stages)
    assert result.notes == []          # the three starts end in one basin


def test_a_value_on_its_bound_with_no_standard_error_is_not_identified():
    """A float64 target drawn with diffuse red at its bound 1, fitted exactly: the red has no
    standard error (the residual is zero to rounding) and must not be called identified."""
    d = doc("highlight")
    d["viewport"] = {"width": 32, "height": 32}
    d["materials"]["paint"]["diffuse"] = [1.0, 0.3, 0.2, 1.0]
    truth = scene(d)
    target = [np.asarray(render(truth, dtype=np.float64))]
    d["materials"]["paint"]["diffuse"] = [0.5, 0.5, 0.5, 1.0]
    result = fit(scene(d), ["materials.paint.diffuse"], targets=target, start=False,
                 outliers=False, profile=False)
    assert result.success
    np.testing.assert_allclose(result.values, [1.0, 0.3, 0.2], atol=1e-6)
    d_ = result.diagnosis
    assert d_.at_bound == ["materials.paint.diffuse[r]"]
    assert list(d_.identified) == [False, True, True]
    assert np.isnan(d_.stderr[0]) and np.isnan(d_.ci_low[0])


class _Sol:
    def __init__(self, value, cost, success=True):
        self.values, self.cost, self.success = np.array([value]), cost, success
        self.status = "successful" if success else "nonfinite"
        self.stages, self.steps, self.compile_s, self.run_s = ["lm: ..."], 3, 0.0, 0.1


def test_best_of_starts_keeps_the_lowest_cost_and_says_when_starts_disagree(monkeypatch):
    s, target = _linear()
    problem = setup(s, EXPOSURE, targets=target)
    ends = {0.5: _Sol(8.0, 1.0), 2.0: _Sol(3.0, 9.0, success=False)}
    monkeypatch.setattr(multistart, "replace", lambda sol, **kw: (sol, kw))
    (best, changes), kept, note = multistart.best_of_starts(
        problem, _Sol(5.05, 2.0), np.array([1.0]), lambda x: ends[float(x[0])])
    assert kept[0] == 0.5
    assert best.values[0] == 8.0 and note is not None and "depends on the start" in note
    assert "5.05" in note and "8" in note and "multi-start" in changes["stages"][-1]
    (best, _), _, note = multistart.best_of_starts(
        problem, _Sol(8.0, 1.0), np.array([1.0]), lambda x: _Sol(8.0, 1.0 + 1e-9))
    assert note is None
