"""One fit of a sweep, where an engine runs it (this process, or a worker):

    record = fit_job(job, outdir, options, cache)

It is `calib fit SCENE -o OUTDIR/<name>.fitted.toml --report OUTDIR/<name>.report.json --quiet`
with the sweep's options: the same checks, fit and files as a single fit, so a sweep's fit is
the fit one would get alone. Whatever happens is its record (calib.sweep.folder): the status,
the one-line error of a fit that failed (a scene that does not load, a solve that did not
converge), the warnings, the seconds, the worker, and one row per fitted component from its
REPORT.json. Nothing raises, except an interrupt.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import socket
import threading
import time
from pathlib import Path

from .folder import fitted, report
from .plan import Job

ERROR, WARNING = "calib fit: error: ", "calib fit: warning: "
_ONE_AT_A_TIME = threading.Lock()   # a worker of several threads still fits one scene at a
                                    # time: a fit's stderr is the process's


def use_cache(folder: str | None) -> None:
    """Point this process at the sweep's persistent cache folder (set before its first
    compile; a worker keeps its compiled programs in memory across fits too)."""
    if folder is None:
        return
    import jax

    from ..solve.programs import use_cache as use

    if jax.config.jax_compilation_cache_dir != folder:
        use(folder)


def rows(rep: dict) -> list[dict]:
    """One row per fitted component of a REPORT.json: parameter, value, stderr, ci_low,
    ci_high, identified (None where the report has none)."""
    from ..problem.params import Group
    from ..problem.paths import ParamPath

    out = []
    for e in rep["parameters"].values():
        labels = Group(tuple(ParamPath.parse(p) for p in e["paths"])).labels()
        for i, label in enumerate(labels):
            out.append({"parameter": label, "value": e["value"][i], "stderr": e["stderr"][i],
                        "ci_low": e["ci_low"][i], "ci_high": e["ci_high"][i],
                        "identified": e["identified"][i]})
    return out


def fit_job(job: Job, outdir: Path, options: dict, cache: str | None) -> dict:
    """Fit `job` into `outdir` with the sweep's `options` (calib fit's parsed options, by
    name); returns its record."""
    with _ONE_AT_A_TIME:
        return _fit(job, outdir, options, cache)


def _fit(job: Job, outdir: Path, options: dict, cache: str | None) -> dict:
    use_cache(cache)
    from ..cli import cmd_fit, expected_errors

    outputs = {"output": fitted(outdir, job.name), "report": report(outdir, job.name)}
    for stale in outputs.values():         # an earlier fit's, of other content
        stale.unlink(missing_ok=True)
    target = options.get("target")
    args = argparse.Namespace(**{**options, "target": None if target is None else Path(target)},
                              scene=job.scene, **outputs, residual_image=None,
                              convergence_plot=None, quiet=True)
    said, error = io.StringIO(), None
    start = time.perf_counter()
    try:
        with contextlib.redirect_stderr(said):
            cmd_fit(args)
    except Exception as e:  # noqa: BLE001  (a failed fit is its record's error)
        line = " ".join(str(e).split()) or type(e).__name__
        error = line if isinstance(e, expected_errors()) else \
            f"internal error: {type(e).__name__}: {line}"
    seconds = time.perf_counter() - start
    lines = said.getvalue().splitlines()
    for line in lines:
        if line.startswith(ERROR) and error is None:
            error = line[len(ERROR):]
    rep = None
    if outputs["report"].is_file():
        rep = json.loads(outputs["report"].read_text())
    status = "error" if rep is None else rep["solver"]["status"]
    if error is None and not outputs["output"].is_file():
        error = "no FITTED.toml was written"
    if error is not None and status == "successful":   # solved, but no valid FITTED.toml
        status = "error"
    return {"name": job.name, "scene": str(job.scene), "key": job.key, "status": status,
            "error": error, "retry": False, "seconds": seconds,
            "worker": f"{socket.gethostname()}:{os.getpid()}",
            "warnings": [w[len(WARNING):] for w in lines if w.startswith(WARNING)],
            "rows": [] if rep is None else rows(rep)}
