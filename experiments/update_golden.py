"""Regenerate the golden fit of the README's main job (tests/golden/thesis_example.report.json).

    python experiments/update_golden.py

The same as `calib check examples/thesis/fit.toml --against tests/golden/thesis_example.report.json
--update` run from the repository root: a re-fit with the options the golden records, written
over it. tests/test_golden.py fails when a change moves a fitted value beyond the tolerances of
tests/golden/thesis_example.tolerances.toml: run this only when a change of fitted values is
intended, and say why in the commit.
"""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = Path("tests/golden/thesis_example.report.json")

if __name__ == "__main__":
    sys.exit(subprocess.run([sys.executable, "-m", "calib.cli", "check", "examples/thesis/fit.toml",
                             "--against", str(GOLDEN), "--update"], cwd=ROOT,
                            env={**os.environ, "SOURCE_DATE_EPOCH": os.environ.get(
                                "SOURCE_DATE_EPOCH", "0")}).returncode)
