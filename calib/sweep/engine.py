"""Where a sweep's fits run, behind one small interface:

    with open_engine(jobs=2, scheduler=None) as engine:      # an embedded local cluster
        for item, outcome in engine.run(fn, items, *args):   # as each call finishes
            ...                                              # fn's result, or the exception

`jobs=1` and no scheduler: in this process, one call after another. `jobs=N`: N worker
processes (spawned, not forked: a forked JAX runtime is unsafe) of one thread each, on an
embedded Dask LocalCluster torn down at the end. `scheduler=ADDRESS` (or, without `jobs`,
Dask's own DASK_SCHEDULER_ADDRESS): the workers of a running Dask cluster. A worker is a long-lived
process: it keeps the programs it compiled for one fit for the next, and the sweep points
each at the caller's persistent cache folder, so one worker's compile serves the others.
A call whose worker dies is run again on another (Dask's own retry, up to its
`distributed.scheduler.allowed-failures`); an outcome that is an exception is the engine's
failure, not the call's.

Dask rather than Ray: Dask's distributed is pure Python on PyPI for every platform this
package installs on, its LocalCluster starts in a second or two with spawned workers, its
scheduler and workers are plain command-line processes (`dask scheduler`, `dask worker`), and
a call is an ordinary function on picklable arguments. Ray brings a large native runtime and
its own object store, process supervisor and dashboard, for nothing a sweep of independent
fits needs. Without Dask installed (it is the optional extra `cluster`), a sweep runs in
this process, and says so when asked for more.
"""

from __future__ import annotations

import contextlib
import logging
import os
import uuid

from .plan import SweepError

CONNECT_S = 5        # how long a scheduler address may take to answer
INSTALL = "pip install -e '.[cluster]' (or pip install 'dask[distributed]')"


class InProcess:
    """Calls run here, in order."""

    description = "in this process"

    def run(self, fn, items, *args):
        for item in items:
            yield item, fn(item, *args)


class Dask:
    """Calls run on the workers of a Dask `client`, yielded as they finish."""

    def __init__(self, client, description: str):
        self.client, self.description = client, description

    def run(self, fn, items, *args):
        from distributed import as_completed

        futures = {self.client.submit(fn, item, *args, pure=False,
                                      key=f"calib-fit-{getattr(item, 'name', 'call')}-"
                                          f"{uuid.uuid4().hex[:8]}"): item for item in items}
        try:
            for future in as_completed(futures, loop=self.client.loop):
                try:
                    outcome = future.result()
                except Exception as e:  # noqa: BLE001  (a lost worker, a lost scheduler)
                    outcome = e
                yield futures[future], outcome
        finally:
            for future in futures:
                future.cancel()


def _dask():
    try:
        import dask
        import distributed
    except ImportError:
        return None
    logging.getLogger("distributed").setLevel(logging.ERROR)
    return dask, distributed


def _connect(distributed, address: str, given: str):
    try:
        return distributed.Client(address, timeout=CONNECT_S, set_as_default=False)
    except Exception as e:  # noqa: BLE001  (a timeout, a refused or malformed address)
        line = " ".join(str(e).split()) or type(e).__name__
        raise SweepError(f"{given} {address}: no Dask scheduler answered within "
                         f"{CONNECT_S} s ({line}); start one (dask scheduler) or give its "
                         "address") from None


@contextlib.contextmanager
def open_engine(jobs: int | None = None, scheduler: str | None = None, warn=print):
    """The engine for `jobs` local workers or a cluster's `scheduler` address (see the module
    docstring): a scheduler given wins over DASK_SCHEDULER_ADDRESS, which wins over no
    `jobs`, which is jobs=1. SweepError for both given, jobs < 1, or a scheduler that does not
    answer. `warn` says it when Dask is not installed and jobs > 1 (the sweep then runs
    here)."""
    if jobs is not None and jobs < 1:
        raise SweepError(f"--jobs {jobs}: must be at least 1")
    if jobs is not None and scheduler is not None:
        raise SweepError(f"--jobs {jobs} and --scheduler {scheduler}: a cluster has its own "
                         "workers; give one of them")
    given = "--scheduler"
    if scheduler is None and jobs is None:
        scheduler = os.environ.get("DASK_SCHEDULER_ADDRESS") or None
        given = "DASK_SCHEDULER_ADDRESS ="
    jobs = jobs or 1
    if scheduler is None and jobs == 1:
        yield InProcess()
        return
    found = _dask()
    if found is None:
        if scheduler is not None:
            raise SweepError(f"{given} {scheduler}: needs Dask distributed, which is not "
                             f"installed: {INSTALL}")
        warn(f"--jobs {jobs}: Dask distributed is not installed, so the fits run in this "
             f"process, one at a time; for workers: {INSTALL}")
        yield InProcess()
        return
    dask, distributed = found
    with dask.config.set({"distributed.worker.multiprocessing-method": "spawn"}):
        if scheduler is not None:
            client, cluster = _connect(distributed, scheduler, given), None
            n = len(client.scheduler_info().get("workers", {}))
            description = f"on the cluster at {scheduler} ({n} workers now)"
        else:
            cluster = distributed.LocalCluster(
                n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None,
                silence_logs=logging.ERROR)
            client = distributed.Client(cluster, set_as_default=False)
            description = f"on {jobs} local worker processes"
        try:
            yield Dask(client, description)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
