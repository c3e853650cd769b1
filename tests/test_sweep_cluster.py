"""A sweep on Dask (calib.sweep.engine): an embedded local cluster that loses a worker in the
middle, and a cluster started apart (`dask scheduler`, `dask worker`) given by --scheduler.
Every process a test starts is gone when it ends."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil

from sweep_scenes import ROOT, check, records, start_sweep, wait_for, write


def _stop(processes) -> None:
    """Kill what is left of `processes` (psutil.Process) and wait for each."""
    for p in processes:
        try:
            p.kill()
        except psutil.NoSuchProcess:
            pass
    psutil.wait_procs(processes, timeout=30)


def _workers(sweep: psutil.Process) -> list:
    """The worker processes of a sweep's local cluster: its spawned children."""
    return [c for c in sweep.children(recursive=True)
            if "spawn_main" in " ".join(c.cmdline()) and "resource_tracker" not in
            " ".join(c.cmdline())]


def _pid(record: dict) -> int:
    return int(record["worker"].rsplit(":", 1)[1])


def _fitting(workers: list, done: dict):
    """A worker in the middle of a fit: one that has finished none (it is on its first), or,
    where both finished their first fits at once and went on to their next, the one using
    the most CPU over a moment."""
    first = [w for w in workers if w.pid not in {_pid(r) for r in done.values()}]
    if first:
        return first[0]
    for w in workers:
        w.cpu_percent(None)
    time.sleep(0.2)
    return max(workers, key=lambda w: w.cpu_percent(None))


def test_a_local_cluster_that_loses_a_worker_finishes_every_fit(tmp_path):
    """4 scenes on --jobs 2; once a fit is done, a worker that is still fitting is killed
    (kill -9): Dask runs its fit again on a worker, and every row is there and right. No
    worker outlives the sweep."""
    scenes, truth = write(tmp_path, 4)
    out = tmp_path / "out"
    sweep = start_sweep(scenes, out, "--jobs", "2")
    me, seen, workers = psutil.Process(sweep.pid), set(), []
    try:
        workers = wait_for(lambda: w if len(w := _workers(me)) == 2 else None, 60,
                           "two workers")
        done = wait_for(lambda: records(out), 120, "the first fit")
        assert len(done) <= 2, sorted(done)      # both workers still have a fit to do
        victim = _fitting(workers, done)
        pending = set(truth) - set(records(out))  # read again: _fitting may take a moment
        victim.kill()
        while sweep.poll() is None:              # the worker the nanny starts again, too
            try:
                seen.update(_workers(me))
            except psutil.NoSuchProcess:
                pass
            time.sleep(0.1)
        err = sweep.stderr.read()
        assert sweep.returncode == 0, err
    finally:
        _stop([me] if sweep.poll() is None else [])
        seen.update(workers)
        _, alive = psutil.wait_procs(list(seen), timeout=15)
        _stop(alive)
    assert not alive, f"{alive} outlived the sweep"
    assert not victim.is_running()
    check(out, truth)
    final = records(out)      # what was left when it died, another process fitted
    assert all(_pid(final[name]) != victim.pid for name in pending), (victim.pid, final)


def _started(argv, log: Path, **kw) -> subprocess.Popen:
    """A process of the cluster, its output in `log` (a pipe nobody reads would fill up)."""
    with open(log, "w") as f:
        return subprocess.Popen(argv, stdout=f, stderr=subprocess.STDOUT, cwd=ROOT, **kw)


def test_a_sweep_on_a_scheduler_and_workers_started_apart(tmp_path):
    """`dask scheduler` and two `dask worker` processes on 127.0.0.1, as a cluster is run;
    `calib fit ... --scheduler ADDRESS` fits on them: every row right, each fit by one of the
    two workers, and the cluster torn down after."""
    scenes, truth = write(tmp_path, 2)
    out, info = tmp_path / "out", tmp_path / "scheduler.json"
    dask = str(Path(sys.executable).parent / "dask")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])}
    procs = [_started([dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                       "--scheduler-file", str(info)], tmp_path / "scheduler.log", env=env)]
    try:
        wait_for(lambda: info.is_file() and info.stat().st_size, 60, "the scheduler")
        address = json.loads(info.read_text())["address"]
        for i in range(2):
            procs.append(_started([dask, "worker", address, "--nthreads", "1", "--host",
                                   "127.0.0.1", "--no-dashboard"], tmp_path / f"worker{i}.log",
                                  env=env))
        sweep = start_sweep(scenes, out, "--scheduler", address)
        _, err = sweep.communicate(timeout=240)
        assert sweep.returncode == 0, err
        check(out, truth)
        tree = {c.pid for p in procs[1:] for c in [psutil.Process(p.pid),
                                                   *psutil.Process(p.pid).children(True)]}
        ran = {_pid(r) for r in records(out).values()}
        assert ran <= tree, (ran, tree)
    finally:
        everything = []
        for p in procs:
            try:
                everything += [psutil.Process(p.pid), *psutil.Process(p.pid).children(True)]
            except psutil.NoSuchProcess:
                pass
        for p in procs:
            p.send_signal(signal.SIGTERM)
        _, alive = psutil.wait_procs(everything, timeout=20)
        _stop(alive)
        for p in procs:
            p.wait(10)
    assert not alive, f"{alive} outlived SIGTERM"
