"""`calib fit A.toml B.toml ... -o OUTDIR/ [--jobs N] [--scheduler ADDRESS]`: many scenes,
every option applying to every scene, each fit's files and one results table in OUTDIR
(calib.sweep.folder), with a progress bar over fits.

Before anything runs: every scene file exists, the names in OUTDIR are unambiguous
(calib.sweep.plan), OUTDIR is new, empty or this very sweep's, and the engine answers. Then the
fits not done yet (by content key) run on the engine (calib.sweep.engine), and each one's
record is kept as it finishes. A fit that fails is its row and one line on stderr; the others
go on. Exit status: 0 every fit written, 1 some fit failed (its rows say which and why), 2 the
sweep was refused, 130 interrupted (what finished is kept: the same command resumes).
"""

from __future__ import annotations

import os
import sys
from contextlib import nullcontext
from pathlib import Path

from . import folder
from .engine import InProcess, open_engine
from .plan import Job, SweepError, plan
from .task import fit_job

# calib fit's arguments that are not options of each fit
NOT_OPTIONS = ("command", "run", "debug", "scene", "output", "report", "residual_image", "joint",
               "convergence_plot", "quiet", "jobs", "scheduler")
PER_FIT = {"report": "--report", "residual_image": "--residual-image",
           "convergence_plot": "--convergence-plot"}


def is_sweep(args) -> bool:
    """Whether `calib fit`'s arguments ask for a sweep: several scene files, or -o naming a
    folder (an existing one, or a name ending in /). A SweepError for --jobs or --scheduler
    on a single fit."""
    out = str(args.output)
    asked = len(args.scene) > 1 or out.endswith(("/", os.sep)) or Path(out).is_dir()
    if not asked:
        for option, value in (("--jobs", args.jobs), ("--scheduler", args.scheduler)):
            if value is not None:
                raise SweepError(f"{option}: runs the fits of a sweep; give several scene files "
                                 "or -o OUTDIR/ (a folder)")
    return asked


def _options(args) -> dict:
    """Each fit's options, as stored in sweep.json and hashed into the keys."""
    options = {k: v for k, v in vars(args).items() if k not in NOT_OPTIONS}
    if options.get("target") is not None:
        options["target"] = str(Path(options["target"]).resolve())
    return options


def _lost(job: Job, error: BaseException) -> dict:
    """The record of a fit the engine lost (its worker died more often than Dask retries, the
    cluster went away): a failed row now, fitted again by the next run."""
    line = " ".join(str(error).split()) or type(error).__name__
    return {"name": job.name, "scene": str(job.scene), "key": job.key, "status": "error",
            "error": f"the engine lost this fit ({type(error).__name__}: {line})", "retry": True,
            "seconds": 0.0, "worker": None, "warnings": [], "rows": []}


def failed(record: dict) -> bool:
    return record["error"] is not None or record["status"] != "successful"


def cmd_sweep(args) -> int:
    from tqdm import tqdm

    for key, option in PER_FIT.items():
        if getattr(args, key) is not None:
            raise SweepError(f"{option}: a sweep writes each fit's REPORT.json as "
                             "OUTDIR/<name>.report.json and no per-fit images; leave it out, or "
                             "fit that scene alone")
    options = _options(args)
    jobs = plan(args.scene, options, None if args.target is None else Path(args.target))
    outdir = Path(args.output).absolute()
    folder.check(outdir, jobs, options)
    records = {j.name: folder.done(outdir, j) for j in jobs}
    todo = [j for j in jobs if records[j.name] is None]
    say = (lambda *a: None) if args.quiet else print
    warn = lambda line: print(f"calib fit: warning: {line}", file=sys.stderr)
    import jax

    cache = jax.config.jax_compilation_cache_dir or None
    engine = open_engine(args.jobs, args.scheduler, warn) if todo else nullcontext(InProcess())
    with engine as engine:
        folder.claim(outdir, jobs, options)
        say(f"sweep of {len(jobs)} scenes into {outdir}: {len(jobs) - len(todo)} done before"
            + (f", {len(todo)} to fit {engine.description}" if todo else ""))
        bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), desc="sweep", unit=" fits",
                   disable=args.quiet or None, leave=False)
        try:
            for job, outcome in engine.run(fit_job, todo, outdir, options, cache):
                record = _lost(job, outcome) if isinstance(outcome, BaseException) else outcome
                folder.keep(outdir, record)
                folder.write_table(outdir, jobs)
                records[job.name] = record
                bar.update(1)
                bar.set_postfix(failed=sum(failed(r) for r in records.values() if r))
        except KeyboardInterrupt:
            bar.close()
            print(f"calib fit: interrupted; the finished fits are kept in {outdir}: the same "
                  "command resumes the sweep", file=sys.stderr)
            return 130
        bar.close()
    table = folder.write_table(outdir, jobs)
    bad = [r for r in records.values() if failed(r)]
    for r in bad:
        print(f"calib fit: error: {r['name']}: {r['error'] or r['status']}",
              file=sys.stderr)
    say(f"wrote {table}: {len(jobs) - len(bad)} of {len(jobs)} fits written"
        + (f", {len(bad)} failed" if bad else ""))
    return 1 if bad else 0

