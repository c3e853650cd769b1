"""What differs between the records of two fits besides their values: the scene, the fit's
options, the software that ran it (toolkit, jax, jaxlib, backend, OpenGL strings) and the
target images (by sha256). Each difference is a warning line, never a failure: a fit that
moved says so through its values."""

from __future__ import annotations

from pathlib import Path

OPTIONS = ("free", "tie", "loss", "solver", "full", "dtype", "prior", "max_steps", "nuisance")


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in (d or {}).items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _targets(record: dict) -> dict:
    """{file name: sha256} of a record's targets (names, since a golden moves with its repo)."""
    return {Path(t.get("path", "?")).name: t.get("sha256") for t in record.get("targets") or []}


def differences(golden: dict, new: dict) -> list[str]:
    """Warning lines for records `golden` and `new` (calib.tables.record.read_record's shape)."""
    out = []
    if golden.get("scene") and new.get("scene") and \
            Path(golden["scene"]).name != Path(new["scene"]).name:
        out.append(f"a different scene: {golden['scene']} (golden) vs {new['scene']} (new)")
    go, no = golden.get("options") or {}, new.get("options") or {}
    for key in OPTIONS:
        if key in go and key in no and go[key] != no[key]:
            out.append(f"a different fit: {key} = {go[key]!r} (golden) vs {no[key]!r} (new)")
    gp, np_ = _flat(golden.get("provenance")), _flat(new.get("provenance"))
    for key in sorted(set(gp) | set(np_)):
        if gp.get(key) != np_.get(key):
            out.append(f"provenance: {key} {gp.get(key, 'not recorded')} (golden) vs "
                       f"{np_.get(key, 'not recorded')} (new)")
    gt, nt = _targets(golden), _targets(new)
    for name in sorted(set(gt) | set(nt)):
        if name not in nt or name not in gt:
            out.append(f"target {name}: only in the {'golden' if name in gt else 'new'} fit")
        elif gt[name] != nt[name]:
            out.append(f"target {name} changed: sha256 {str(gt[name])[:12]}… (golden) vs "
                       f"{str(nt[name])[:12]}… (new)")
    return out
