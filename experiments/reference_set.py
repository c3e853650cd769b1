"""The whole reference set and its study in one process, timed: every preset of the library
fitted (experiments/preset_library.py, once, from an empty compilation cache) and the error
taken apart per material and cause (experiments/decomposition.py, its 69 fits), the second
running on the programs the first compiled.

    python experiments/reference_set.py [--out docs/reference_set.json]

Both write what they write when run alone (the presets and their C headers, the
decomposition's figures); their JSON records go to a temporary folder, so the committed
docs/preset_library.json (with its warm pass) and docs/decomposition.json stay as they are.
--out records each part's seconds and the total, with the machine's load.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "experiments"))

import decomposition  # noqa: E402
import preset_library  # noqa: E402
from calib.results.record import now  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "reference_set.json")
    a = ap.parse_args(argv)
    load0, t0 = os.getloadavg(), time.perf_counter()
    parts = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, run in (("preset_library", lambda: preset_library.main(
                              ["--cold-only", "--out", f"{tmp}/library.json"])),
                          ("decomposition", lambda: decomposition.main(
                              ["--out", f"{tmp}/decomposition.json"]))):
            t = time.perf_counter()
            if run() != 0:
                print(f"{name} failed", file=sys.stderr)
                return 1
            parts[name] = time.perf_counter() - t
        rows = json.loads(Path(f"{tmp}/decomposition.json").read_text())["results"]
        fits = {"preset_library": len(json.loads(Path(f"{tmp}/library.json").read_text())[
            "folders"]), "decomposition": sum(r["config"] != decomposition.TWIN_RENDER
                                              for r in rows)}
    total = time.perf_counter() - t0
    a.out.write_text(json.dumps({
        "command": "python experiments/reference_set.py", "date": now(), "seconds": parts,
        "total_s": total, "fits": fits, "loadavg_start": load0,
        "loadavg_end": os.getloadavg()}, indent=1) + "\n")
    print(" + ".join(f"{k} {v:.0f} s ({fits[k]} fits)" for k, v in parts.items())
          + f" = {total:.0f} s; wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
