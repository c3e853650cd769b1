"""What a fit writes: the fitted scene file (renderable, with a [fit] table) and REPORT.json."""

from __future__ import annotations

import datetime
import hashlib
import json
import os
import tomllib
from pathlib import Path

import numpy as np
import tomli_w

from . import __version__
from .diagnose import summary
from .io import atomic_write
from .params import field_of, leaf_getter
from .presets import f32_float

SCHEMA = 1


def _sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _none_if_nan(xs) -> list:
    return [None if not np.isfinite(x) else float(x) for x in xs]


def parameter_table(result, diagnosis) -> dict:
    """{group label: {paths, value, stderr, ci_low, ci_high, identified}} per free group."""
    out, start = {}, 0
    for g in result.problem.params.groups:
        s = slice(start, start + g.size)
        start += g.size
        out[g.label] = {
            "paths": list(g.paths),
            "value": [f32_float(v) for v in result.values[s]],
            "stderr": _none_if_nan(diagnosis.stderr[s]),
            "ci_low": _none_if_nan(diagnosis.ci_low[s]),
            "ci_high": _none_if_nan(diagnosis.ci_high[s]),
            "identified": [bool(b) for b in diagnosis.identified[s]],
        }
    return out


def report(result, diagnosis, scene_path=None, targets=()) -> dict:
    """The REPORT.json content."""
    return {
        "schema": SCHEMA, "toolkit": __version__,
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "scene": None if scene_path is None else str(scene_path),
        "targets": [{"path": str(t), "sha256": _sha256(t)} for t in targets],
        "solver": {"name": result.solver, "status": result.status, "success": result.success,
                   "steps": result.steps, "loss": result.problem.loss,
                   "reduced": result.problem.reduce, "dtype": str(np.dtype(result.problem.dtype)),
                   "cost_start": result.start_cost, "cost": result.cost},
        "seconds": {"compile": result.compile_s, "run": result.run_s},
        "parameters": parameter_table(result, diagnosis),
        "unidentified": diagnosis.unidentified,
        "no_effect": diagnosis.no_effect,
        "noise_sigma_255": float(np.sqrt(diagnosis.sigma2) * 255),
        "image_errors": summary(diagnosis.views),
        "views": diagnosis.views,
    }


def write_report(path, rep: dict) -> None:
    atomic_write(path, json.dumps(rep, indent=2) + "\n")


def _set(doc: dict, path: str, leaf, first_light: int) -> None:
    """Put the fitted leaf (all its components, float32) into the raw scene-file dict."""
    field = field_of(path)
    if path.startswith("lights["):
        table = doc["lights"][int(path[7:path.index("]")]) - first_light]
    elif path.startswith("materials."):
        parts = path.split(".")
        table = doc["materials"][parts[1]]
        if parts[2] == "back":
            table = table["back"]
    elif path.startswith("rig."):
        table = doc["rig"]
    else:
        table = doc.setdefault("light_model", {})
    leaf = np.asarray(leaf)
    table[field] = f32_float(leaf) if leaf.ndim == 0 else [f32_float(x) for x in leaf]


def fitted_scene_text(scene_path, out_path, result, rep: dict) -> str:
    """The input scene file with fitted values in place, paths re-based for `out_path`, and a
    [fit] table (provenance, image errors, per-parameter uncertainty)."""
    scene_path, out_path = Path(scene_path), Path(out_path)
    doc = tomllib.loads(scene_path.read_text())
    first = result.problem.params.base.first_light
    fitted = result.state
    for entry in rep["parameters"].values():
        for p in entry["paths"]:
            _set(doc, p, leaf_getter(p, first)(fitted), first)
    rebase = lambda p: os.path.relpath((scene_path.parent / p).resolve(), out_path.parent.resolve())
    for obj in doc.get("objects", []):
        if obj.get("mesh", "").lower().endswith(".obj"):
            obj["mesh"] = rebase(obj["mesh"])
    for view in doc.get("views", []):
        for k in ("target", "mask"):
            if k in view:
                view[k] = rebase(view[k])
    fit = {k: rep[k] for k in ("toolkit", "date", "scene")} | {"schema": SCHEMA}
    fit["scene"] = str(scene_path)
    fit["targets"] = rep["targets"]
    fit["status"] = rep["solver"]["status"]
    fit["steps"] = rep["solver"]["steps"]
    fit["loss"] = rep["solver"]["loss"]
    fit["image_errors"] = rep["image_errors"]
    nan = lambda v: [float("nan") if x is None else x for x in v]
    fit["parameters"] = {p: {"value": e["value"], "stderr": nan(e["stderr"]),
                             "ci_low": nan(e["ci_low"]), "ci_high": nan(e["ci_high"]),
                             "identified": e["identified"]}
                         for e in rep["parameters"].values() for p in e["paths"]}
    doc["fit"] = fit
    return tomli_w.dumps(doc)
