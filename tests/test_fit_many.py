"""calib.fit_many: N fits of one scene in one compiled program, each member the Fit that
calib.fit makes of it (the single fit is the truth), a failing member failing alone, programs
kept per batch size, bad input refused before anything runs.

The scene is examples/scenes/highlight.toml at 48x48, its material at OpenGL's defaults; the
members are noise trials of its 8-bit frame (Gaussian, 2/255, rounded to 8 bits) and one
target no such sphere can make: the frame in a saturated red (twice as bright, green and blue
at a tenth), where LM creeps along a kink at the color bounds and L-BFGS-B after it runs out
of steps too (it takes more than 30; the trials take at most 25). The batches run 5 members
with max_steps 30, all in lockstep (one `jax.vmap`), so one program serves them; one batch
runs the default (one member at a time in the program).
"""

import numpy as np
import pytest
from jax._src import monitoring

import calib
from calib.batch import mapped, solve_many
from calib.batch.budget import kept, lockstep_within
from examples.scenes import at_defaults, scene
from model import render, to_uint8
from model.budget import BudgetError, need

MAX_STEPS, N = 30, 5
FAIL_STEPS = 5
COMPILING = ("/jax/core/compile/jaxpr_to_mlir_module_duration",
             "/jax/core/compile/backend_compile_duration")


def trials(seed: int, n: int, clean: np.ndarray) -> list:
    rng = np.random.default_rng(seed)
    return [np.clip(np.round((clean + 2 / 255 * rng.standard_normal(clean.shape)) * 255) / 255,
                    0, 1) for _ in range(n)]


@pytest.fixture(scope="module")
def job():
    truth = scene("highlight", width=48, height=48)
    clean = to_uint8(render(truth)) / 255.0
    rng = np.random.default_rng(7)
    red = np.clip(clean * np.array([2.0, 0.2, 0.2]) + 0.03 * rng.standard_normal(clean.shape),
                  0, 1)
    # seed 11's trials 1, 2, 6, 7 take 15 to 24 steps
    members = [trials(11, 8, clean)[k] for k in (1, 2, 6, 7)] + [red]
    return at_defaults(truth), clean, members


@pytest.fixture(scope="module")
def batch(job):
    fitted, _, members = job
    # 5 LM steps and 20 of L-BFGS-B's polish: the trials converge, the red target runs out
    fits = calib.fit_many(fitted, targets=[[t] for t in members], max_steps=FAIL_STEPS,
                          lockstep=N)
    singles = [calib.fit(fitted, targets=[t], max_steps=FAIL_STEPS) for t in members]
    return fits, singles


def test_every_member_is_its_single_fit(batch):
    fits, singles = batch
    assert len(fits) == N
    for m, (many, one) in enumerate(zip(fits, singles)):
        assert isinstance(many, calib.Fit)
        assert many.solution.status == one.solution.status, m
        assert many.success == one.success, m
        np.testing.assert_allclose(many.values, one.values, rtol=1e-6, atol=1e-9,
                                   err_msg=f"member {m}")
        np.testing.assert_allclose(many.start, one.start, rtol=1e-12)
        np.testing.assert_allclose(many.diagnosis.stderr, one.diagnosis.stderr, rtol=1e-5)
        assert list(many.diagnosis.identified) == list(one.diagnosis.identified)
        np.testing.assert_allclose(many.images[0], one.images[0], atol=1e-6)
        assert many.options == one.options
        assert (many.outliers is None) == (one.outliers is None)


def test_the_failing_member_fails_alone(batch):
    fits, singles = batch
    assert [f.success for f in fits] == [True] * (N - 1) + [False]
    assert fits[-1].solution.status == "max_steps_reached"
    assert all(f.diagnosis.views[0]["rmse_255"] < 3 for f in fits[:-1])


def test_a_second_batch_of_the_same_size_compiles_nothing(job, batch):
    """Other trials, the same size and options: no program is lowered or compiled again (the
    stages that compile ahead only read shapes: an abstract trace), and the members are still
    their single fits."""
    fitted, clean, _ = job
    compiles = []
    listener = lambda event, *a, **k: compiles.append(event) if event in COMPILING else None
    monitoring.register_event_duration_secs_listener(listener)
    held = mapped_programs()
    try:
        others = trials(12, N, clean)
        fits = calib.fit_many(fitted, targets=[[t] for t in others], max_steps=FAIL_STEPS,
                              lockstep=N)
    finally:
        monitoring.unregister_event_duration_listener(listener)
    assert compiles == [], compiles
    assert mapped_programs() == held
    one = calib.fit(fitted, targets=[others[0]], max_steps=FAIL_STEPS)
    np.testing.assert_allclose(fits[0].values, one.values, rtol=1e-6, atol=1e-9)


def mapped_programs() -> int:
    from calib.solve import programs

    return programs.count(mapped._program)


def test_a_member_that_diverges_leaves_the_others_alone(job, batch):
    """A target holding NaN (which calib.fit refuses; Problem.with_targets does not check)
    makes a residual that is NaN from the first step: in the same vmapped program the other
    members' solves are the single solves."""
    fitted, _, members = job
    base = batch[1][0].problem
    broken = members[0].copy()
    broken[20:28, 20:28] = np.nan
    problems = [base.with_targets([t]) for t in members[:4]] + [base.with_targets([broken])]
    starts = [base.params.start_values()] * N
    got = solve_many(problems, starts, max_steps=MAX_STEPS, lockstep=N)
    assert not got[-1].success and got[-1].status != "max_steps_reached", got[-1].status
    for problem, start, solution in zip(problems[:4], starts, got[:4]):
        one = calib.solve(problem, max_steps=MAX_STEPS, start=start)
        assert solution.status == one.status
        np.testing.assert_allclose(solution.values, one.values, rtol=1e-6, atol=1e-9)


def test_multi_start_from_start_vectors_on_the_scenes_own_target(small_fit, batch):
    """targets=None: every member fits the scene file's target, each from its row of starts,
    as calib.fit with that start does; with the default lockstep (one member at a time in
    the program, on a CPU)."""
    from model import load_scene

    fitted = load_scene(small_fit)
    base = batch[1][0]
    rng = np.random.default_rng(3)
    starts = np.clip(base.values + 0.05 * rng.standard_normal((N, base.values.size)), 0.01, None)
    fits = calib.fit_many(fitted, starts=starts, max_steps=MAX_STEPS)
    for row, many in zip(starts, fits[:2]):
        one = calib.fit(fitted, start=row, max_steps=MAX_STEPS)
        assert many.solution.status == one.solution.status
        np.testing.assert_allclose(many.values, one.values, rtol=1e-6, atol=1e-9)
        assert many.options["start"] == "values" and many.options["targets"] == "scene"


def test_a_target_of_another_size_is_refused_naming_the_member(job, monkeypatch):
    fitted, clean, members = job
    monkeypatch.setattr(calib.problem.problem, "prepare",
                        lambda *a: pytest.fail("rasterized before the sizes were checked"))
    bad = [[t] for t in members[:2]] + [[clean[:40, :40]]]
    with pytest.raises(calib.FitError, match=r"targets\[2\]\[0\] \(views\[0\]\): array of "
                       r"40x40 pixels; the scene's viewport is 48x48"):
        calib.fit_many(fitted, targets=bad)
    with pytest.raises(calib.FitError, match=r"masks\[1\]\[0\]"):
        calib.fit_many(fitted, targets=bad[:2], masks=[None, [np.ones((48, 40))]])
    with pytest.raises(calib.FitError, match=r"targets\[0\]: one ndarray"):
        calib.fit_many(fitted, targets=[members[0]])


def test_an_unusable_target_is_refused_naming_its_member(job):
    """A white target (every channel saturated: calib.fit refuses it) is refused before any
    solve, naming the member, whether it is the first (the one setup prepares) or a later one;
    an option error names none."""
    fitted, _, members = job
    white = np.ones_like(members[0])
    for position in (0, 2):
        targets = [[t] for t in members[:3]]
        targets[position] = [white]
        with pytest.raises(calib.FitError, match=rf"^targets\[{position}\]: .*100\.0% of the "
                           "target's channels on the scene are saturated"):
            calib.fit_many(fitted, targets=targets)
    with pytest.raises(calib.FitError, match="^loss 'l1'; valid"):
        calib.fit_many(fitted, targets=[[t] for t in members[:2]], loss="l1")


def test_bad_starts_and_counts_are_refused(job, small_fit, tmp_path):
    from model import load_scene

    fitted, _, members = job
    with pytest.raises(calib.FitError, match="give targets"):
        calib.fit_many(fitted)
    with pytest.raises(calib.FitError, match="2 target sets but 3 starts"):
        calib.fit_many(fitted, targets=[[t] for t in members[:2]], starts=np.zeros((3, 10)))
    own = load_scene(small_fit)
    with pytest.raises(calib.SolveError, match=r"starts: shape \(2, 9\); expected \(2, 10\)"):
        calib.fit_many(own, starts=np.zeros((2, 9)))
    starts = np.full((2, 10), 0.5)
    starts[1, 3] = np.nan
    with pytest.raises(calib.SolveError, match=r"starts\[1\]: non-finite"):
        calib.fit_many(own, starts=starts)


def test_a_batch_too_large_for_memory_is_refused_before_anything_runs(job, monkeypatch):
    """256 members of a 512x512 view of the sphere, against a limit of 2 GB: the members'
    results alone (256 x 512² x 50 bytes, 3.1 GB) do not fit; nothing is rasterized first."""
    fitted, _, _ = job
    big = scene("highlight", width=512, height=512)
    monkeypatch.setenv("CALIB_MEMORY_LIMIT", "2G")
    monkeypatch.setattr(calib.problem.problem, "prepare",
                        lambda *a: pytest.fail("rasterized before the budget was checked"))
    with pytest.raises(BudgetError, match=r"a batch of 256 fits of 1 view\(s\) of 512x512 "
                       r"pixels needs about 3\.\d GB .* 2\.0 GB is available"):
        calib.fit_many(big, targets=[[np.zeros((512, 512, 3))]] * 256)


def test_the_lockstep_group_shrinks_to_what_fits(job, monkeypatch):
    """Members in flight each count as a single fit (model.budget.need): with room for the
    results, the shared views and three members, a lockstep of 8 runs 3 at a time."""
    fitted, _, _ = job
    each = need(48, 48, len(fitted.mesh.triangles), "fit")
    room = 16 * kept(fitted, 1, 0, False) + each + 3 * each + each // 2
    monkeypatch.setenv("CALIB_MEMORY_LIMIT", str(room))
    assert lockstep_within(fitted, 16, 8, 1, 0, False) == 3
    assert lockstep_within(fitted, 16, 2, 1, 0, False) == 2
