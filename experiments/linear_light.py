"""Display-space against linear-light GL on the reference folders, side by side.

    python experiments/linear_light.py [FOLDER ...]      (default: masonry aluminum_brushed steel)

Each folder of examples/references is fitted twice as `calib fit` fits it (every material's
ambient, diffuse, specular and shininess free, the thesis' rig and tessellation), once as the
thesis' renderer draws (fixed-function lighting in display values) and once with
`[render] framebuffer_srgb = true` (lighting in linear light, sRGB-encoded as it is written).
Printed per fit: mean and highlight ΔE00 (calib.results.errors: the target's brightest 5%) on
the fitted and on the held-out views, the held-out 95th percentile, the fraction of the held-out
targets' channels that are saturated (a clipped highlight matches a clipped frame for free, so
read the highlight figure beside it), and the wall time.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from calib import DEFAULT_FREE, fit  # noqa: E402
from calib.results.errors import summary  # noqa: E402
from model import load_scene  # noqa: E402


def compare(folder: str) -> list[dict]:
    """Both fits of one reference folder: their errors and times."""
    base = load_scene(ROOT / "examples" / "references" / folder / "scene.toml")
    rows = []
    for srgb in (False, True):
        t0 = time.perf_counter()
        result = fit(dataclasses.replace(base, framebuffer_srgb=srgb), DEFAULT_FREE)
        rows.append({"folder": folder, "framebuffer_srgb": srgb,
                     "status": result.solution.status,
                     "fitted": summary(result.diagnosis.views),
                     "held_out": summary(list(result.holdout.values())),
                     "seconds": time.perf_counter() - t0})
    return rows


def line(r: dict) -> str:
    f, h = r["fitted"], r["held_out"]
    mode = "linear light " if r["framebuffer_srgb"] else "display space"
    return (f"{r['folder']:18s} {mode} {r['status']:10s} fitted ΔE00 {f['delta_e_mean']:5.2f} "
            f"(highlight {f['delta_e_highlight']:5.2f})  held out {h['delta_e_mean']:5.2f} "
            f"(p95 {h['delta_e_p95']:5.2f}, highlight {h['delta_e_highlight']:5.2f}, saturated "
            f"{h['saturated_target']:.1%})  {r['seconds']:.0f} s")


if __name__ == "__main__":
    for name in sys.argv[1:] or ["masonry", "aluminum_brushed", "steel"]:
        for row in compare(name):
            print(line(row), flush=True)
