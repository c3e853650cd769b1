"""The grouped Jacobian (calib.solve.jacobian) against plain forward mode, and LM's grouped
normal equations (calib.solve.descent) against optimistix's own damped Newton step: the same
numbers, fewer tangents; a failed factorization is passed on, not called a success."""

import dataclasses

import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
import optimistix as optx
import pytest
import tomli_w

from calib import DEFAULT_FREE, make_state, setup, solve
from calib.solve.descent import GroupedDampedNewton, damped_step
from calib.solve.jacobian import seeds as grouping_seeds
from calib.solve.rows import config, jacobian_rows, rows, structure_of
from examples.scenes import M5, at_defaults, doc
from model import loads_scene, render

ALL = list(DEFAULT_FREE)
FRAME, SPOT = doc("frame"), doc("spot")


def plain(problem):
    """The same problem with plain autodiff (no column groups) and optimistix's own LM step."""
    return dataclasses.replace(problem, grouped=False)


def scene(d, size=(96, 72), **extra):
    d = {**d, "viewport": {"width": size[0], "height": size[1]}, **extra}
    return loads_scene(tomli_w.dumps(d))


def jacobians(problem, values):
    """(grouped: `expand`'s gather, plain forward mode, jax.jacfwd through the grouped JVP)."""
    x, data = jnp.asarray(values, problem.dtype), problem.data
    through_jvp = jax.jit(jax.jacfwd(rows, argnums=1), static_argnums=0)(config(problem), x, data)
    return [np.asarray(jax.jit(jacobian_rows, static_argnums=0)(config(p), x, data))
            for p in (problem, plain(problem))] + [np.asarray(through_jvp)]


CASES = {  # free values, tie, reduce, shade model
    "materials, reduced": (ALL, (), True, "smooth"),
    "materials and a light, full": (ALL + ["rig.diffuse"], (), False, "smooth"),
    "a tie across materials, flat": (ALL, ("materials.wood.diffuse", "materials.steel.diffuse"),
                                     True, "flat"),
}


@pytest.mark.parametrize("case", CASES)
def test_grouped_jacobian_equals_forward_mode(case):
    free, tie, reduce, shade = CASES[case]
    truth = scene({**FRAME, "render": {"shade_model": shade}})
    target = np.asarray(render(truth))
    prior = make_state(truth) if "light" in case else None  # prior rows: one value each
    problem = setup(at_defaults(truth), free, tie, targets=[target], reduce=reduce, prior=prior)
    assert config(problem).colors is not None, "five materials' values share groups"
    rng = np.random.default_rng(1)
    start = problem.params.start_values()
    values = np.clip(start + rng.uniform(0.05, 0.3, start.shape), 0.01, 0.95)
    grouped, reference, through_jvp = jacobians(problem, values)
    assert np.abs(reference).max() > 0
    np.testing.assert_allclose(grouped, reference, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(through_jvp, reference, rtol=1e-12, atol=1e-14)


def test_groups_of_the_thesis_frame():
    problem = setup(at_defaults(scene(FRAME)), ALL + ["rig.diffuse"],
                    targets=[np.asarray(render(scene(FRAME)))])
    colors = np.asarray(config(problem).colors)
    labels = problem.params.labels()
    assert len(labels) == 53
    # the rig's color reads every row: a group of its own per component
    rig = [i for i, l in enumerate(labels) if l.startswith("rig.")]
    assert all((colors == colors[i]).sum() == 1 for i in rig)
    # each material-value kind (e.g. diffuse red) is one group across the five materials
    for field in ("ambient[r]", "diffuse[g]", "specular[b]", "shininess"):
        members = [i for i, l in enumerate(labels)
                   if l.startswith("materials.") and l.endswith(field)]
        assert len(members) == len(M5) and len(set(colors[members])) == 1
    assert colors.max() + 1 == 10 + 3


def test_one_material_keeps_plain_autodiff():
    truth = scene(SPOT)
    problem = setup(at_defaults(truth), ["materials.warm.diffuse", "lights[*].diffuse"],
                    targets=[np.asarray(render(truth))])
    assert config(problem).colors is None  # every value reads the warm sphere's rows


@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_grouped_lm_fits_as_optimistix_lm(dtype):
    truth = scene(SPOT)
    problem = setup(at_defaults(truth), ["materials.*.diffuse", "materials.*.shininess"],
                    targets=[np.asarray(render(truth), np.float64)], dtype=jnp.dtype(dtype))
    assert config(problem).colors is not None
    ours, theirs = solve(problem), solve(plain(problem))
    if dtype == "float64":  # (float32 meets the cost, not rtol 1e-6 on it: max steps)
        assert ours.success and theirs.success
    np.testing.assert_allclose(ours.values, theirs.values, atol=1e-6 if dtype == "float64" else 1e-5)
    assert ours.cost <= theirs.cost * (1 + 1e-6)


@pytest.mark.parametrize("case", ["materials, reduced", "materials and a light, full"])
def test_grouped_normal_equations_equal_jtj(case):
    """LM's grouped JᵀJ and Jᵀr (rows·g² work) equal those of the plain Jacobian, prior
    rows included."""
    free, tie, reduce, _ = CASES[case]
    truth = scene(FRAME)
    prior = make_state(truth) if "light" in case else None
    problem = setup(at_defaults(truth), free, tie, targets=[np.asarray(render(truth))],
                    reduce=reduce, prior=prior)
    cfg, data = config(problem), problem.data
    values = jnp.asarray(problem.params.start_values() + 0.1)
    seeds = grouping_seeds(cfg.colors)

    @jax.jit  # (as in the solve: eager JAX rounds the float32 GL state differently)
    def query(values, data):
        r, lin = jax.linearize(lambda v: rows(cfg, v, data), values)
        f_info = optx.FunctionInfo.ResidualJac(r, lx.FunctionLinearOperator(
            lin, jax.eval_shape(lambda: values)))
        unit, P = structure_of(cfg, data)
        descent = GroupedDampedNewton(jnp.asarray(seeds), unit, jnp.asarray(P))
        return r, descent, descent.query(values, f_info, descent.init(values, None))

    r, descent, state = query(values, data)
    J = jacobians(problem, values)[1]
    np.testing.assert_allclose(state.gram, J.T @ J, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(state.grad, J.T @ np.asarray(r), rtol=1e-10, atol=1e-10)
    lam = 0.3  # the damped step solves (JᵀJ + λI) δ = −Jᵀr
    step, _ = descent.step(jnp.asarray(1 / lam), state)
    np.testing.assert_allclose(step, -np.linalg.solve(J.T @ J + lam * np.eye(len(values)),
                                                      J.T @ np.asarray(r)), rtol=1e-8)


def test_a_failed_factorization_is_passed_on():
    """A damped system that is not positive definite in floating point (here: a non-finite
    JᵀJ, as a non-finite Jacobian gives) is `singular`, with a zero step, not a success."""
    gram, grad = jnp.eye(3), jnp.ones(3)
    step, result = damped_step(gram, grad, jnp.asarray(0.5))
    assert result == optx.RESULTS.successful
    np.testing.assert_allclose(step, np.ones(3) / 1.5)
    for bad in (gram.at[1, 1].set(jnp.nan), gram.at[0, 0].set(-10.0)):
        step, result = damped_step(bad, grad, jnp.asarray(0.5))
        assert result == optx.RESULTS.singular
        assert np.all(np.asarray(step) == 0)


def test_a_solve_whose_step_fails_does_not_report_success():
    """End to end: LM with the grouped descent on a residual whose Jacobian is non-finite
    (one reduced row poisoned with NaN) stops with the failed linear solve's result."""
    import equinox as eqx

    truth = scene(SPOT)
    problem = setup(at_defaults(truth), ["materials.*.diffuse", "materials.*.shininess"],
                    targets=[np.asarray(render(truth), np.float64)])
    assert config(problem).colors is not None
    view = problem.views[0]
    poisoned = eqx.tree_at(lambda v: v.A, view, np.where(
        np.arange(np.asarray(view.A).size).reshape(np.shape(view.A)) == 0, np.nan, view.A))
    result = solve(dataclasses.replace(problem, views=(poisoned,)), max_steps=20)
    assert not result.success and result.status != "successful"
