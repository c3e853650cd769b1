"""A sweep over scene files (calib.sweep) in one process: names in OUTDIR, bad input refused
before anything runs, a failed scene as its row, and a rerun after kill -9 that loses nothing."""

import json
import os
import signal
import time

import pytest

from calib.sweep import SweepError, names
from sweep_scenes import check, records, start_sweep, wait_for, write


def test_scenes_are_named_by_their_stem_or_else_by_their_folders(tmp_path):
    p = lambda *parts: tmp_path.joinpath(*parts)
    assert names([p("refs", "a", "scene.toml"), p("refs", "b", "scene.toml"), p("c.toml")]) == \
        ["a", "b", "c"]
    assert names([p("x", "a", "scene.toml"), p("y", "a", "scene.toml")]) == ["x-a", "y-a"]
    with pytest.raises(SweepError, match="named twice"):
        names([p("a.toml"), p("refs", "..", "a.toml")])
    with pytest.raises(SweepError, match="both would be named 'a'"):
        names([p("a.toml"), p("a", "scene.toml"), p("b", "scene.toml")])


@pytest.fixture
def two(tmp_path):
    scenes, truth = write(tmp_path, 2)
    return scenes, tmp_path / "out"


@pytest.mark.parametrize("argv, says", [
    (["--jobs", "0"], "--jobs: 0 must be at least 1"),
    (["--jobs", "-1"], "--jobs: -1 must be at least 1"),
    (["--report", "r.json"], "--report: a sweep writes each fit's REPORT.json"),
    (["MISSING"], "missing.toml: no such scene file"),
    (["--target", "nowhere.png"], "--target nowhere.png: no such file"),
])
def test_bad_sweeps_are_refused_before_anything_runs(two, job, argv, says):
    scenes, out = two
    missing = [out.parent / "missing.toml"] if argv == ["MISSING"] else []
    code, err = job("fit", *scenes, *missing, "-o", f"{out}/", *argv[len(missing):])
    assert code == 2 and says in err[0], err
    assert not out.exists()


@pytest.mark.parametrize("given", ["--scheduler", "DASK_SCHEDULER_ADDRESS"])
def test_an_unreachable_scheduler_is_one_line_with_its_address_within_seconds(two, job, given,
                                                                              monkeypatch):
    scenes, out = two
    address = "tcp://127.0.0.1:9"
    if given.startswith("--"):
        argv, says = [given, address], f"--scheduler {address}"
    else:
        monkeypatch.setenv(given, address)
        argv, says = [], f"DASK_SCHEDULER_ADDRESS = {address}"
    start = time.monotonic()
    code, err = job("fit", *scenes, "-o", f"{out}/", *argv)
    assert time.monotonic() - start < 20
    assert code == 2 and f"{says}: no Dask scheduler answered" in err[0], err
    assert not out.exists()


def test_without_dask_a_sweep_runs_in_process_and_a_scheduler_is_refused(monkeypatch):
    from calib.sweep import engine

    monkeypatch.setattr(engine, "_dask", lambda: None)
    said = []
    with engine.open_engine(2, None, said.append) as here:
        assert isinstance(here, engine.InProcess)
        assert list(here.run(lambda x, k: x * k, [1, 2], 3)) == [(1, 3), (2, 6)]
    assert "Dask distributed is not installed" in said[0] and "[cluster]" in said[0]
    with pytest.raises(SweepError, match=r"--scheduler tcp://127.0.0.1:8786: needs Dask"):
        with engine.open_engine(None, "tcp://127.0.0.1:8786"):
            pass
    with pytest.raises(SweepError, match=r"--jobs 2 and --scheduler"):
        with engine.open_engine(2, "tcp://127.0.0.1:8786"):
            pass


def test_jobs_and_scheduler_belong_to_a_sweep(two, job):
    scenes, out = two
    code, err = job("fit", scenes[0], "-o", out.parent / "f.toml", "--jobs", "2")
    assert code == 2 and "--jobs: runs the fits of a sweep" in err[0]


def test_an_outdir_of_other_files_is_refused(two, job):
    scenes, out = two
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    code, err = job("fit", *scenes, "-o", out)
    assert code == 2 and "holds files that are no sweep's" in err[0]


def test_a_sweep_killed_in_the_middle_resumes_losing_nothing(tmp_path, job):
    """kill -9 after the first fit: the rerun keeps every record written before (the same
    bytes), fits the rest, and the failed scene is its row with its error; the exit status
    says that something failed. Then the same sweep again fits nothing, and another sweep
    into the same OUTDIR is refused."""
    scenes, truth = write(tmp_path, 3)
    (tmp_path / "bad").mkdir()
    bad = tmp_path / "bad" / "scene.toml"
    bad.write_text("[viewport]\nwidth = 'wide'\n")
    sweep = scenes[:2] + [bad] + scenes[2:]
    out = tmp_path / "out"
    first = start_sweep(sweep, out)
    try:
        wait_for(lambda: records(out), 120, "the first fit's record")
        os.kill(first.pid, signal.SIGKILL)
    finally:
        first.wait(30)
    before = {p.name: p.read_bytes() for p in (out / "records").glob("*.json")}
    assert 1 <= len(before) < 4, sorted(before)

    again = start_sweep(sweep, out)
    _, err = again.communicate(timeout=300)
    assert again.returncode == 1, err
    assert err.splitlines() == ["calib fit: error: bad: " + f"{bad}: viewport.width = 'wide': "
                                "expected an integer in [1, 16384]"], err
    for name, data in before.items():
        assert (out / "records" / name).read_bytes() == data, f"{name} was fitted again"
    check(out, truth, failed=["bad"])
    assert not list(out.glob(".calib-*"))

    kept = {p: p.stat().st_mtime_ns for p in (out / "records").glob("*.json")}
    code, _ = job("fit", *sweep, "-o", f"{out}/", "--free", "materials.*.diffuse", "--no-init",
                  ok=True)
    assert code == 1
    assert {p: p.stat().st_mtime_ns for p in (out / "records").glob("*.json")} == kept
    check(out, truth, failed=["bad"])
    assert json.loads((out / "records" / "s0.json").read_text())["seconds"] > 0
    code, err = job("fit", *sweep, "-o", out, "--free", "materials.*.specular", "--no-init")
    assert code == 2 and "holds another sweep's results (its options differ" in err[0]
