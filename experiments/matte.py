"""Does a fitted Blinn–Phong lobe pay on a rough coat? Each diffuse material folder fitted under
the thesis' rig, as the library's presets are fitted, three ways: **thesis** (the thesis'
constants, one gain on the rig's lights fitted: `rig.attenuation`), **lobe** (ambient,
diffuse, specular and shininess free: the preset as it was) and **matte** (the specular held
at GL's default 0, ambient and diffuse free); in display values (`pbr_`) and, with `--modes
linear`, in linear light (`pbr_linear_`: ambient tied to diffuse, one albedo, in both fits).
Every fit is judged where it was not fitted: on the folder's two held-out views, and under the
held-out rig (experiments/splits.py: the same objects and cameras under a key light and a fill
placed otherwise), by the mean and the highlight (the reference's brightest 5%) ΔE00.

The choice between lobe and matte must not use those tests, or they would be part of the fit.
It is made on the four fitting views alone, by **leave one view out**: each fitting view in
turn held out of a fit on the other three and scored (mean and highlight ΔE00, pixel-weighted
over the four). The held-out views and the held-out rig then check the choice.

A textured reference's brightest 5% are its palest texels where the light is strongest, so a
uniform material, whose fit matches the texture's mean, misses them by the texture's spread
at its top. So for a textured folder the held-out views are also scored on the **lit
highlight**: the pixels of its untextured twin's (`<folder>_plain`, experiments/references.py)
brightest 5% in the same view, where the light, not the texture, makes the surface brightest.

    python experiments/matte.py [--materials masonry concrete wood] [--modes display linear]
                                [--out docs/matte.json]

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
from decomposition import TWIN, lit_highlight  # noqa: E402
import splits  # noqa: E402
from calib import DEFAULT_FREE, fit  # noqa: E402
from calib.results.errors import summary  # noqa: E402
from calib.results.record import now  # noqa: E402

VARIANTS = {"thesis": ["rig.attenuation"], "lobe": list(DEFAULT_FREE),
            "matte": ["materials.*.ambient", "materials.*.diffuse"]}
KEYS = ("delta_e_mean", "delta_e_highlight")


def cross_validated(name: str, variant: str, mode: str, tie: list) -> dict:
    """Leave one view out over folder `name`'s fitting views: each fitted on the other three
    as `variant` and `mode` fit, and scored where it was left out (summary over the four)."""
    edit = lib.matte if variant == "matte" else None
    fitting = [i for i, v in enumerate(lib.mode_scene(splits.REFS / name, mode).views)
               if not v.holdout]
    scores = []
    for out in fitting:
        def leave(doc, out=out):
            if edit:
                edit(doc)
            doc["views"][out]["holdout"] = True
        scene = lib.mode_scene(splits.REFS / name, mode, edit=leave)
        scores.append(fit(scene, VARIANTS[variant], tie,
                          start=variant != "thesis").holdout[out])
    return {k: summary(scores)[k] for k in KEYS}


def row(name: str, variant: str, mode: str) -> dict:
    """Folder `name` fitted as `variant` (VARIANTS) under the thesis' rig as `mode` draws
    (display or linear: one albedo), and its held-out errors: the folder's held-out views
    (and, for a textured folder, their lit highlight) and the held-out rig."""
    edit = lib.matte if variant == "matte" else None
    scene = lib.mode_scene(splits.REFS / name, mode, edit=edit)
    tie = [lib.ALBEDO] if mode == "linear" and variant != "thesis" else []
    t0 = time.perf_counter()
    result = fit(scene, VARIANTS[variant], tie, start=variant != "thesis")
    views = {k: summary(list(result.holdout.values()))[k] for k in KEYS}
    twin = splits.REFS / (name + TWIN)
    if twin.is_dir():
        views["delta_e_lit_highlight"] = lit_highlight(scene, result.state, twin)
    rig = splits.rig_errors(name, result.state.lighting.materials, mode)
    seconds = time.perf_counter() - t0
    return {"folder": name, "mode": mode, "variant": variant, "tie": tie,
            "status": result.solution.status, "seconds": round(seconds, 1),
            "left_out": cross_validated(name, variant, mode, tie) if variant != "thesis"
            else None, "views": views, "heldout_rig": {k: rig[k] for k in KEYS}}


def markdown(rows: list) -> str:
    both = lambda e: f"{e['delta_e_mean']:.2f} / {e['delta_e_highlight']:.2f}"
    lit = lambda e: f"{e['delta_e_lit_highlight']:.2f}" if "delta_e_lit_highlight" in e else "—"
    lines = ["| material | mode | fit | left out, of the fitting views: mean / highlight | "
             "held-out views: mean / highlight | lit highlight | held-out rig: mean / "
             "highlight |", "|---|---|---|---:|---:|---:|---:|"]
    lines += [f"| {r['folder']} | {r['mode']} | {r['variant']} | "
              f"{both(r['left_out']) if r.get('left_out') else '—'} | {both(r['views'])} | "
              f"{lit(r['views'])} | {both(r['heldout_rig'])} |" for r in rows]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--materials", nargs="+", default=list(lib.ALBEDO_TIED))
    ap.add_argument("--modes", nargs="+", default=["display"], choices=["display", "linear"])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "matte.json")
    ap.add_argument("--tables", type=Path, help="print the table of a JSON this script wrote")
    a = ap.parse_args(argv)
    if a.tables:
        print(markdown(json.loads(a.tables.read_text())["rows"]))
        return 0
    t0 = time.perf_counter()
    rows = []
    for mode in a.modes:
        for name in a.materials:
            for variant in VARIANTS:
                rows.append(row(name, variant, mode))
                r = rows[-1]
                print(f"  {name:9s} {mode:7s} {variant:6s} {r['status']}: left out "
                      f"{r['left_out']}, views {r['views']}, held-out rig {r['heldout_rig']}",
                      flush=True)
    command = "python experiments/matte.py" + (f" --modes {' '.join(a.modes)}"
                                               if a.modes != ["display"] else "")
    a.out.write_text(json.dumps({"command": command, "date": now(),
                                 "seconds": time.perf_counter() - t0, "rows": rows},
                                indent=1) + "\n")
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
