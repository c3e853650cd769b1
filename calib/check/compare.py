"""The diff of two fits: every parameter component of a golden fit against a new one.

    result = compare("golden.toml", "new.report.json", tolerances=None, alpha=0.05, mode="both")
    result.ok, result.rows, result.summary, result.text(), result.json(), result.junit()

Per component: Δ = new − golden; within tolerance when |Δ| ≤ atol + rtol·|golden|
(calib.check.tolerances); z = Δ / √(se_g² + se_n²), its two-sided p-value, and whether it is
significant after Holm's step-down correction for the number of components tested (family-wise
error ≤ alpha). A component drifts, by `mode`:

    both       beyond tolerance and significant (the default: a change that is both real and
               large enough to matter)
    tolerance  beyond tolerance
    stats      significant

A component with no standard error, or not identified on either side, has no z: it is compared
by tolerance alone, and its row says so. A parameter on one side only is "removed" or "added"
and fails the comparison too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from ..tables.record import read_record
from .errors import CheckError
from .provenance import differences
from .tolerances import Tolerances, load_tolerances

MODES = ("both", "tolerance", "stats")


@dataclass(frozen=True)
class Row:
    """One parameter component: `name` ("materials.steel.diffuse[g]"), `parameter` (its path),
    golden and new value and s.e. (None where absent), `delta`, the tolerance `bound`, `z` and
    `p` (None: compared by tolerance alone, `note` says why), `significant` (Holm), `verdict`
    "same" | "drift" | "added" | "removed"."""

    name: str
    parameter: str
    golden: float | None
    golden_se: float | None
    new: float | None
    new_se: float | None
    delta: float | None
    bound: float | None
    z: float | None = None
    p: float | None = None
    significant: bool = False
    verdict: str = "same"
    note: str = ""

    @property
    def beyond(self) -> bool:
        return self.delta is not None and abs(self.delta) > self.bound


@dataclass
class Comparison:
    """The outcome of `compare`: `rows` sorted by |z| (components without z after, by |Δ| over
    tolerance; added and removed ones last), `warnings` (provenance, scene, options, unused
    tolerance patterns), and the settings it ran with."""

    golden: str
    new: str
    rows: list
    alpha: float
    mode: str
    tolerances: Tolerances
    warnings: list = field(default_factory=list)

    def count(self, verdict: str) -> int:
        return sum(r.verdict == verdict for r in self.rows)

    @property
    def ok(self) -> bool:
        return all(r.verdict == "same" for r in self.rows)

    @property
    def summary(self) -> str:
        compared = sum(r.verdict in ("same", "drift") for r in self.rows)
        how = {"both": f"beyond tolerance and significant, Holm α = {self.alpha:g}",
               "stats": f"Holm α = {self.alpha:g}", "tolerance": "beyond tolerance"}[self.mode]
        line = f"{self.count('drift')} of {compared} components drifted ({how})"
        extra = [f"{self.count(v)} {v}" for v in ("removed", "added") if self.count(v)]
        return "; ".join([line] + extra)

    def text(self) -> str:
        from .formats import text

        return text(self)

    def json(self) -> str:
        from .formats import json_text

        return json_text(self)

    def junit(self) -> str:
        from .formats import junit

        return junit(self)

    def __str__(self) -> str:
        return self.text()


def _components(path: str, n: int) -> list[str]:
    from ..problem.paths import ParamPath

    if n == 1:
        return [path]
    try:
        letters = ParamPath.parse(path).field.component_names()
    except Exception:  # noqa: BLE001  (a path of another version: number the components)
        letters = [str(i) for i in range(n)]
    return [f"{path}[{letters[i] if i < len(letters) else i}]" for i in range(n)]


def _holm(pvalues: list[float], alpha: float) -> list[bool]:
    """Holm's step-down: sorted p_(1) ≤ .. ≤ p_(m), reject while p_(k) ≤ alpha / (m − k + 1)."""
    m, out = len(pvalues), [False] * len(pvalues)
    for k, i in enumerate(sorted(range(m), key=pvalues.__getitem__)):
        if pvalues[i] > alpha / (m - k):
            break
        out[i] = True
    return out


def _pair_rows(path: str, g: dict, n: dict, tolerances: Tolerances) -> list[dict]:
    """Unjudged rows (as dicts) of a parameter both sides have (components only one side has,
    if their counts differ, removed or added)."""
    rule, rows, size = tolerances.rule(path), [], min(len(g["value"]), len(n["value"]))
    rows += _one_side(path, g, "removed", size) + _one_side(path, n, "added", size)
    for i, name in enumerate(_components(path, size)):
        gv, nv, gs, ns = g["value"][i], n["value"][i], g["stderr"][i], n["stderr"][i]
        row = dict(name=name, parameter=path, golden=gv, golden_se=gs, new=nv, new_se=ns,
                   delta=nv - gv, bound=rule.bound(gv))
        if not (g["identified"][i] and n["identified"][i]):
            side = " and ".join(s for s, e in (("golden", g), ("new", n)) if not e["identified"][i])
            row["note"] = f"tolerance only: not identified ({side})"
        elif gs is None or ns is None or math.hypot(gs, ns) == 0:
            side = " and ".join(s for s, e in (("golden", gs), ("new", ns)) if not e)
            row["note"] = f"tolerance only: no s.e. ({side})"
        else:
            row["z"] = row["delta"] / math.hypot(gs, ns)
            row["p"] = math.erfc(abs(row["z"]) / math.sqrt(2))
        rows.append(row)
    return rows


def _one_side(path: str, e: dict, verdict: str, first: int = 0) -> list[dict]:
    """Rows of components `first`.. of parameter entry `e` that only one side has."""
    key, se = ("golden", "golden_se") if verdict == "removed" else ("new", "new_se")
    rows = []
    for i, name in enumerate(_components(path, len(e["value"]))):
        if i >= first:
            row = dict(name=name, parameter=path, golden=None, golden_se=None, new=None,
                       new_se=None, delta=None, bound=None, verdict=verdict)
            rows.append({**row, key: e["value"][i], se: e["stderr"][i]})
    return rows


def _order(r: Row) -> tuple:
    """Drifted and same rows first, by |z|, then those without z by |Δ| over tolerance;
    removed and added ones last."""
    if r.z is not None:
        score = abs(r.z)
    elif r.delta is None:
        score = 0.0
    else:
        score = abs(r.delta) / r.bound if r.bound else (math.inf if r.delta else 0.0)
    return (r.verdict in ("removed", "added"), r.z is None, -score, r.name)


def _judge(rows: list[dict], alpha: float, mode: str) -> list[Row]:
    tested = [r for r in rows if r.get("p") is not None]
    for r, sig in zip(tested, _holm([r["p"] for r in tested], alpha)):
        r["significant"] = sig
    out = []
    for r in rows:
        row = Row(**r)
        if row.verdict == "same":
            stats = row.significant if row.z is not None else row.beyond
            drift = {"both": row.beyond and stats, "tolerance": row.beyond, "stats": stats}[mode]
            row = Row(**{**r, "verdict": "drift" if drift else "same"})
        out.append(row)
    return sorted(out, key=_order)


def _check_settings(alpha: float, mode: str) -> None:
    if isinstance(alpha, bool) or not isinstance(alpha, (int, float)) or not 0 < alpha < 1:
        raise CheckError(f"--alpha {alpha!r}: the significance level must lie in (0, 1), "
                         "e.g. 0.05")
    if mode not in MODES:
        raise CheckError(f"--mode {mode!r}: valid modes: {', '.join(MODES)}")


def compare(golden, new, tolerances=None, alpha: float = 0.05, mode: str = "both") -> Comparison:
    """Compare fit `new` with fit `golden`. Each is a path (FITTED.toml or REPORT.json) or a
    record dict (calib.tables.record.read_record's shape, e.g. `record_of(fit)`);
    `tolerances`: a tolerance file path, a Tolerances, or None for the defaults."""
    _check_settings(alpha, mode)
    if tolerances is None:
        tolerances = Tolerances()
    elif not isinstance(tolerances, Tolerances):
        tolerances = load_tolerances(tolerances)
    g = golden if isinstance(golden, dict) else read_record(Path(golden))
    n = new if isinstance(new, dict) else read_record(Path(new))
    gp, np_ = g["parameters"], n["parameters"]
    rows = []
    for path in gp:
        rows += (_pair_rows(path, gp[path], np_[path], tolerances) if path in np_
                 else _one_side(path, gp[path], "removed"))
    for path in np_:
        if path not in gp:
            rows += _one_side(path, np_[path], "added")
    warnings = differences(g, n)
    warnings += [f"tolerance pattern {p!r} ({tolerances.source}) matches no parameter"
                 for p in tolerances.unused(list(gp) + list(np_))]
    return Comparison(g["path"], n["path"], _judge(rows, alpha, mode), alpha, mode, tolerances,
                      warnings)
