"""The per-triangle reduction of views whose framebuffer encodes (GL_FRAMEBUFFER_SRGB,
calib.problem.encoded), against the per-pixel rows it stands for: the same cost, Gauss–Newton
matrix JᵀJ and gradient Jᵀr at any point (vertex colors clamped at 1, two-sided lighting,
flat shading, channels below sRGB's knee), finite gradients where a channel is 0, and a fit
on it ending where the per-pixel fit ends."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import tomli_w

from calib import fit
from calib.problem.problem import setup
from calib.problem.residual import rows
from calib.solve.rows import linearize
from examples.oracle import scene_of
from examples.scenes import at_defaults
from model import loads_scene, render

SMALL = {"width": 64, "height": 48}
ON = {"framebuffer_srgb": True}
BRIGHT = [{"position": [1.0, 2.0, 3.0, 0.0], "diffuse": [1.6, 1.4, 1.2, 1],
           "specular": [0.9, 0.9, 0.9, 1], "ambient": [0.2, 0.2, 0.2, 1]}]
DIM = [{"position": [1.0, 2.0, 3.0, 0.0], "ambient": [0, 0, 0, 1],
        "diffuse": [0.006, 0.004, 0.3, 1], "specular": [0.002, 0.002, 0.2, 1]}]
CASES = {
    # a light bright enough that the sphere's lit vertices clamp at 1
    "smooth_clamped": scene_of(viewport=SMALL, render=ON, lights=BRIGHT),
    "flat": scene_of(viewport=SMALL, render={**ON, "shade_model": "flat"}),
    "two_sided": scene_of(viewport=SMALL, render=ON,
                          light_model={"two_side": True, "local_viewer": True}),
    "dark": scene_of(viewport=SMALL, render=ON, light_model={"ambient": [0.0, 0.0, 0.0, 1]},
                     lights=DIM),
}
FREE = ["materials.*.ambient", "materials.*.diffuse", "materials.*.specular",
        "materials.*.shininess"]


def _problems(name, tmp_path):
    """(reduced, per-pixel) fits of case `name` from OpenGL's default materials to the model's
    frame of the case's own materials."""
    truth = loads_scene(tomli_w.dumps(CASES[name]), tmp_path, "scene.toml")
    target = np.asarray(render(truth, dtype=jnp.float64))
    start = at_defaults(truth, ["ambient", "diffuse", "specular", "shininess"])
    reduced = setup(start, FREE, targets=[target])
    pixels = setup(start, FREE, targets=[target], reduce=False)
    return reduced, pixels


def _moments(problem, x):
    r, J = linearize(problem, x)
    return r @ r + problem.const, J.T @ J, J.T @ r


@pytest.mark.parametrize("name", sorted(CASES))
def test_cost_normal_matrix_and_gradient_equal_the_per_pixel_rows(name, tmp_path):
    reduced, pixels = _problems(name, tmp_path)
    assert reduced.reduce and not pixels.reduce
    x0 = reduced.params.start_values()
    rng = np.random.default_rng(7)
    points = [x0, np.clip(x0 + rng.uniform(0, 0.6, len(x0)), 0, None),
              np.where(np.arange(len(x0)) % 4 == 0, 1.0, 0.5 * x0)]
    for x in points:
        cost, JtJ, Jtr = _moments(reduced, x)
        cost_p, JtJ_p, Jtr_p = _moments(pixels, x)
        assert cost == pytest.approx(cost_p, rel=1e-10)
        np.testing.assert_allclose(JtJ, JtJ_p, rtol=1e-9, atol=1e-9 * np.abs(JtJ_p).max())
        np.testing.assert_allclose(Jtr, Jtr_p, rtol=1e-9, atol=1e-9 * np.abs(Jtr_p).max())


def test_the_gradient_is_finite_where_a_channel_is_zero(tmp_path):
    """Red and green of both materials at 0: their pixels sit at the curve's foot."""
    reduced, _ = _problems("dark", tmp_path)
    x = reduced.params.start_values()
    labels = reduced.params.labels()
    x = np.where([lab.endswith(("diffuse[0]", "diffuse[1]", "ambient[0]", "ambient[1]"))
                  for lab in labels], 0.0, x)
    half = lambda v: 0.5 * jnp.sum(rows(reduced.spec, v, reduced.data) ** 2)
    v = jnp.asarray(x, jnp.float64)
    g = np.asarray(jax.jit(jax.grad(half))(v))
    cost = float(jax.jit(half)(v))
    assert np.all(np.isfinite(g)) and np.isfinite(cost)
    _, _, Jtr = _moments(reduced, x)
    np.testing.assert_allclose(g, Jtr, rtol=1e-6, atol=1e-9)


def test_a_fit_on_the_reduction_ends_where_the_per_pixel_fit_ends(tmp_path):
    """Clamped vertices, Gouraud (flat shading's rows are checked above)."""
    truth = loads_scene(tomli_w.dumps(CASES["smooth_clamped"]), tmp_path, "scene.toml")
    target = np.asarray(render(truth, dtype=jnp.float64))
    start = at_defaults(truth, ["diffuse", "shininess"])
    free = ["materials.*.diffuse", "materials.*.shininess"]
    options = dict(targets=[target], outliers=False, profile=False)
    reduced, pixels = fit(start, free, **options), fit(start, free, full=True, **options)
    assert reduced.problem.reduce and not pixels.problem.reduce
    assert reduced.solution.status == pixels.solution.status == "successful"
    np.testing.assert_allclose(reduced.values, pixels.values, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("name", ["two_sided", "flat"])
def test_the_shininess_scan_on_triangle_statistics_matches_its_pixel_rows(name, tmp_path,
                                                                            monkeypatch):
    """The start's scan and the profiles, from statistics taken at each pass, against the
    same scan on the sample's per-pixel rows. (Not on the clamped case: there the profile's
    lowest shininess values saturate the highlight, and which colors its bounded steps keep
    turns on rounding, between runs of either form.)"""
    import dataclasses

    from calib.solve import scan, start

    reduced, _ = _problems(name, tmp_path)
    values = start.initial_values(reduced)
    found = start.profiles(reduced, values)
    monkeypatch.setattr(start, "plan_of",
                        lambda *a: dataclasses.replace(scan.plan_of(*a), reduced=False))
    np.testing.assert_allclose(values, start.initial_values(reduced), rtol=1e-9, atol=1e-12)
    for mine, rows_of in zip(found, start.profiles(reduced, values), strict=True):
        # (at the truth the cost is 0 up to rounding: 1e-30 or exactly 0)
        np.testing.assert_allclose(mine.cost, rows_of.cost, rtol=1e-9,
                                   atol=1e-12 * np.max(rows_of.cost))
        np.testing.assert_allclose(mine.colors, rows_of.colors, rtol=1e-8, atol=1e-10)


def test_the_rows_call_no_lapack(tmp_path):
    """The triangles' factoring is written out (calib.solve.cholesky): a LAPACK eigh per view
    batch is a custom call, and two side by side in one program (a joint fit of two
    reference folders in linear light) deadlocked XLA's CPU thread pool."""
    reduced, _ = _problems("smooth_clamped", tmp_path)
    x = jnp.asarray(reduced.params.start_values())
    text = jax.jit(lambda v, d: rows(reduced.spec, v, d)).lower(x, reduced.data).as_text()
    assert "custom_call" not in text
