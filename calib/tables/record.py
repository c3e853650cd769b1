"""The fit record, written and read here only: REPORT.json and the `[fit]` table of a fitted
scene file (FITTED.toml). Both carry one schema version; their dates come from one clock,
which honours SOURCE_DATE_EPOCH (reproducible files). The tables (`build_table`), the fit's
writer (calib.results.record) and the regression checks (calib.check) all read it here.

    now() -> "2026-12-17T08:00:00Z"        sha256(path) -> hex digest
    provenance(gl=None) -> {toolkit, jax, jaxlib, backend[, gl]}
    write_report(path, rep)                 read_report(path) -> REPORT.json as a dict
    fit_table(rep, scene_path) -> the [fit] table of a report
    read_fit(path) -> the [fit] table of FITTED.toml, or None
    read_record(path) -> either file as one shape:
        {path, kind: "report" | "fitted", scene, targets: [{path, sha256}], options,
         provenance, parameters: {parameter path: {value, stderr, identified}}}
        (lists per component; stderr None where there is none)
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
import tomllib
from pathlib import Path

from .. import __version__
from .io import atomic_write
from .presets import TableError

SCHEMA = 1
SCHEMAS = (1,)          # versions of REPORT.json and [fit] that read_fit reads
UNCERTAINTY = ("value", "stderr", "ci_low", "ci_high", "identified")


class RecordError(TableError):
    """A record (REPORT.json, [fit]) that cannot be read; the message names the file."""


def now() -> str:
    """The time a record is written, UTC, ISO 8601: SOURCE_DATE_EPOCH if set, else now."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    try:
        t = float(epoch) if epoch else time.time()
    except ValueError:
        raise RecordError(f"SOURCE_DATE_EPOCH = {epoch!r}: expected seconds since 1970") from None
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(t))


def sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def provenance(gl: dict | None = None) -> dict:
    """What produced a record: toolkit, jax and jaxlib versions, the JAX backend, and the
    OpenGL strings (vendor, renderer, version) where OpenGL rendered (`gl`)."""
    import jax
    import jaxlib

    out = {"toolkit": __version__, "jax": jax.__version__,
           "jaxlib": getattr(jaxlib, "__version__", "?"), "backend": jax.default_backend()}
    if gl:
        out["gl"] = dict(gl)
    return out


def write_report(path, rep: dict) -> None:
    atomic_write(path, json.dumps(rep, indent=2) + "\n")


def _check_schema(path, where: str, got) -> None:
    if got not in SCHEMAS or isinstance(got, bool):
        raise RecordError(f"{path}: {where}schema = {got!r} is not a supported version; "
                          f"supported versions: {', '.join(map(str, SCHEMAS))}")


def read_report(path) -> dict:
    """REPORT.json as written by `write_report`, its schema and parameter table checked."""
    path = Path(path)
    try:
        rep = json.loads(path.read_text())
    except OSError as e:
        raise RecordError(f"{path}: cannot read the report ({e.strerror or e})") from None
    except (ValueError, UnicodeDecodeError) as e:
        raise RecordError(f"{path}: not a complete REPORT.json ({e})") from None
    if not isinstance(rep, dict):
        raise RecordError(f"{path}: a REPORT.json is a JSON object, not {type(rep).__name__}")
    _check_schema(path, "", rep.get("schema"))
    params = rep.get("parameters")
    if not isinstance(params, dict) or not all(
            isinstance(e, dict) and isinstance(e.get("paths"), list) and "value" in e
            for e in params.values()):
        raise RecordError(f"{path}: 'parameters' must map each label to its 'paths' and "
                          "'value' (a REPORT.json of calib fit)")
    return rep


def fit_table(rep: dict, scene_path) -> dict:
    """The `[fit]` table of a fitted scene file from its report `rep`: provenance, the fit's
    options (those that are not None), image errors, and per parameter path its value and
    uncertainty (NaN for none, as TOML has no null)."""
    nan = lambda v: [float("nan") if x is None else x for x in v]
    return {"schema": SCHEMA, "toolkit": __version__, "date": rep["date"],
            "scene": str(scene_path), "targets": rep["targets"],
            "status": rep["solver"]["status"], "steps": rep["solver"]["steps"],
            "loss": rep["solver"]["loss"], "image_errors": rep["image_errors"],
            **{k: rep[k] for k in ("holdout_errors", "holdout_nuisance_errors") if k in rep},
            **{k: {n: v for n, v in rep[k].items() if v is not None}   # TOML has no null
               for k in ("options", "provenance") if k in rep},
            "parameters": {p: {"value": e["value"], "stderr": nan(e["stderr"]),
                               "ci_low": nan(e["ci_low"]), "ci_high": nan(e["ci_high"]),
                               "identified": e["identified"]}
                           for e in rep["parameters"].values() for p in e["paths"]}}


def read_fit(path) -> dict | None:
    """The validated `[fit]` table of a fitted scene file, or None. Parameter entries have every
    field as a list (a scalar parameter is a list of one)."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            fit = tomllib.load(f).get("fit")
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise RecordError(f"{path}: cannot read the fitted scene ({e})") from None
    if fit is None:
        return None
    if not isinstance(fit, dict):
        raise RecordError(f"{path}: [fit] must be a table")
    _check_schema(path, "[fit].", fit.get("schema"))
    params, entries = {}, fit.get("parameters", {})
    if not isinstance(entries, dict):
        raise RecordError(f"{path}: [fit.parameters] must be a table of parameter paths")
    for name, entry in entries.items():
        bad = set(entry) - set(UNCERTAINTY) if isinstance(entry, dict) else {"(not a table)"}
        if bad or "value" not in entry:
            raise RecordError(f"{path}: [fit.parameters.{name!r}] needs 'value' and may have "
                              f"{', '.join(UNCERTAINTY[1:])}; got {sorted(bad) or 'no value'}")
        params[name] = {k: v if isinstance(v, list) else [v] for k, v in entry.items()}
    return {**{k: v for k, v in fit.items() if k != "parameters"}, "parameters": params}


def _entries(path, pairs) -> dict:
    """{parameter path: {value, stderr, identified}} of (path, entry) pairs, stderr None where
    NaN or absent; RecordError naming the parameter whose lists do not agree."""
    out = {}
    for name, e in pairs:
        try:
            value = [float(v) for v in e["value"]]
            se = [None if s is None or not math.isfinite(s) else float(s)
                  for s in e.get("stderr", [None] * len(value))]
            ident = [bool(b) for b in e.get("identified", [True] * len(value))]
        except (TypeError, ValueError, KeyError):
            raise RecordError(f"{path}: parameter {name}: value, stderr and identified must "
                              "be lists of numbers (booleans for identified)") from None
        if not len(value) == len(se) == len(ident):
            raise RecordError(f"{path}: parameter {name}: value, stderr and identified have "
                              f"{len(value)}, {len(se)} and {len(ident)} components")
        out[name] = {"value": value, "stderr": se, "identified": ident}
    return out


def read_record(path) -> dict:
    """A fit's record from REPORT.json (by its content: a JSON object) or a fitted scene file,
    in the one shape of this module's docstring. RecordError for anything else."""
    path = Path(path)
    try:
        head = path.read_bytes().lstrip()[:1]
    except OSError as e:
        raise RecordError(f"{path}: cannot read it ({e.strerror or e})") from None
    if head == b"{":
        return report_record(read_report(path), path)
    meta = read_fit(path)
    if meta is None:
        raise RecordError(f"{path}: has no [fit] table: not a fitted scene file (calib fit "
                          "-o FITTED.toml) nor a REPORT.json")
    return _record(path, "fitted", meta, _entries(path, meta["parameters"].items()))


def report_record(rep: dict, path) -> dict:
    """A report's content (REPORT.json's, or `calib.results.record.report(fit)`) in
    `read_record`'s shape; `path` names it in messages."""
    params = _entries(path, ((p, e) for e in rep["parameters"].values() for p in e["paths"]))
    solver = rep.get("solver", {})
    return _record(path, "report", {**rep, "status": solver.get("status")}, params)


def _record(path, kind: str, meta: dict, params: dict) -> dict:
    return {"path": str(path), "kind": kind, "scene": meta.get("scene"),
            "targets": meta.get("targets", []), "options": meta.get("options"),
            "provenance": meta.get("provenance", {"toolkit": meta.get("toolkit")}),
            "status": meta.get("status"), "parameters": params}
