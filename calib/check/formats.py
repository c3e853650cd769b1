"""A comparison (calib.check.compare.Comparison) as a person, a program or a CI server reads it.

    text(c)       the summary line, the warnings, the tolerances, then one line per component
                  sorted by |z|, never truncated
    json_text(c)  {"ok", "summary", "mode", "alpha", "tolerances", "warnings", "rows": [...]}
    junit(c)      JUnit XML: one <testcase> per component, a <failure> per drift, added or
                  removed one; the summary and warnings in <system-out>
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from dataclasses import asdict


def _num(x, fmt: str = "{:.6g}") -> str:
    return "—" if x is None else fmt.format(x)


def _pm(v, se) -> str:
    return "—" if v is None else f"{v:.6g}" + ("" if se is None else f" ± {se:.2g}")


def row_line(r) -> str:
    """One row as `text` prints it (and a JUnit failure says it)."""
    z = "—" if r.z is None else f"{r.z:+.2f}" + ("*" if r.significant else "")
    tol = "—" if r.bound is None else f"{r.bound:.3g}"
    delta = "—" if r.delta is None else f"{r.delta:+.3g}"
    return (f"{r.name:40s} {_pm(r.golden, r.golden_se):>22s} {_pm(r.new, r.new_se):>22s} "
            f"{delta:>10s} {tol:>9s} {z:>8s}  {r.verdict}" + (f"  ({r.note})" if r.note else ""))


def text(c) -> str:
    head = (f"{'component':40s} {'golden ± s.e.':>22s} {'new ± s.e.':>22s} {'Δ':>10s} "
            f"{'tolerance':>9s} {'z':>8s}  verdict")
    lines = [c.summary, f"golden {c.golden}, new {c.new}"]
    lines += [f"warning: {w}" for w in c.warnings]
    lines += [c.tolerances.describe() + "; |Δ| ≤ atol + rtol·|golden|",
              f"z = Δ / √(se_g² + se_n²), * significant after Holm's correction "
              f"(α = {c.alpha:g}); mode {c.mode}", "", head]
    lines += [row_line(r) for r in c.rows]
    return "\n".join(lines) + "\n"


def json_text(c) -> str:
    return json.dumps({"ok": c.ok, "summary": c.summary, "golden": c.golden, "new": c.new,
                       "mode": c.mode, "alpha": c.alpha,
                       "tolerances": c.tolerances.describe(), "warnings": c.warnings,
                       "rows": [asdict(r) for r in c.rows]}, indent=2,
                      allow_nan=False, default=str) + "\n"


def junit(c) -> str:
    failed = [r for r in c.rows if r.verdict != "same"]
    suites = ET.Element("testsuites", name="calib diff", tests=str(len(c.rows)),
                        failures=str(len(failed)))
    suite = ET.SubElement(suites, "testsuite", name=f"calib diff {c.golden} {c.new}",
                          tests=str(len(c.rows)), failures=str(len(failed)), errors="0")
    for r in c.rows:
        case = ET.SubElement(suite, "testcase", classname=r.parameter, name=r.name)
        if r.verdict != "same":
            failure = ET.SubElement(case, "failure", type=r.verdict,
                                    message=f"{r.name} {r.verdict}: golden {_num(r.golden)}, "
                                            f"new {_num(r.new)}, Δ {_num(r.delta)}, "
                                            f"tolerance {_num(r.bound)}, z {_num(r.z, '{:.2f}')}")
            failure.text = row_line(r)
    ET.SubElement(suite, "system-out").text = "\n".join(
        [c.summary] + [f"warning: {w}" for w in c.warnings])
    ET.indent(suites)
    return ET.tostring(suites, encoding="unicode", xml_declaration=True) + "\n"


def emit(c, fmt: str, output=None) -> None:
    """Write comparison `c` as `fmt` ("text", "json", "junit") to file `output` (atomically)
    and the text table to stdout, or, with no output, `fmt` to stdout."""
    import sys

    from ..tables.io import atomic_write

    rendered = {"text": text, "json": json_text, "junit": junit}[fmt](c)
    if output is None:
        sys.stdout.write(rendered)
        return
    atomic_write(output, rendered)
    sys.stdout.write(text(c) + f"wrote {output} ({fmt})\n")
