"""Regenerate the golden table of fitted values (tests/golden/thesis_example.json).

    python experiments/update_golden.py

Runs the README's main job (`calib fit examples/thesis/fit.toml`) and stores its fitted
values. tests/test_golden.py fails when a change moves any of them beyond its tolerance:
run this only when a change of fitted values is intended, and say why in the commit.
"""

import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "golden" / "thesis_example.json"


def fitted_values(workdir: Path) -> dict:
    report = workdir / "report.json"
    subprocess.run([sys.executable, "-m", "calib.cli", "fit", str(ROOT / "examples/thesis/fit.toml"),
                    "-o", str(workdir / "fitted.toml"), "--report", str(report), "--quiet"],
                   check=True)
    rep = json.loads(report.read_text())
    return {label: {"value": e["value"], "stderr": e["stderr"]} for label, e in rep["parameters"].items()}


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as d:
        values = fitted_values(Path(d))
    GOLDEN.parent.mkdir(parents=True, exist_ok=True)
    GOLDEN.write_text(json.dumps({"command": "calib fit examples/thesis/fit.toml",
                                  "values": values}, indent=1) + "\n")
    print(f"wrote {GOLDEN} ({len(values)} parameters)")
