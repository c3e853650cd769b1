"""The record a fit leaves, from a calib.fit.Fit: REPORT.json's content and the fitted scene
file (FITTED.toml: the input scene with the fitted values in place, so that `calib render
FITTED.toml` shows the fit, and its `[fit]` table). The record's schema, clock, hashes, its
writing and reading are calib.tables.record's (re-exported here).

    report(fit) -> dict                 write_report(path, report(fit))
    nuisance_entry(view, nuisance)      (a held-out view with its nuisance fitted)
    fitted_scene_text(fit, out) -> str  read_fit(path) -> the [fit] table or None
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

import numpy as np

from .. import __version__
from ..tables.numbers import f32_float, toml_text
from ..tables.record import (SCHEMA, SCHEMAS, RecordError, fit_table, now,  # noqa: F401
                             provenance, read_fit, sha256, write_report)
from .errors import summary


def _none_if_nan(xs) -> list:
    return [None if not np.isfinite(x) else float(x) for x in xs]


def parameter_table(fit) -> dict:
    """{group label: {paths, value, stderr, ci_low, ci_high, identified}} per free group."""
    out, d = {}, fit.diagnosis
    for g, s in fit.problem.params.slices():
        out[g.label] = {
            "paths": [str(p) for p in g.paths],
            "value": [f32_float(v) for v in fit.values[s]],
            "stderr": _none_if_nan(d.stderr[s]),
            "ci_low": _none_if_nan(d.ci_low[s]),
            "ci_high": _none_if_nan(d.ci_high[s]),
            "identified": [bool(b) for b in d.identified[s]],
        }
    return out


def nuisance_entry(view: int, n) -> dict:
    """REPORT.json's entry of a held-out view scored with its nuisance fitted (a
    calib.results.nuisance.Nuisance): the view, its fitted and start values by label, the
    one-view solve's outcome, and its image errors."""
    sol = n.solution
    return {"view": view, "values": n.fitted(),
            "start": dict(zip(n.labels, map(float, n.start))), "success": n.success,
            "status": sol.status, "steps": sol.steps,
            **({"failure": n.failure} if n.failure else {}), **n.errors}


def report(fit) -> dict:
    """The REPORT.json content of a calib.fit.Fit."""
    sol, d, problem = fit.solution, fit.diagnosis, fit.problem
    rep = {
        "schema": SCHEMA, "toolkit": __version__, "date": now(),
        "scene": None if fit.scene.path is None else str(fit.scene.path),
        "provenance": provenance(),
        "options": fit.options,
        "targets": [{"path": str(t.source), "sha256": sha256(t.source)}
                    for t in problem.targets if t.source is not None],
        "solver": {"name": sol.solver, "status": sol.status, "success": sol.success,
                   "steps": sol.steps, "loss": problem.loss, "reduced": problem.reduce,
                   "dtype": str(np.dtype(problem.dtype)), "cost_start": sol.start_cost,
                   "cost": sol.cost, "stages": sol.stages},
        "seconds": {"compile": sol.compile_s, "run": sol.run_s},
        "parameters": parameter_table(fit),
        "unidentified": d.unidentified,
        "no_effect": d.no_effect,
        "flat_profile": d.flat,
        "profiles": d.profiles,
        "noise_sigma_255": float(np.sqrt(d.sigma2) * 255),
        "image_errors": summary(d.views),
        "views": [{"view": i, **e} for i, e in zip(problem.view_ids, d.views)],
        "holdout": [{"view": i, **e} for i, e in fit.holdout.items()],
        "notes": list(fit.notes),
        "at_bound": list(d.at_bound),
    }
    if fit.holdout:
        rep["holdout_errors"] = summary(list(fit.holdout.values()))
    if fit.holdout_nuisance:
        rep["holdout_nuisance"] = [nuisance_entry(i, n) for i, n in fit.holdout_nuisance.items()]
        rep["holdout_nuisance_errors"] = summary([n.errors for n in fit.holdout_nuisance.values()])
    if fit.failure:
        rep["solver"]["failure"] = fit.failure
    if fit.outliers is not None:
        o = fit.outliers
        rep["outliers"] = {"pixels": o.pixels, "fraction": o.fraction,
                           "threshold_255": 255 * o.threshold, "excluded": o.excluded}
    return rep


def _table_of(doc: dict, path, first_light: int) -> dict:
    """The raw scene-file table that holds parameter path `path` (calib.problem.ParamPath);
    first_light: the GL index of the scene's first [[lights]] entry. A view's own light value
    goes into the view's `lights` entry for it: the fitted view shows it, and only it."""
    if path.kind == "light":
        return doc["lights"][path.owner - first_light]
    if path.kind == "material":
        table = doc["materials"][path.owner]
        return table.setdefault("back", {}) if path.back else table
    if path.kind == "view":
        return doc["views"][path.owner]
    if path.kind == "view_light":       # the view's own entry for the light (made if missing)
        return _entry(_entry(doc, "views", path.owner[0]), "lights", path.owner[1])
    return doc.setdefault(path.kind, {})


def _entry(table: dict, key: str, k: int) -> dict:
    """`table[key][k]`, the list (of tables) lengthened with empty tables to reach it."""
    entries = table.setdefault(key, [])
    entries += [{} for _ in range(k + 1 - len(entries))]
    return entries[k]


def fitted_scene_text(fit, out_path) -> str:
    """The input scene file with fitted values in place (all components of each fitted leaf,
    as float32), paths re-based for `out_path`, and a [fit] table (provenance, image errors,
    per-parameter uncertainty)."""
    scene_path, out_path = Path(fit.scene.path), Path(out_path)
    doc = tomllib.loads(scene_path.read_text())
    for g in fit.problem.params.groups:
        for p in g.paths:
            leaf = np.asarray(p.get(fit.state))
            _table_of(doc, p, fit.scene.first_light)[p.name] = (f32_float(leaf) if leaf.ndim == 0 else
                                         [f32_float(x) for x in leaf])
    rebase = lambda p: os.path.relpath((scene_path.parent / p).resolve(), out_path.parent.resolve())
    for obj in doc.get("objects", []):
        if obj.get("mesh", "").lower().endswith(".obj"):
            obj["mesh"] = rebase(obj["mesh"])
    for view in doc.get("views", []):
        for k in ("target", "mask"):
            if k in view:
                view[k] = rebase(view[k])
    for i, target in zip(fit.problem.view_ids, fit.problem.targets):   # the targets fitted
        if target.source is not None and doc.get("views"):
            doc["views"][i]["target"] = rebase(Path(target.source).resolve())
    doc["fit"] = fit_table(report(fit), scene_path)
    return toml_text(doc)
