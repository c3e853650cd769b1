"""The error of each material's fit, taken apart: one configuration per cause, every one judged
on the folder's held-out views against the same target (the reference at the folder's camera
exposure, experiments/reference_exposure.py: at most 1% of its counted values at 255).

    python experiments/decomposition.py [--materials ...] [--out docs/decomposition.json]
    python experiments/decomposition.py --tables docs/decomposition.json

| configuration  | what changes from the row above it             | isolates                    |
|----------------|------------------------------------------------|-----------------------------|
| thesis_gain    | the thesis' constants, one gain on the rig's   | how far the hand-picked     |
|                | lights fitted (`rig.attenuation`: it divides   | constants are               |
|                | every rig light's ambient, diffuse, specular)  |                             |
| preset         | ambient, diffuse, specular, shininess fitted   | the baseline fit (the       |
|                | (Gouraud, thesis rig, display-space lighting)  | library's `pbr_` preset)    |
| per_fragment   | lit per fragment (`shade_model = "phong"`)     | tessellation                |
| linear         | Gouraud again, lit in linear light             | display-space lighting      |
|                | (`framebuffer_srgb = true`; the diffuse        |                             |
|                | materials one albedo, as the library ships)    |                             |
| linear_inverse | and the rig's lights falling off as 1/d²       | falloff                     |
| ceiling        | and per fragment: every GL-side cause gone     | what is left: the lobe      |
|                |                                                | (Blinn–Phong against GGX)   |
|                |                                                | and the texture             |
| fitted_rig     | the preset's fit again (Gouraud, display-space | what the thesis' placement  |
|                | lighting), under the library's fitted rig      | of its lights costs         |
|                | (`[rig] preset = "pbr_fitted"`, held)          |                             |
| matte          | fitted_rig without the lobe: the specular held | what a fitted Blinn–Phong   |
|                | at GL's default 0, ambient and diffuse fitted  | lobe buys a rough coat on   |
|                | (the diffuse materials and their twins only)   | views it was not fitted to  |
| twin_render    | no fit, no GL: the untextured twin's own       | what the texture costs any  |
|                | render (Mitsuba's), 8-bit, against the         | uniform material, however   |
|                | textured reference (textured folders only)     | exactly it is drawn         |

The untextured twins of the textured folders (`masonry_plain`, `concrete_plain`,
`wood_plain`: the material's mean albedo everywhere, experiments/references.py) run the same
configurations: a textured material's gap to its twin is what its texture costs. A textured
reference's brightest 5% are partly its palest texels, which a uniform material cannot match;
so each textured folder's held-out views are also scored on the **lit highlight**, the pixels
of its twin's brightest 5% in the same view (where the light, not the texture, is brightest).

Every fit runs through `calib fit`'s sweep, in this process (one sweep per configuration and
tie), its figures read back from each fit's REPORT.json. Figures: per material, the held-out
view's reference and the ΔE00 map of every configuration, whole and cropped to the highlight
(docs/figures/decomposition_<material>.png).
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

import numpy as np  # noqa: E402

import preset_library as lib  # noqa: E402
from calib import DEFAULT_FREE  # noqa: E402
from calib.problem.params import make_state  # noqa: E402
from calib.problem.targets import load_target  # noqa: E402
from calib.results.errors import delta_e, highlight, image_errors, summary  # noqa: E402
from calib.results.images import view_image  # noqa: E402
from calib.results.record import now  # noqa: E402
from calib.sweep import folder as sweep_folder  # noqa: E402
from model import load_scene, prepare, to_uint8  # noqa: E402

FIGURES = ROOT / "docs" / "figures"
# name: (preset_library mode, per fragment, free patterns, the library's albedo ties, the rig
# preset: None for the folder's own, the thesis')
CONFIGS = {
    "thesis_gain": ("display", False, ["rig.attenuation"], False, None),
    "preset": ("display", False, list(DEFAULT_FREE), False, None),
    "per_fragment": ("display", True, list(DEFAULT_FREE), False, None),
    "linear": ("linear", False, list(DEFAULT_FREE), True, None),
    "linear_inverse": ("linear_inverse", False, list(DEFAULT_FREE), True, None),
    "ceiling": ("linear_inverse", True, list(DEFAULT_FREE), True, None),
    "fitted_rig": ("display", False, list(DEFAULT_FREE), False, "pbr_fitted"),
    "matte": ("display", False, ["materials.*.ambient", "materials.*.diffuse"], False,
              "pbr_fitted"),
}
MATTE = ("matte",)   # configurations without a lobe: for the diffuse materials only
KEYS = ("delta_e_mean", "delta_e_p95", "delta_e_highlight", "rmse_255")
TWIN = "_plain"   # the untextured twin of a textured folder: its mean albedo everywhere
TWINS = tuple(n + TWIN for n in lib.ALBEDO_TIED)
TWIN_RENDER = "twin_render"   # no fit: the twin's own render, scored against its textured folder
COLUMNS = (*CONFIGS, TWIN_RENDER)


def lit_pixels(twin_scene, i: int, covered: np.ndarray, counted: np.ndarray) -> np.ndarray:
    """(H, W) bool: the `counted` pixels among the untextured twin's brightest 5% of view i
    (`twin_scene`: the twin folder's scene; `covered`: the pixels the GL scene covers)."""
    plain = load_target(twin_scene, i)
    return highlight(plain.display(float(twin_scene.views[i].exposure)),
                     plain.counted & covered) & counted


def lit_highlight(scene, state, twin: Path) -> float:
    """Mean ΔE00 of `state` drawn in `scene`'s held-out views over the pixels of the untextured
    `twin` folder's brightest 5% in the same views (pixel-weighted over the views)."""
    twin_scene = lib.mode_scene(twin, "display")
    errors = []
    for i, view in enumerate(scene.views):
        if not view.holdout:
            continue
        image, covered = view_image(scene, i, state)
        target = load_target(scene, i)
        lit = lit_pixels(twin_scene, i, covered, target.counted)
        shown = target.display(float(state.views[i].exposure))
        errors.append(delta_e((to_uint8(image) / 255.0)[lit], shown[lit]))
    return float(np.concatenate(errors).mean())


def twin_render(name: str) -> dict:
    """The untextured twin's own render (Mitsuba's, no GL), 8-bit, scored as a fit of
    textured folder `name` is, on its held-out views at the folder's camera exposure: what a
    uniform material of the texture's mean albedo, drawn without any error, scores."""
    index = json.loads((lib.REFS / "references.json").read_text())["folders"]
    scene = lib.mode_scene(lib.REFS / name, "display")
    twin_scene = lib.mode_scene(lib.REFS / (name + TWIN), "display")
    gain = index[name]["camera_exposure"] / index[name + TWIN]["camera_exposure"]
    views, lit = [], []
    for i, view in enumerate(scene.views):
        if not view.holdout:
            continue
        target, plain = load_target(scene, i), load_target(twin_scene, i)
        shown = target.display(float(view.exposure))
        drawn = plain.display(float(twin_scene.views[i].exposure) * gain)
        covered = prepare(scene, i).frags.coverage()
        views.append(image_errors(drawn, shown, target.counted, covered))
        at = lit_pixels(twin_scene, i, covered, target.counted)
        lit.append(delta_e((to_uint8(drawn) / 255.0)[at], shown[at]))
    holdout = {k: summary(views)[k] for k in KEYS}
    holdout["delta_e_lit_highlight"] = float(np.concatenate(lit).mean())
    return {"material": name, "config": TWIN_RENDER, "holdout": holdout}


def render_of(config: str) -> dict | None:
    """The `[render]` keys `config` adds to its mode's scene."""
    return {"shade_model": "phong"} if CONFIGS[config][1] else None


def edit_of(config: str):
    """The scene edit `config` makes: its rig preset in place of the folder's, and for a
    matte one every material's specular at GL's default 0; or None."""
    rig = CONFIGS[config][4]
    if rig is None and config not in MATTE:
        return None

    def edit(doc):
        if rig is not None:
            doc["rig"].update(preset=rig)
        if config in MATTE:
            lib.matte(doc)
    return edit


def applies(name: str, config: str) -> bool:
    """Whether `config` is run for folder `name`: a matte one for the diffuse materials and
    their twins only (a metal's color is its lobe)."""
    return config not in MATTE or name.removesuffix(TWIN) in lib.ALBEDO_TIED


def ties(name: str, config: str) -> list[str]:
    """The library's ties: one albedo for a diffuse material (or its untextured twin,
    `<material>_plain`) in linear light."""
    tied = CONFIGS[config][3] and name.removesuffix(TWIN) in lib.ALBEDO_TIED
    return [lib.ALBEDO] if tied else []


def run(materials, work: Path) -> dict:
    """{(material, config): figures} of every fit, through one sweep per config and tie."""
    groups: dict = {}
    for config in CONFIGS:
        for name in (n for n in materials if applies(n, config)):
            groups.setdefault((config, tuple(ties(name, config))), []).append(name)
    out = {}
    for (config, tie), names in groups.items():
        free = CONFIGS[config][2]
        outdir, seconds = lib.sweep(
            names, CONFIGS[config][0], work,
            [a for t in tie for a in ("--tie", t)] + [a for f in free for a in ("--free", f)]
            + (["--no-init"] if config == "thesis_gain" else []), render_of(config), config,
            edit_of(config))
        for name in names:
            rep = json.loads(sweep_folder.report(outdir, name).read_text())
            r = out[name, config] = {
                "material": name, "config": config, "tie": list(tie), "free": free,
                "status": rep["solver"]["status"], "steps": rep["solver"]["steps"],
                "seconds": seconds[name],
                "fit": {k: rep["image_errors"][k] for k in KEYS},
                "holdout": {k: rep["holdout_errors"][k] for k in KEYS},
                "fitted": str(sweep_folder.fitted(outdir, name)),
                "parameters": {k: v["value"] for k, v in rep["parameters"].items()
                               if k.startswith("rig.")}}
            twin = lib.REFS / (name + TWIN)
            if twin.is_dir() and Path(r["fitted"]).is_file():
                scene = load_scene(r["fitted"])
                r["holdout"]["delta_e_lit_highlight"] = lit_highlight(scene, make_state(scene),
                                                                      twin)
            h = r["holdout"]
            print(f"  {name:18s} {config:15s} {r['seconds']:6.1f} s  {r['status']}, "
                  f"{r['steps']} steps  held out ΔE00 {h['delta_e_mean']:.2f} (highlight "
                  f"{h['delta_e_highlight']:.2f})", flush=True)
    for name in (n for n in materials if (lib.REFS / (n + TWIN)).is_dir()):
        out[name, TWIN_RENDER] = twin_render(name)
    return out


def figure(name: str, results: dict, path: Path) -> None:
    """The held-out view's reference and each configuration's ΔE00 map, whole and cropped
    around the reference's highlight."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from reference_study import brightest_crop

    first = load_scene(results[name, "preset"]["fitted"])
    view = next(i for i, v in enumerate(first.views) if v.holdout)
    target = load_target(first, view)
    shown = target.display(float(first.views[view].exposure))
    crop = brightest_crop(shown, target.counted)
    maps = {}
    for config in CONFIGS:
        if (name, config) not in results or not Path(results[name, config]["fitted"]).is_file():
            continue    # not run for this folder, or that fit failed
        scene = load_scene(results[name, config]["fitted"])
        image, _ = view_image(scene, view, make_state(scene))
        de = np.full(target.counted.shape, np.nan)
        de[target.counted] = delta_e(to_uint8(image)[target.counted] / 255.0,
                                     shown[target.counted])
        maps[config] = de
    vmax = max(10.0, float(np.nanpercentile(maps["preset"], 99)))
    n = len(maps) + 1
    fig, axes = plt.subplots(2, n, figsize=(2.2 * n, 4.8))
    for row, cut in enumerate((np.s_[:, :], crop)):
        axes[row, 0].imshow(np.clip(shown[cut], 0, 1), interpolation="nearest")
        axes[row, 0].set_title("reference" + (", highlight" if row else ""), fontsize=8)
        for ax, (config, de) in zip(axes[row, 1:], maps.items()):
            im = ax.imshow(de[cut], cmap="magma", vmin=0, vmax=vmax, interpolation="nearest")
            h = results[name, config]["holdout"]
            ax.set_title(f"{config}\n{h['delta_e_mean']:.2f} / {h['delta_e_highlight']:.2f}"
                         if row == 0 else config, fontsize=8)
    for ax in axes.ravel():
        ax.axis("off")
    fig.colorbar(im, ax=axes[:, 1:].ravel().tolist(), fraction=0.02, label="ΔE00")
    fig.suptitle(f"{name}, held-out view {view}: ΔE00 per configuration (titles: held-out "
                 "mean / highlight over both held-out views)", fontsize=9)
    fig.savefig(path, dpi=80)
    plt.close(fig)


def markdown(res: dict) -> str:
    rows = res["results"]
    mats = list(dict.fromkeys(r["material"] for r in rows))
    at = {(r["material"], r["config"]): r for r in rows}
    lines = []
    for key, title in (("delta_e_mean", "mean"), ("delta_e_highlight", "highlight"),
                       ("delta_e_lit_highlight", "lit highlight (the untextured twin's "
                        "brightest 5%)")):
        lines += [f"Held-out ΔE00, {title}:", "",
                  "| material | " + " | ".join(COLUMNS) + " |",
                  "|---|" + "---:|" * len(COLUMNS)]
        for m in (m for m in mats if key in at[m, "preset"]["holdout"]):
            lines.append(f"| {m} | " + " | ".join(
                f"{at[m, c]['holdout'][key]:.2f}" if key in at.get((m, c), {}).get("holdout", {})
                else "—" for c in COLUMNS)
                + " |")
        lines.append("")
    return "\n".join(lines)


def summary_markdown(res: dict, rig: dict | None) -> str:
    """The summary per material, mean / highlight held-out ΔE00: thesis' constants (rig
    gain), preset, per-fragment ceiling, linear-light preset, fitted rig (docs/joint_rig.json,
    display mode, placement and specular: the pbr_fitted preset), and the share of the target's counted display values at 255."""
    index = json.loads((lib.REFS / "references.json").read_text())["folders"]
    at = {(r["material"], r["config"]): r["holdout"] for r in res["results"]}
    fitted = {} if rig is None else next(
        (r["folders"] for r in rig["results"] if r["mode"] == "display" and
         r["variant"] == "placement_specular"), {})
    both = lambda h: f"{h['delta_e_mean']:.2f} / {h['delta_e_highlight']:.2f}"
    lines = ["| material | thesis (rig gain) | preset | per-fragment | linear light | "
             "fitted rig | at 255 |", "|---|---:|---:|---:|---:|---:|---:|"]
    for m in (m for m in lib.MATERIALS if (m, "preset") in at):
        cells = [both(at[m, c]) for c in ("thesis_gain", "preset", "per_fragment", "linear")]
        cells.append(both(fitted[m]["joint"]) if m in fitted else "")
        lines.append(f"| {m} | " + " | ".join(cells) +
                     f" | {index[m]['clipped_display_fraction']:.1%} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--materials", nargs="+", default=list(lib.MATERIALS + TWINS),
                    help="reference folders (default: the six materials and the untextured "
                         "twins of the textured ones); rows of others in --out are kept")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "decomposition.json")
    ap.add_argument("--tables", type=Path, metavar="JSON")
    a = ap.parse_args(argv)
    if a.tables:
        res = json.loads(a.tables.read_text())
        rig = ROOT / "docs" / "joint_rig.json"
        print(summary_markdown(res, json.loads(rig.read_text()) if rig.exists() else None))
        print("\n" + markdown(res))
        return 0
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as work:
        results = run(a.materials, Path(work))
        for name in a.materials:
            figure(name, results, FIGURES / f"decomposition_{name}.png")
        seconds = time.perf_counter() - t0
        rows = [{k: v for k, v in r.items() if k != "fitted"} for r in results.values()]
    if a.out.exists():      # the rows of folders not fitted this time are kept
        rows = [r for r in json.loads(a.out.read_text())["results"]
                if r["material"] not in a.materials] + rows
    a.out.write_text(json.dumps({"command": "python experiments/decomposition.py",
                                 "date": now(), "seconds": seconds, "results": rows},
                                indent=1) + "\n")
    print(markdown(json.loads(a.out.read_text())))
    fits = sum(c != TWIN_RENDER for _, c in results)
    print(f"{fits} fits and {len(results) - fits} twin renders scored in {seconds:.0f} s; "
          f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
