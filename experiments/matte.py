"""Does a fitted Blinn–Phong lobe pay on a rough coat? Each diffuse material folder fitted
twice under the thesis' rig, in display values, as the library's `pbr_` preset is fitted:
**lobe** (ambient, diffuse, specular and shininess free: the preset) and **matte** (the
specular held at GL's default 0, ambient and diffuse free). Both are judged where neither was
fitted: on the folder's two held-out views, and under the held-out rig (experiments/splits.py:
the same objects and cameras under a key light and a fill placed otherwise), by the mean and
the highlight (the reference's brightest 5%) ΔE00.

    python experiments/matte.py [--materials masonry concrete wood] [--out docs/matte.json]

The held-out rig's references are experiments/splits.py's (examples/references/heldout_rig/).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "experiments"))

import preset_library as lib  # noqa: E402
import splits  # noqa: E402
from calib import DEFAULT_FREE, fit  # noqa: E402
from calib.results.errors import summary  # noqa: E402
from calib.results.record import now  # noqa: E402

VARIANTS = {"lobe": DEFAULT_FREE, "matte": ("materials.*.ambient", "materials.*.diffuse")}
KEYS = ("delta_e_mean", "delta_e_highlight")


def row(name: str, variant: str) -> dict:
    """Folder `name` fitted as `variant` (VARIANTS) under the thesis' rig, display values,
    and its held-out errors: the folder's held-out views and the held-out rig."""
    scene = lib.mode_scene(splits.REFS / name, "display",
                           edit=lib.matte if variant == "matte" else None)
    t0 = time.perf_counter()
    result = fit(scene, VARIANTS[variant])
    views = summary(list(result.holdout.values()))
    rig = splits.rig_errors(name, result.state.lighting.materials, "display")
    return {"folder": name, "variant": variant, "status": result.solution.status,
            "seconds": round(time.perf_counter() - t0, 1),
            "views": {k: views[k] for k in KEYS}, "heldout_rig": {k: rig[k] for k in KEYS}}


def markdown(rows: list) -> str:
    both = lambda e: f"{e['delta_e_mean']:.2f} / {e['delta_e_highlight']:.2f}"
    lines = ["| material | fit | held-out views: mean / highlight | held-out rig: mean / "
             "highlight |", "|---|---|---:|---:|"]
    lines += [f"| {r['folder']} | {r['variant']} | {both(r['views'])} | "
              f"{both(r['heldout_rig'])} |" for r in rows]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--materials", nargs="+", default=list(lib.ALBEDO_TIED))
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "matte.json")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    rows = []
    for name in a.materials:
        for variant in VARIANTS:
            rows.append(row(name, variant))
            r = rows[-1]
            print(f"  {name:9s} {variant:6s} {r['status']}: views {r['views']}, held-out rig "
                  f"{r['heldout_rig']}", flush=True)
    a.out.write_text(json.dumps({"command": "python experiments/matte.py", "date": now(),
                                 "seconds": time.perf_counter() - t0, "rows": rows},
                                indent=1) + "\n")
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
