"""A fit whose optimum lies on a bound: a metal-like sphere whose highlight is brighter than a
specular of 1 can make it under its light, so the fitted specular sits at 1. The shininess
scan starts the specular exactly there, where the reflection that keeps a color in [0, 1] has
its kink; LM's steps across it are rejected until they are tiny, and the tiny one accepted
passed optimistix's convergence test with the shininess still near its start. The fit must
go on to a stationary point, judged by finite differences of the cost."""

import numpy as np
import pytest

from calib import DEFAULT_FREE, fit
from calib.solve.least_squares import solve
from calib.solve.rows import linearize
from examples.scenes import at_defaults, doc, scene
from model import render, to_uint8


@pytest.fixture(scope="module")
def bright_highlight():
    """(scene at OpenGL's default material, target): the model's 8-bit render at 64x64 of a
    dark, shiny sphere (specular 1, shininess 14) under a light of specular 1, fitted with
    the light's specular at 0.6 (the material's specular would have to be 1/0.6)."""
    d = doc("highlight")
    d["viewport"] = {"width": 64, "height": 64}
    d["materials"]["paint"].update(ambient=[0.1, 0.1, 0.1, 1], diffuse=[0.1, 0.1, 0.08, 1],
                                   specular=[1, 1, 1, 1], shininess=14.0)
    target = to_uint8(render(scene(d))) / 255.0
    d["lights"][0]["specular"] = [0.6, 0.6, 0.6, 1]
    return at_defaults(scene(d)), target


def _cost(problem, values) -> float:
    r, _ = linearize(problem, values)
    return float(r @ r) + problem.const


@pytest.fixture(scope="module")
def fitted(bright_highlight):
    s, target = bright_highlight
    return fit(s, DEFAULT_FREE, targets=[target], outliers=False, profile=False)


def _specular(result) -> list:
    return [i for i, label in enumerate(result.diagnosis.labels) if ".specular" in label]


def test_the_fit_ends_stationary_with_the_specular_on_its_bound(fitted):
    """No value off its bound lowers the cost when moved alone by 1% (a color by 0.01) either
    way, and the specular is at 1."""
    assert fitted.success and fitted.solution.status == "successful"
    v, problem, spec = fitted.values, fitted.problem, _specular(fitted)
    assert np.all(fitted.start[spec] == 1.0)                  # the scan starts on the kink
    assert np.allclose(v[spec], 1.0)
    base = _cost(problem, v)
    for i, label in enumerate(fitted.diagnosis.labels):
        if i in spec or v[i] <= 0.0:
            continue
        h = 0.01 * v[i] if label.endswith("shininess") else max(0.01 * v[i], 0.01)
        for step in (-h, h):
            w = v.copy()
            w[i] += step
            assert _cost(problem, w) >= base * (1 - 1e-6), (label, v[i], step)


def test_lm_stopped_on_the_kink_is_not_called_converged(fitted):
    """LM alone from the scan's start says where it stopped is no stationary point; the fit's
    polish from there lowers the cost."""
    lm = solve(fitted.problem, "lm", start=fitted.start, polish=False)
    assert lm.status == "not_stationary" and not lm.success, lm.stages
    assert fitted.solution.stages[0] == f"lm: not_stationary after {lm.steps} steps"
    assert fitted.solution.cost < lm.cost


def test_an_end_short_of_stationary_says_how_far_and_a_stationary_one_says_nothing(fitted):
    """L-BFGS-B's own test (ftol) can stop where one value alone would still lower the cost:
    its stage then says by how much. The fit's end is stationary, and its stages say nothing
    of the kind; LM's end alone, which is not, gets the note with the one-value gain."""
    from calib.solve.least_squares import _short_of_stationary
    from calib.solve.stationary import one_value_gain

    problem = fitted.problem
    r, J = linearize(problem, fitted.values)
    assert _short_of_stationary(problem, fitted.values, r, J) == ""
    assert not any("ftol" in stage for stage in fitted.solution.stages)
    lm = solve(problem, "lm", start=fitted.start, polish=False)
    r, J = linearize(problem, lm.values)
    note = _short_of_stationary(problem, lm.values, r, J)
    gain = one_value_gain(lm.values, r, J, problem.params.bounds()) / (float(r @ r) + problem.const)
    assert note.endswith(f"would still lower the cost by {gain:.1e} of it") and gain > 1e-6, note
