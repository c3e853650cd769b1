"""The measured preset library: every material fitted to its physically based reference.

    python experiments/preset_library.py [--folders ...] [--modes ...] [--out docs/preset_library.json]
    python experiments/preset_library.py --tables docs/preset_library.json

Fits, through `calib fit`'s sweep (one per mode and tie; start scan, LM, outliers, diagnosis;
the results read back from each fit's REPORT.json and FITTED.toml), each folder of
examples/references (experiments/references.py renders them) under the thesis' own rig and
tessellation, so that the presets serve the thesis' renderer: every material's ambient,
diffuse, specular and shininess free, the exposure held at the reference's (the view's
`exposure` in scene.toml: the storage scale times the camera exposure that clips at most 1%
of the counted display values, experiments/reference_exposure.py), so a preset reproduces the
reference as photographed at that camera exposure. The six material
folders give the presets `pbr_<folder>` (model/presets_measured.toml, with provenance and
per-value uncertainty, and examples/presets_measured.h, the C header of all of them); the
thesis' structures (building, frame) are fitted too, to time the whole set.

Modes (`--modes`, all three by default): `display` is the thesis' renderer (lighting in
display values); `linear` fits the material folders again with `[render] framebuffer_srgb =
true` (lighting in linear light, sRGB-encoded as it is written) and gives the presets
`pbr_linear_<folder>`, whose C header is examples/presets_measured_linear.h (its
calib_apply_lights() enables GL_FRAMEBUFFER_SRGB); `linear_inverse` fits them in linear light
under the rig's `falloff = "inverse_square"` too, for the comparison only (no preset: the
falloff is the rig's, not the material's). In both linear modes the diffuse materials
(ALBEDO_TIED) are fitted with their ambient tied to their diffuse, one albedo: that split
transfers to other lights (experiments/splits.py). The time of the whole set is measured twice: with
an empty compilation cache and with it warm (`--cold-only`: once, the programs kept in this
process for what runs after it, as experiments/reference_set.py does).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import tomli_w  # noqa: E402

from calib.sweep import folder as sweep_folder  # noqa: E402
from calib.results.record import now  # noqa: E402
from calib.solve import programs  # noqa: E402
from calib.tables.cheader import to_c  # noqa: E402
from calib.tables.export import toml_text  # noqa: E402
from calib.tables.numbers import f32_float  # noqa: E402
from calib.tables.table import build_table  # noqa: E402
from model import load_scene, loads_scene, presets  # noqa: E402

REFS = ROOT / "examples" / "references"
PRESETS = ROOT / "model" / "presets_measured.toml"
HEADER = ROOT / "examples" / "presets_measured.h"
HEADER_LINEAR = ROOT / "examples" / "presets_measured_linear.h"
MATERIALS = ("masonry", "concrete", "aluminum_polished", "aluminum_brushed", "wood", "steel")
STRUCTURES = ("building", "frame")
COMMAND = "python experiments/preset_library.py"
# mode -> the preset name's prefix (None: fitted for the comparison only, no preset)
MODES = {"display": "pbr_", "linear": "pbr_linear_", "linear_inverse": None}
# the diffuse materials' linear-light presets ship one albedo (ambient tied to diffuse): of the
# two splits it is the one that transfers to lights placed otherwise (docs/references.md,
# "Ambient and diffuse: which split transfers"; experiments/splits.py)
ALBEDO_TIED = ("masonry", "concrete", "wood")
ALBEDO = "materials.(*).{ambient,diffuse}"
LINEAR_FITTED_TO = ("lighting in linear light, for a renderer that enables GL_FRAMEBUFFER_SRGB "
                    "on an sRGB-capable framebuffer (`[render] framebuffer_srgb = true`): each "
                    "fragment is sRGB-encoded as it is written")


def mode_text(folder: Path, mode: str, render: dict | None = None, edit=None) -> str:
    """`folder`'s scene.toml as `mode` draws it (MODES): `[render] framebuffer_srgb` in both
    linear modes, the rig's 1/d² falloff in linear_inverse; `render`: more `[render]` keys
    (e.g. {"shade_model": "phong"}); `edit`: a function changing the document in place (e.g.
    another rig preset)."""
    doc = tomllib.loads((folder / "scene.toml").read_text())
    if edit is not None:
        edit(doc)
    if mode != "display":
        doc.setdefault("render", {})["framebuffer_srgb"] = True
    if mode == "linear_inverse":
        doc["rig"]["falloff"] = "inverse_square"
    if render:
        doc.setdefault("render", {}).update(render)
    return tomli_w.dumps(doc)


def mode_scene(folder: Path, mode: str, render: dict | None = None, edit=None):
    """`folder`'s reference scene as `mode_text` draws it, loaded (its files read from
    `folder`)."""
    return loads_scene(mode_text(folder, mode, render, edit), folder,
                       str(folder / "scene.toml"))


def matte(doc: dict) -> None:
    """A `mode_text` edit: every material's specular at GL's default (0, 0, 0, 1), no lobe."""
    for material in doc["materials"].values():
        material["specular"] = [0.0, 0.0, 0.0, 1.0]


def scene_file(name: str, mode: str, folder: Path, render: dict | None = None,
               edit=None) -> Path:
    """Reference folder `name`'s scene as `mode_text` draws it, written to `folder` as
    `<name>.toml` with its targets and masks named by absolute path: a sweep's scene file."""
    doc = tomllib.loads(mode_text(REFS / name, mode, render, edit))
    for view in doc["views"]:
        for key in ("target", "mask"):
            if key in view:
                view[key] = str((REFS / name / view[key]).resolve())
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.toml"
    path.write_text(tomli_w.dumps(doc))
    return path


def ties(name: str, mode: str) -> list[str]:
    """The tie patterns of folder `name` in `mode`: one albedo for the diffuse materials in
    linear light (both linear modes, so that they compare like with like)."""
    return [ALBEDO] if mode != "display" and name in ALBEDO_TIED else []


def fitted_result(name: str, mode: str, outdir: Path, seconds: float) -> dict:
    """Folder `name`'s fit in `mode` as plain data, from the sweep's files in `outdir` (its
    REPORT.json, and its FITTED.toml for every material value, float32 as the file holds it)."""
    rep = json.loads(sweep_folder.report(outdir, name).read_text())
    kept = sweep_folder.fitted(outdir, name)
    materials = load_scene(kept).lighting.materials if kept.is_file() else {}
    return {"folder": name, "mode": mode, "tie": ties(name, mode), "wall_s": seconds,
            "status": rep["solver"]["status"], "steps": rep["solver"]["steps"],
            "compile_s": rep["seconds"]["compile"], "run_s": rep["seconds"]["run"],
            "parameters": rep["parameters"], "flat_profile": rep["flat_profile"],
            "fit_errors": rep["image_errors"], "holdout_errors": rep["holdout_errors"],
            "values": {m: _material(v) for m, v in materials.items()}}


def _material(m) -> dict:
    """A fitted material as scene-file values (all components, float32)."""
    return {f: [f32_float(x) for x in np.asarray(getattr(m, f)).reshape(-1)]
            for f in ("ambient", "diffuse", "specular", "emission")} | {
        "shininess": f32_float(np.asarray(m.shininess))}


def jobs(folders, modes) -> list[tuple[str, str]]:
    """(folder, mode) of every fit: each folder in display mode, the material folders in the
    other modes too."""
    return [(f, m) for m in modes for f in folders if m == "display" or f in MATERIALS]


def sweep(names, mode: str, work: Path, args=(), render: dict | None = None,
          prefix: str | None = None, edit=None) -> tuple[Path, dict]:
    """Reference folders `names` as `mode_text(mode, render, edit)` draws them, fitted by one
    `calib fit` sweep in this process with the options `args`, into a new folder under
    `work`: (that folder, {name: the fit's seconds})."""
    from calib.cli import main as calib_main

    outdir = Path(tempfile.mkdtemp(prefix=f"{prefix or mode}-", dir=work))
    files = [scene_file(n, mode, outdir.with_name(outdir.name + "-scenes"), render, edit)
             for n in names]
    calib_main(["fit", *map(str, files), "-o", f"{outdir}/", "--quiet", *args])
    with open(outdir / "results.csv", newline="") as f:
        return outdir, {row["scene"]: float(row["seconds"]) for row in csv.DictReader(f)}


def run_all(todo, work: Path) -> tuple[list, float]:
    """Every (folder, mode) fitted by `calib fit`'s sweep, one sweep per mode and tie (every
    option applies to every scene of a sweep), in this process, into folders under `work`;
    the programs this process holds dropped first (a second run gets them from the cache
    folder, as a later process would). (results in `todo`'s order, wall seconds)."""
    programs.forget()
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    groups: dict = {}
    for name, mode in todo:
        groups.setdefault((mode, tuple(ties(name, mode))), []).append(name)
    out = {}
    for (mode, tie), names in groups.items():
        outdir, seconds = sweep(names, mode, work, [a for t in tie for a in ("--tie", t)])
        for name in names:
            r = out[name, mode] = fitted_result(name, mode, outdir, seconds[name])
            h = r["holdout_errors"]
            print(f"  {name:18s} {mode:14s} {r['wall_s']:5.1f} s  {r['status']}, {r['steps']} "
                  f"steps  ΔE00 fit {r['fit_errors']['delta_e_mean']:.2f}, held out "
                  f"{h['delta_e_mean']:.2f} (highlight {h['delta_e_highlight']:.2f})", flush=True)
    return [out[j] for j in todo], time.perf_counter() - t0


def preset_entry(result: dict, index: dict) -> dict:
    """The preset table of a material folder: values, provenance, uncertainty."""
    folder = result["folder"]
    material = next(iter(result["values"]))
    values = result["values"][material]
    reference = index["folders"][folder]["materials"][material]
    uncertainty = {}
    for e in result["parameters"].values():
        for path in e["paths"]:          # a tied group's figures hold for each of its values
            field = path.rsplit(".", 1)[1]
            uncertainty[field] = {k: [float("nan") if x is None else x for x in e[k]]
                                  for k in ("stderr", "ci_low", "ci_high")}
            uncertainty[field]["identified"] = e["identified"]
    linear = result.get("mode", "display") == "linear"
    provenance = {
        "reference": f"examples/references/{folder}",
        "bsdf": {k: v for k, v in reference.items() if k not in ("sources",)},
        "sources": reference.get("sources", []),
        "fitted_to": "the thesis rig and light model, the thesis tessellation (sphere 24x12, "
                     "box, cylinder 24), Gouraud shading, 4 views; "
                     + (LINEAR_FITTED_TO + "; " if linear else "")
                     + ("ambient tied to diffuse (one albedo); " if result.get("tie") else "")
                     + f"exposure held at the reference's ({_exposure(index['folders'][folder])})",
        "framebuffer_srgb": linear,
        "delta_e_fit_views": round(result["fit_errors"]["delta_e_mean"], 3),
        "delta_e_held_out_views": round(result["holdout_errors"]["delta_e_mean"], 3),
        "not_identified": result["flat_profile"],
        "command": COMMAND, "date": now()}
    return {**values, "provenance": provenance, "uncertainty": uncertainty}


def _exposure(folder: dict) -> str:
    """The reference folder's exposure as the preset's provenance states it."""
    return (f"{folder['view_exposure']:.6g} = storage scale {folder['storage_scale']:g} x camera "
            f"exposure {folder['camera_exposure']:.4g} ({folder['stops']:+.2f} stops), at which "
            f"{folder['clipped_display_fraction']:.2%} of the counted display values are 255")


def write_library(results: list, index: dict) -> None:
    """model/presets_measured.toml, examples/presets_measured.h (display) and
    examples/presets_measured_linear.h (linear light) from the material fits."""
    shipped = [r for r in results if r["folder"] in MATERIALS and MODES[r.get("mode", "display")]]
    fitted = {MODES[r.get("mode", "display")] + r["folder"]: preset_entry(r, index)
              for r in shipped if r["status"] == "successful"}
    kept = {}   # the presets this run did not fit stay as they were
    if PRESETS.exists():
        kept = tomllib.loads(PRESETS.read_text()).get("materials", {})
    library = {p + f: fitted.get(p + f, kept.get(p + f)) for p in MODES.values() if p
               for f in MATERIALS if p + f in fitted or p + f in kept}
    missing = [f"{r['folder']} ({r.get('mode', 'display')})" for r in shipped
               if r["status"] != "successful"]
    if missing:
        print(f"  no preset for {missing}: their fits did not converge", flush=True)
    text = ("# Material presets fitted to physically based references (examples/references)\n"
            f"# by `{COMMAND}`: regenerate, do not edit. Each has its provenance\n"
            "# and the per-value uncertainty of its fit; docs/references.md explains them.\n")
    PRESETS.write_text(text + toml_text({"materials": library}))
    presets.reload()  # the library just written is read afresh
    for path, srgb in ((HEADER, False), (HEADER_LINEAR, True)):
        names = [n for n, e in library.items()
                 if e["provenance"].get("framebuffer_srgb", False) == srgb]
        if names:
            write_header(path, names, srgb)


def write_header(path: Path, names: list, srgb: bool) -> None:
    """The C header (calib.tables.cheader) of presets `names` on the thesis' rig and light
    model; `srgb`: for framebuffer_srgb (calib_apply_lights() enables GL_FRAMEBUFFER_SRGB)."""
    with tempfile.TemporaryDirectory() as tmp:
        scene = Path(tmp) / "library.toml"
        scene.write_text(tomli_w.dumps({
            "light_model": {"preset": "thesis"}, "rig": {"preset": "thesis"},
            "render": {"framebuffer_srgb": srgb},
            "materials": {name: {"preset": name} for name in names},
            "objects": [{"mesh": "box", "material": names[0]}]}))
        table = build_table(scene)
        table["source"]["scene"] = (f"the measured {'linear-light ' if srgb else ''}presets "
                                    "(model/presets_measured.toml)")
        guard = "CALIB_PRESETS_MEASURED_LINEAR_H" if srgb else "CALIB_PRESETS_MEASURED_H"
        path.write_text(to_c(table, guard))


def markdown(res: dict) -> str:
    """The table of docs/benchmarks.md: per folder (cold cache) and the whole set."""
    out = ["| folder | mode | status | steps | compile (s) | solve (s) | whole fit (s) | "
           "ΔE00 fit | ΔE00 held out |", "|---|---|---|---:|---:|---:|---:|---:|---:|"]
    for r in res["folders"]:
        out.append(f"| {r['folder']} | {r.get('mode', 'display')} | {r['status']} | "
                   f"{r['steps']} | {r['compile_s']:.1f} | "
                   f"{r['run_s']:.2f} | {r['wall_s']:.1f} | {r['fit_errors']['delta_e_mean']:.2f} "
                   f"| {r['holdout_errors']['delta_e_mean']:.2f} |")
    s = res["seconds"]
    warm = "" if s.get("warm") is None else f", **{s['warm']:.1f}** warm"
    out.append(f"| **all {len(res['folders'])} fits** | | | | | | **{s['cold']:.1f}** cold{warm} "
               "| | |")
    return "\n".join(out)


def linear_markdown(res: dict) -> str:
    """The table of docs/references.md: per material, held-out mean and highlight ΔE00 of
    each mode, all against the same targets."""
    by = {(r["folder"], r.get("mode", "display")): r["holdout_errors"] for r in res["folders"]}
    modes = [m for m in MODES if any(k[1] == m for k in by)]
    out = ["| material | " + " | ".join(f"{MODE_TITLES[m]} mean | highlight" for m in modes)
           + " |", "|---|" + "---:|---:|" * len(modes)]
    for f in MATERIALS:
        cells = [f"{by[f, m]['delta_e_mean']:.2f} | {by[f, m]['delta_e_highlight']:.2f}"
                 if (f, m) in by else "– | –" for m in modes]
        out.append(f"| {f} | " + " | ".join(cells) + " |")
    return "\n".join(out)


MODE_TITLES = {"display": "pbr_ (display)", "linear": "pbr_linear_",
               "linear_inverse": "linear, 1/d² rig"}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--folders", nargs="+", default=list(MATERIALS + STRUCTURES))
    ap.add_argument("--modes", nargs="+", choices=list(MODES), default=list(MODES),
                    help="display: the thesis' renderer; linear: framebuffer_srgb; "
                         "linear_inverse: linear light under the 1/d² rig (compared, not shipped)")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "preset_library.json")
    ap.add_argument("--cold-only", action="store_true",
                    help="fit the set once (no warm pass), keeping its programs in this process")
    ap.add_argument("--tables", type=Path, metavar="JSON",
                    help="only print the Markdown table of a JSON this script wrote")
    a = ap.parse_args(argv)
    if a.tables:
        res = json.loads(a.tables.read_text())
        print(markdown(res) + "\n\n" + linear_markdown(res))
        return 0
    index = json.loads((REFS / "references.json").read_text())
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as work:
        os.environ["CALIB_CACHE"] = cache     # the sweep's cache folder: empty at first
        programs.use_cache(cache)
        print("cold (empty compilation cache):", flush=True)
        todo = jobs(a.folders, a.modes)
        results, cold = run_all(todo, Path(work) / "cold")
        print(f"  all {len(todo)} fits: {cold:.1f} s", flush=True)
        warm = None
        if not a.cold_only:
            print("warm (the programs from that cache, as a second process gets them):",
                  flush=True)
            _, warm = run_all(todo, Path(work) / "warm")
            print(f"  all {len(todo)} fits: {warm:.1f} s", flush=True)
    from bench_render import machine_facts  # noqa: PLC0415

    a.out.write_text(json.dumps({
        "command": COMMAND + " " + " ".join(argv or sys.argv[1:]), "date": now(),
        "machine": {**machine_facts(), "loadavg_start": load0, "loadavg_end": os.getloadavg()},
        "seconds": {"cold": cold, "warm": warm}, "folders": results}, indent=1) + "\n")
    write_library(results, index)
    res = json.loads(a.out.read_text())
    print(markdown(res) + "\n\n" + linear_markdown(res))
    print(f"wrote {PRESETS.relative_to(ROOT)}, {HEADER.relative_to(ROOT)}, "
          f"{HEADER_LINEAR.relative_to(ROOT)} and {a.out}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT / "experiments"))
    sys.exit(main())
