"""The metals whose roughness GL_SHININESS can represent (GGX α ≥ 0.13 by Walter's
n = 2/α² − 2 ≤ 128: brushed aluminum, α = 0.25, and steel, α = 0.2) in modes the thesis'
renderer can run as fixed-function GL: Gouraud in display values or in linear light
(`framebuffer_srgb`, --modes), on the thesis rig or the mode's fitted one (`[rig] preset =
"pbr_fitted"`, or "pbr_linear_fitted" in linear light; its material start
`<rig>_<material>`), on
the coarse mesh or subdivided (`subdivide = k` on every object: more vertices in the
highlight), fitted in RGB or in CIELAB (`--loss lab`: the fit minimizes ΔE00's own terms, the
measure it is judged by). Every fit runs through `calib fit`'s sweep and is judged on the
folder's two held-out views at its camera exposure: mean and highlight ΔE00 (the reference's
brightest 5% of counted pixels).

    python experiments/metal_modes.py [--folders aluminum_brushed steel] [--subdivide 1 4]
                                      [--losses rgb lab] [--modes display linear]
                                      [--out docs/metal_modes.json]
    python experiments/metal_modes.py --tables docs/metal_modes.json
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "experiments"))

import preset_library as lib  # noqa: E402
from calib.results.record import now  # noqa: E402

RIGS = {"display": ("thesis", "pbr_fitted"), "linear": ("thesis", "pbr_linear_fitted")}


def edit(rig: str, subdivide: int):
    """The document change of a configuration: the rig preset (its materials' start with it)
    and every object subdivided `subdivide` times."""
    def change(doc: dict) -> None:
        doc["rig"]["preset"] = rig
        if rig != "thesis":
            for name, m in doc["materials"].items():
                m["preset"] = f"{rig}_{name}"
        if subdivide > 1:
            for o in doc["objects"]:
                o["subdivide"] = subdivide
    return change


def run(folders, subdivisions, losses, modes, work: Path) -> list[dict]:
    rows = []
    for mode, rig, k, loss in ((m, r, k, l) for m in modes for r in RIGS[m]
                               for k in subdivisions for l in losses):
        t0 = time.perf_counter()
        outdir, seconds = lib.sweep(folders, mode, work, ["--loss", loss],
                                    prefix=f"{mode}-{rig}-{k}-{loss}", edit=edit(rig, k))
        for name in folders:
            r = lib.fitted_result(name, mode, outdir, seconds[name])
            rows.append({"folder": name, "mode": mode, "rig": rig, "subdivide": k,
                         "loss": loss,
                         **{key: r[key] for key in ("status", "steps", "wall_s",
                                                    "fit_errors", "holdout_errors")},
                         "values": r["values"]})
            h = r["holdout_errors"]
            print(f"  {name:17s} {mode:7s} rig {rig:17s} subdivide {k} loss {loss}: "
                  f"{r['status']}, held out {h['delta_e_mean']:.2f} (highlight "
                  f"{h['delta_e_highlight']:.2f}), {r['wall_s']:.0f} s", flush=True)
        print(f"  ({time.perf_counter() - t0:.0f} s)", flush=True)
    return rows


def markdown(res: dict) -> str:
    """Per folder and configuration: status and held-out mean / highlight ΔE00 (a row without
    a mode is one from before linear light was a mode: display)."""
    out = ["| material | mode | rig | subdivide | loss | status | held-out mean | highlight |",
           "|---|---|---|---:|---|---|---:|---:|"]
    mode = lambda r: r.get("mode", "display")
    for r in sorted(res["rows"], key=lambda r: (r["folder"], list(RIGS).index(mode(r)),
                                                RIGS[mode(r)].index(r["rig"]),
                                                r["subdivide"], r["loss"])):
        h = r["holdout_errors"]
        out.append(f"| {r['folder']} | {mode(r)} | {r['rig']} | {r['subdivide']} | {r['loss']} "
                   f"| {r['status']} | {h['delta_e_mean']:.2f} | {h['delta_e_highlight']:.2f} |")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--folders", nargs="+", default=["aluminum_brushed", "steel"])
    ap.add_argument("--subdivide", nargs="+", type=int, default=[1, 4])
    ap.add_argument("--losses", nargs="+", choices=["rgb", "lab"], default=["rgb", "lab"])
    ap.add_argument("--modes", nargs="+", choices=list(RIGS), default=["display"],
                    help="rows of the other modes in --out are kept")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "metal_modes.json")
    ap.add_argument("--tables", type=Path, metavar="JSON")
    a = ap.parse_args(argv)
    if a.tables:
        print(markdown(json.loads(a.tables.read_text())))
        return 0
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as work:
        rows = run(a.folders, a.subdivide, a.losses, a.modes, Path(work))
    runs = [{"command": "python experiments/metal_modes.py " + " ".join(argv or sys.argv[1:]),
             "date": now(), "seconds": time.perf_counter() - t0}]
    if a.out.exists():      # the rows of the modes not fitted this time are kept
        before = json.loads(a.out.read_text())
        kept = [r for r in before["rows"] if r.get("mode", "display") not in a.modes]
        if kept:
            rows = kept + rows
            runs = before.get("runs", [{k: before[k] for k in ("command", "date", "seconds")}]) + runs
    res = {"runs": runs, "rows": rows}
    a.out.write_text(json.dumps(res, indent=1) + "\n")
    print(markdown(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
