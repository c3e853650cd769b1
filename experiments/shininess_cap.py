"""What GL_SHININESS's cap of 128 costs polished aluminum (GGX α = 0.05: Walter's n = 2/α² − 2
≈ 800): the preset's fit per fragment, once with the cap and once with the bound lifted to
--lift, a counterfactual OpenGL cannot draw (glMaterial refuses a shininess past 128), as the
ceiling a Blinn–Phong lobe reaches. The rig's specular is fitted too (the one cap besides the
exponent's: see FREE_RIG). Judged on the folder's held-out views at its camera exposure, mean
and highlight ΔE00.

    python experiments/shininess_cap.py [--folder aluminum_polished] [--lift 2048]
                                        [--modes display linear] [--out docs/shininess_cap.json]

The lift replaces the material shininess field's range in model.fields for this process only
(the fit's bound and the scene check read it there); nothing else changes.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "experiments"))

import preset_library as lib  # noqa: E402
from calib import DEFAULT_FREE, fit  # noqa: E402
from calib.results.errors import summary  # noqa: E402
from calib.results.record import now  # noqa: E402
from model import fields  # noqa: E402

KEYS = ("delta_e_mean", "delta_e_p95", "delta_e_highlight")
# the rig's specular too: under the thesis' 0.3 the material's specular ends at its bound of 1
# and the highlight cannot get bright enough for a sharper lobe to pay (the shininess then
# settles near 64 whatever its cap)
FREE_RIG = ["rig.specular"]


def lift(hi: float) -> None:
    """The material shininess field with its range [0, hi] (GL's is [0, 128])."""
    table = list(fields.FIELDS["material"])
    k = [f.name for f in table].index("shininess")
    table[k] = dataclasses.replace(table[k], hi=hi, bound=("log1p", 0.0, hi))
    fields.FIELDS["material"] = tuple(table)


def one(folder: str, mode: str) -> dict:
    scene = lib.mode_scene(lib.REFS / folder, mode, {"shade_model": "phong"})
    t0 = time.perf_counter()
    r = fit(scene, list(DEFAULT_FREE) + FREE_RIG, lib.ties(folder, mode))
    m = r.state.lighting.materials[next(iter(scene.lighting.materials))]
    held = summary(list(r.holdout.values()))
    return {"status": r.solution.status, "steps": r.solution.steps,
            "seconds": time.perf_counter() - t0, "shininess": float(m.shininess),
            "specular": [float(x) for x in m.specular[:3]],
            "rig_specular": [float(x) for x in r.state.rig.specular[:3]],
            "holdout": {k: held[k] for k in KEYS}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--folder", default="aluminum_polished")
    ap.add_argument("--lift", type=float, default=2048.0)
    ap.add_argument("--modes", nargs="+", default=["display", "linear"])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "shininess_cap.json")
    a = ap.parse_args()
    rows = []
    for mode in a.modes:
        rows.append({"mode": mode, "cap": 128.0, **one(a.folder, mode)})
    lift(a.lift)
    for mode in a.modes:
        rows.append({"mode": mode, "cap": a.lift, **one(a.folder, mode)})
    for r in rows:
        h = r["holdout"]
        print(f"{a.folder} {r['mode']:8s} per fragment, shininess ≤ {r['cap']:g}: "
              f"{r['status']}, shininess {r['shininess']:.0f}, held out ΔE00 "
              f"{h['delta_e_mean']:.2f} (highlight {h['delta_e_highlight']:.2f})")
    a.out.write_text(json.dumps({"command": "python experiments/shininess_cap.py",
                                 "date": now(), "folder": a.folder, "rows": rows},
                                indent=1) + "\n")


if __name__ == "__main__":
    main()
