"""A sweep's OUTDIR, written here only:

    OUTDIR/sweep.json            the sweep: its scenes (name -> file) and fit options
    OUTDIR/<name>.fitted.toml    each fit's FITTED.toml (where it succeeded)
    OUTDIR/<name>.report.json    each fit's REPORT.json (where it ran)
    OUTDIR/records/<name>.json   each finished fit's record: key, status, error, seconds, rows
    OUTDIR/results.csv           the records' rows, one per fit and parameter component

Every file is written atomically (a temporary file and a rename), and a fit's record after its
other files: a fit with a record is done, whatever stopped the sweep after it, and results.csv
is rebuilt from the records after each fit. An OUTDIR is one sweep's: a folder holding other
files, or another sweep's sweep.json, is refused.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

from ..tables.io import atomic_write, remove_leftovers
from .plan import Job, SweepError

SCHEMA = 1
COLUMNS = ("scene", "parameter", "value", "stderr", "ci_low", "ci_high", "identified",
           "status", "seconds", "error")


def fitted(outdir: Path, name: str) -> Path:
    return outdir / f"{name}.fitted.toml"


def report(outdir: Path, name: str) -> Path:
    return outdir / f"{name}.report.json"


def _record(outdir: Path, name: str) -> Path:
    return outdir / "records" / f"{name}.json"


def _manifest(jobs: list[Job], options: dict) -> dict:
    return {"schema": SCHEMA, "scenes": {j.name: str(j.scene) for j in jobs}, "options": options}


def check(outdir: Path, jobs: list[Job], options: dict) -> None:
    """SweepError where `outdir` cannot be this sweep's: a file, a folder holding another
    sweep (other scenes or options) or files that are no sweep's, or a folder whose parent
    does not exist. Nothing is written."""
    where = outdir / "sweep.json"
    if outdir.exists() and not outdir.is_dir():
        raise SweepError(f"-o {outdir}: is a file; a sweep writes into a folder")
    if where.is_file():
        try:
            have = json.loads(where.read_text())
        except (OSError, ValueError) as e:
            raise SweepError(f"{where}: cannot read it ({e}); give another OUTDIR") from None
        want = _manifest(jobs, options)
        if have != want:
            what = [k for k in ("scenes", "options") if have.get(k) != want[k]] or ["schema"]
            raise SweepError(f"-o {outdir}: holds another sweep's results (its "
                             f"{' and '.join(what)} differ, see {where}); give another OUTDIR, "
                             "or the same scenes and options to resume it")
    elif outdir.is_dir() and any(outdir.iterdir()):
        raise SweepError(f"-o {outdir}: holds files that are no sweep's; give an empty or new "
                         "folder")
    elif not outdir.parent.is_dir():
        raise SweepError(f"-o {outdir}: the folder {outdir.parent} does not exist; create it "
                         "first (nothing was run)")


def claim(outdir: Path, jobs: list[Job], options: dict) -> None:
    """Make `outdir` this sweep's (after `check`): the folder and its sweep.json, without the
    temporary files of a sweep that was killed while writing."""
    try:
        (outdir / "records").mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise SweepError(f"-o {outdir}: cannot create it ({e.strerror})") from None
    for where in (outdir, outdir / "records"):    # of a sweep killed while writing
        remove_leftovers(where)
    if not (outdir / "sweep.json").is_file():
        atomic_write(outdir / "sweep.json", json.dumps(_manifest(jobs, options), indent=2) + "\n")


def recorded(outdir: Path, job: Job) -> dict | None:
    """The record of `job` with this key, or None."""
    try:
        rec = json.loads(_record(outdir, job.name).read_text())
    except (OSError, ValueError):
        return None
    return rec if isinstance(rec, dict) and rec.get("key") == job.key else None


def done(outdir: Path, job: Job) -> dict | None:
    """The record of `job` if its fit is done with this key, else None (it is fitted again):
    a fit is not done where its FITTED.toml went missing, or where it was stopped by the
    engine rather than by its scene (a lost worker: `retry`)."""
    rec = recorded(outdir, job)
    if rec is None or rec.get("retry"):
        return None
    if rec.get("status") == "successful" and not fitted(outdir, job.name).is_file():
        return None
    return rec


def keep(outdir: Path, record: dict) -> None:
    """Write a finished fit's record (after its other files)."""
    (outdir / "records").mkdir(exist_ok=True)
    atomic_write(_record(outdir, record["name"]), json.dumps(record, indent=2) + "\n")


def write_table(outdir: Path, jobs: list[Job]) -> Path:
    """OUTDIR/results.csv from the records of `jobs`, in the sweep's order."""
    buf = io.StringIO()
    out = csv.DictWriter(buf, COLUMNS, lineterminator="\n")
    out.writeheader()
    for job in jobs:
        rec = recorded(outdir, job)
        if rec is None:
            continue
        for row in rec["rows"] or [{}]:
            out.writerow(table_row(job.name, row, rec["status"], rec["seconds"], rec["error"]))
    return atomic_write(outdir / "results.csv", buf.getvalue())


def table_row(scene: str, row: dict, status: str, seconds: float, error: str | None) -> dict:
    """One row of results.csv: a fit's `row` (calib.sweep.task.rows; None values blank)."""
    return {"scene": scene, **{k: "" if v is None else v for k, v in row.items()},
            "status": status, "seconds": f"{seconds:.2f}", "error": error or ""}
