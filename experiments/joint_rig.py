"""The thesis rig fitted too: its placement factors (1.05, 1.05, 0.85) fitted jointly with every
material's constants over the six material reference folders at once (calib.joint), against
the thesis rig with each folder fitted alone (the preset library's fits, read from
docs/preset_library.json: the same scenes and options), on the folders' held-out views. In
the display mode (the thesis' renderer), and on request in linear light (GL_FRAMEBUFFER_SRGB,
the diffuse materials one albedo as the library ships them).

    python experiments/joint_rig.py [--modes display linear] [--out docs/joint_rig.json]
    python experiments/joint_rig.py --presets docs/joint_rig.json   # only write the presets

Two variants per mode: the rig's placement alone, and its placement and specular color
(under the thesis' specular of 0.3 every metal's fit ends at a specular of 1: the rig caps
their highlights). The second is written as presets (model/presets_rig.toml):
`[rig] preset = "pbr_fitted"` with `pbr_fitted_<material>` for the thesis' renderer, and
with `--modes linear` `pbr_linear_fitted` with `pbr_linear_fitted_<material>` for
framebuffer_srgb. `--presets JSON` writes the file again from a JSON this script wrote (the
shipped one: the display run of 17 December and the linear run of 18 December, merged). The rig's
ambient, diffuse and attenuation stay the thesis': beside the materials' colors the images
fix only products of a light's color and a material's (a gauge). So does the specular; the
fit sets its scale where the bound on the materials' specular binds, and the diagnosis
reports the combination it cannot fix.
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

from calib import DEFAULT_FREE  # noqa: E402
from calib.joint import fit_joint  # noqa: E402
from calib.results.errors import summary  # noqa: E402
from calib.results.record import now  # noqa: E402
from calib.tables.export import toml_text  # noqa: E402
from calib.tables.numbers import f32_float  # noqa: E402
from model import presets  # noqa: E402

COMMAND = "python experiments/joint_rig.py"
PRESETS = ROOT / "model" / "presets_rig.toml"
LIBRARY = ROOT / "docs" / "preset_library.json"
# what of the rig is fitted: where the lights stand, and with it their specular color (the
# metals' fits end at a specular of 1 under the thesis' 0.3: the rig's specular caps their
# highlights). The last variant is the one shipped.
VARIANTS = {"placement": ["rig.factors"], "placement_specular": ["rig.factors", "rig.specular"]}
SHIPPED = "placement_specular"
NAMES = {"display": "pbr_fitted", "linear": "pbr_linear_fitted"}
KEYS = ("delta_e_mean", "delta_e_p95", "delta_e_highlight")


def _ties(mode: str) -> list[str]:
    """The library's ties, per material: one albedo for the diffuse ones in linear light."""
    return [f"materials.{n}.{{ambient,diffuse}}" for n in lib.ALBEDO_TIED
            if lib.ties(n, mode)]


def _alone(mode: str) -> dict:
    """{folder: held-out errors} of the library's fits (thesis rig, each folder alone)."""
    rows = json.loads(LIBRARY.read_text())["folders"]
    return {r["folder"]: {"status": r["status"], **{k: r["holdout_errors"][k] for k in KEYS}}
            for r in rows if r["mode"] == mode and r["folder"] in lib.MATERIALS}


def study(mode: str, variant: str) -> dict:
    scenes = [lib.mode_scene(lib.REFS / n, mode) for n in lib.MATERIALS]
    rig_free = VARIANTS[variant]
    t0 = time.perf_counter()
    joint = fit_joint(scenes, list(DEFAULT_FREE) + rig_free, _ties(mode))
    seconds = time.perf_counter() - t0
    d = joint.diagnosis
    rig = {}
    for g, s in joint.problem.params.slices():
        if g.label.startswith("rig."):
            rig[g.label] = {k: getattr(d, k)[s].tolist() for k in ("stderr", "ci_low",
                                                                   "ci_high", "identified")}
            rig[g.label]["value"] = joint.values[s].tolist()
    alone = _alone(mode)
    folders = {}
    for name, part in zip(lib.MATERIALS, joint.parts):
        held = summary(list(part.holdout.values()))
        folders[name] = {"alone": alone[name], "joint": {k: held[k] for k in KEYS},
                         "material": lib._material(part.state.lighting.materials[name])}
    fitted_rig = joint.state.rig
    pooled = summary([e for p in joint.parts for e in p.holdout.values()])
    return {"mode": mode, "variant": variant, "date": now(),
            "free": list(DEFAULT_FREE) + rig_free,
            "tie": _ties(mode),
            "status": joint.solution.status, "steps": joint.solution.steps, "seconds": seconds,
            "rig": rig, "rig_values": {f: [f32_float(x) for x in np.asarray(
                getattr(fitted_rig, f)).reshape(-1)] for f in ("ambient", "diffuse", "specular",
                                                                "factors")},
            "unidentified": [[n for n, _ in g["combination"]] for g in d.unidentified],
            "folders": folders, "overall": {"joint": {k: pooled[k] for k in KEYS}}}


def write_presets(results: list, date: str | None = None) -> None:
    """model/presets_rig.toml: per mode its fitted rig and the materials fitted with it, each
    dated by its fit (a result's "date", else `date`: the JSON's)."""
    rigs, materials = {}, {}
    for res in results:
        when = res.get("date", date) or now()
        if res["status"] != "successful" or res["variant"] != SHIPPED:
            continue
        name, linear = NAMES[res["mode"]], res["mode"] == "linear"
        fitted_to = ("the six material reference folders (examples/references) at once, "
                     "every material's ambient, diffuse, specular and shininess and the rig's "
                     "placement factors and specular color free (the specular colors fixed "
                     "only up to one scale between the rig's and the materials': a gauge); "
                     "the thesis rig's ambient, diffuse and attenuation rule, its light model "
                     "and tessellation, Gouraud shading"
                     + ("; " + lib.LINEAR_FITTED_TO if linear else "")
                     + ("; the diffuse materials' ambient tied to their diffuse"
                        if res["tie"] else ""))
        uncertainty = {label.split(".")[1]: {k: [float("nan") if x is None or not np.isfinite(x)
                                                  else x for x in e[k]] if k != "identified"
                                                 else e[k] for k in ("stderr", "ci_low",
                                                                     "ci_high", "identified")}
                       for label, e in res["rig"].items()}
        rigs[name] = {**res["rig_values"], "view_scale": 1.0,
                      "provenance": {"fitted_to": fitted_to, "framebuffer_srgb": linear,
                                     "materials": [f"{name}_{m}" for m in res["folders"]],
                                     "unidentified": res["unidentified"],
                                     "command": COMMAND, "date": when},
                      "uncertainty": uncertainty}
        for m, r in res["folders"].items():
            materials[f"{name}_{m}"] = {**r["material"], "provenance": {
                "reference": f"examples/references/{m}", "rig": name, "fitted_to": fitted_to,
                "framebuffer_srgb": linear,
                "delta_e_held_out_views": round(r["joint"]["delta_e_mean"], 3),
                "command": COMMAND, "date": when}}
    text = ("# Rigs fitted with the materials of the reference folders (examples/references),\n"
            f"# and those materials, by `{COMMAND}`: regenerate, do not edit.\n"
            "# docs/references.md, \"The rig fitted too\", explains them.\n")
    PRESETS.write_text(text + toml_text({"rigs": rigs, "materials": materials}))
    presets.reload()


def table(res: dict) -> str:
    lines = [f"mode {res['mode']}, {res['variant']}: joint {res['status']} in {res['steps']} steps, "
             f"{res['seconds']:.0f} s",
             "| folder | thesis rig: mean | highlight | fitted rig: mean | highlight |",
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
    ap.add_argument("--modes", nargs="+", default=["display"], choices=list(NAMES),
                    help="display (the default) and/or linear (framebuffer_srgb)")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "joint_rig.json")
    ap.add_argument("--presets", type=Path, metavar="JSON",
                    help="only write model/presets_rig.toml from a JSON this script wrote")
    args = ap.parse_args()
    if args.presets:
        kept = json.loads(args.presets.read_text())
        write_presets(kept["results"], kept.get("date"))
        return
    out = []
    for mode in args.modes:
        for variant in VARIANTS:
            res = study(mode, variant)
            print(table(res), flush=True)
            out.append(res)
            args.out.write_text(json.dumps({"command": COMMAND, "date": now(),
                                            "results": out}, indent=1) + "\n")
    write_presets(out)
    print(f"wrote {args.out} and {PRESETS.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
