"""The thesis rig fitted too: its placement factors (1.05, 1.05, 0.85) fitted jointly with every
material's constants over the six material reference folders at once (calib.joint), against
the thesis rig with each folder fitted alone (the preset library's fits), on the folders'
held-out views, in the display mode (as the thesis' renderer lights) and in linear light
(GL_FRAMEBUFFER_SRGB, the diffuse materials one albedo as the library ships them).

    python experiments/joint_rig.py [--modes display linear] [--out docs/joint_rig.json]

What the images can fix of the rig: its placement, which moves each light's highlight and
shading; not its colors or its attenuation, which trade with every material's colors (a gauge:
the diagnosis reports it where they are freed, e.g. `--extra rig.diffuse`). Figures per folder:
held-out mean ΔE00 and highlight ΔE00 (the reference's brightest 5% of counted pixels), alone
and joint; the fitted factors with their 95% intervals.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "experiments"))

import preset_library as lib  # noqa: E402

from calib import DEFAULT_FREE, fit  # noqa: E402
from calib.joint import fit_joint  # noqa: E402
from calib.results.errors import summary  # noqa: E402

RIG = ["rig.factors"]


def _ties(mode: str) -> list[str]:
    return [f"materials.{n}.{{ambient,diffuse}}" for n in lib.ALBEDO_TIED] if mode != "display" \
        else []


def _held(result) -> dict:
    s = summary(list(result.holdout.values()))
    return {"delta_e_mean": s["delta_e_mean"], "delta_e_highlight": s["delta_e_highlight"]}


def study(mode: str, extra: list[str]) -> dict:
    scenes = [lib.mode_scene(lib.REFS / n, mode) for n in lib.MATERIALS]
    alone, t0 = {}, time.time()
    for name, scene in zip(lib.MATERIALS, scenes):
        r = fit(scene, DEFAULT_FREE, lib.ties(name, mode))
        alone[name] = {"status": r.solution.status, **_held(r)}
    t_alone = time.time() - t0
    t0 = time.time()
    joint = fit_joint(scenes, list(DEFAULT_FREE) + RIG + extra, _ties(mode))
    t_joint = time.time() - t0
    d = joint.diagnosis
    rig = {}
    for g, s in joint.problem.params.slices():
        if g.label.startswith("rig."):
            rig[g.label] = {"value": joint.values[s].tolist(), "stderr": d.stderr[s].tolist(),
                            "ci_low": d.ci_low[s].tolist(), "ci_high": d.ci_high[s].tolist(),
                            "identified": d.identified[s].tolist()}
    per = {name: {"alone": alone[name], "joint": _held(part)}
           for name, part in zip(lib.MATERIALS, joint.parts)}
    pooled = lambda fits: summary([e for f in fits for e in f.holdout.values()])
    return {"mode": mode, "free": list(DEFAULT_FREE) + RIG + extra, "tie": _ties(mode),
            "status": joint.solution.status, "steps": joint.solution.steps,
            "seconds": {"alone": t_alone, "joint": t_joint}, "rig": rig,
            "unidentified": [[n for n, _ in g["combination"]] for g in d.unidentified],
            "folders": per,
            "overall": {"joint": {k: pooled(joint.parts)[k] for k in ("delta_e_mean",
                                                                     "delta_e_highlight")}}}


def table(res: dict) -> str:
    lines = [f"mode {res['mode']}: joint {res['status']} in {res['steps']} steps, "
             f"{res['seconds']['joint']:.0f} s (alone {res['seconds']['alone']:.0f} s)",
             "| folder | alone: mean | alone: highlight | joint: mean | joint: highlight |",
             "|---|---:|---:|---:|---:|"]
    for name, r in res["folders"].items():
        a, j = r["alone"], r["joint"]
        lines.append(f"| {name} | {a['delta_e_mean']:.2f} | {a['delta_e_highlight']:.2f} | "
                     f"{j['delta_e_mean']:.2f} | {j['delta_e_highlight']:.2f} |")
    for label, r in res["rig"].items():
        vals = ", ".join(f"{v:.3f} [{lo:.3f}, {hi:.3f}]" for v, lo, hi in
                         zip(r["value"], r["ci_low"], r["ci_high"]))
        lines.append(f"{label}: {vals}; identified {r['identified']}")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--modes", nargs="+", default=["display", "linear"])
    ap.add_argument("--extra", nargs="*", default=[], help="more rig paths to free")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "joint_rig.json")
    args = ap.parse_args()
    out = []
    for mode in args.modes:
        res = study(mode, args.extra)
        print(table(res), flush=True)
        out.append(res)
    args.out.write_text(json.dumps({"command": "python experiments/joint_rig.py",
                                    "results": out}, indent=1) + "\n")


if __name__ == "__main__":
    main()
