"""How far a fitted value may move before it counts: per parameter path pattern an absolute
and a relative tolerance, |Δ| ≤ atol + rtol·|golden| (numpy.testing's rule).

A tolerance file is TOML, one pattern per key, the first pattern that matches a parameter path
deciding (`*` matches any run of characters, dots and brackets included):

    "materials.*.shininess" = { rtol = 0.01 }
    "lights[0].*"           = { atol = 5e-3, rtol = 0.001 }
    "*"                     = { atol = 1e-3 }

A path that no pattern of the file matches takes the defaults (DEFAULTS, stated in every
comparison's output).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

from .errors import CheckError, read_toml

KEYS = ("atol", "rtol")


@dataclass(frozen=True)
class Tolerance:
    """One rule: parameter paths matching `pattern` may move by `atol + rtol * |golden|`."""

    pattern: str
    atol: float = 0.0
    rtol: float = 0.0

    def matches(self, path: str) -> bool:
        regex = ".*".join(re.escape(part) for part in self.pattern.split("*"))
        return re.fullmatch(regex, path) is not None

    def bound(self, golden: float) -> float:
        return self.atol + self.rtol * abs(golden)

    def __str__(self) -> str:
        terms = [f"{k} {getattr(self, k):g}" for k in KEYS if getattr(self, k)]
        return f"{self.pattern}: {', '.join(terms) or 'exact'}"


DEFAULTS = (Tolerance("*.shininess", rtol=0.01), Tolerance("*", atol=2e-3))


@dataclass(frozen=True)
class Tolerances:
    """Rules in the order they are tried (the file's, then DEFAULTS); `source` is the file
    they came from, or None for the defaults alone."""

    rules: tuple[Tolerance, ...] = DEFAULTS
    source: str | None = None

    def rule(self, path: str) -> Tolerance:
        return next(r for r in self.rules + DEFAULTS if r.matches(path))

    def unused(self, paths) -> list[str]:
        """The file's patterns that match none of `paths` (each deserves a warning)."""
        own = self.rules if self.source is not None else ()
        return [r.pattern for r in own if not any(r.matches(p) for p in paths)]

    def describe(self) -> str:
        own = "; ".join(map(str, self.rules)) if self.source is not None else ""
        defaults = "; ".join(map(str, DEFAULTS))
        return (f"tolerances from {self.source}: {own}; then the defaults: {defaults}"
                if self.source is not None else f"tolerances (defaults): {defaults}")


def _number(path, pattern: str, key: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
        raise CheckError(f"{path}: [{pattern!r}] {key} = {v!r}: must be a finite number ≥ 0")
    return float(v)


def load_tolerances(path) -> Tolerances:
    """The rules of tolerance file `path`; CheckError (one line naming the file and key) for a
    file that cannot be read, an entry that is not a table of atol/rtol, or a negative one."""
    path = Path(path)
    doc = read_toml(path, "tolerance file")
    rules = []
    for pattern, entry in doc.items():
        if not isinstance(entry, dict) or not entry or set(entry) - set(KEYS):
            raise CheckError(f"{path}: [{pattern!r}] must be a table of {' and/or '.join(KEYS)} "
                             f"(e.g. {{ rtol = 0.01 }}), got {entry!r}")
        rules.append(Tolerance(pattern, **{k: _number(path, pattern, k, v)
                                           for k, v in entry.items()}))
    return Tolerances(tuple(rules), str(path))
