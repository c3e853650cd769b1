"""How close fixed-function OpenGL gets to each physically based reference, and what the
thesis' hand-picked constants left on the table.

    python experiments/reference_study.py [--materials ...] [--subdivide 4] [--out docs/references.json]
    python experiments/reference_study.py --tables        # the docs' tables from --out

Per material folder of examples/references (4 fitting views, 2 held out), five fits, each as
`calib fit` runs it:

- thesis     the thesis' constants as its renderer has them, only the exposure fitted (one
             gain for every view): what trial and error gave;
- preset     ambient, diffuse, specular, shininess fitted, the thesis' rig and tessellation
             (the library's presets, experiments/preset_library.py);
- subdivided the same on every object subdivided (`subdivide = k`): more vertices to light;
- inverse    the same with the rig's `falloff = "inverse_square"` (as physical light falls off);
- phong      the same lit per fragment (`shade_model = "phong"`): what a Blinn–Phong preset
             reaches at best, with no vertex density in the way (the ceiling).

Then the tessellation study: the preset fitted at subdivision k = 1, 2, 3, 4, 6, its error
against the lit vertices and the fit's time: its seconds in the first sweep (the first folder
of a kind compiles what the later ones share), the same fits again (every program compiled
already: what each later fit costs), and the solve's own compile and run. Every fit runs
through `calib fit`'s sweep in this process, one sweep per configuration and k (a sweep's
options apply to every scene), its figures read back from each fit's REPORT.json and
FITTED.toml. Errors are CIEDE2000 (mean, 95th percentile, and the highlight's: the mean
over the reference's brightest 5% of counted pixels, calib.results.errors.highlight) and RMSE
of the 8-bit frame against the reference's display values (at the folder's camera exposure,
experiments/reference_exposure.py), over the counted pixels. The thesis' fit chooses its own
exposure, and the tables say how far from the camera's and how much of the target that clips.
Figures: docs/figures/references_<material>.png (reference | thesis' constants | fitted
preset | residual, a held-out view, and below them the same cropped around the reference's
brightest region) and docs/figures/tessellation.png.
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
from calib.results.record import now  # noqa: E402
from calib.sweep import folder as sweep_folder  # noqa: E402
from model import load_scene, prepare, to_uint8  # noqa: E402

REFS = ROOT / "examples" / "references"
FIGURES = ROOT / "docs" / "figures"
MATERIALS = ("masonry", "concrete", "aluminum_polished", "aluminum_brushed", "wood", "steel")
CONFIGS = ("thesis", "preset", "subdivided", "inverse", "phong")
LEVELS = (1, 2, 3, 4, 6)
EXPOSURE = ["views[*].exposure"]


def edit_of(config: str, k: int):
    """The change `config` makes to a folder's scene document (preset_library.mode_text's
    `edit`): every object subdivided k times, or the rig's 1/d² falloff."""
    def edit(doc: dict) -> None:
        if config == "subdivided" and k > 1:
            for obj in doc["objects"]:
                obj["subdivide"] = k
        if config == "inverse":
            doc["rig"]["falloff"] = "inverse_square"
    return edit


def sweep_args(config: str) -> list[str]:
    """`calib fit` options of `config`: the thesis' constants with only their exposure
    fitted (one for every view), else the default free set."""
    return ["--free", *EXPOSURE, "--tie", *EXPOSURE] if config == "thesis" else []


def row_of(folder: str, config: str, k: int, outdir: Path, wall: float,
           warm: float | None) -> dict:
    """One fit's figures, read back from the sweep's REPORT.json and FITTED.toml in
    `outdir`; wall: its seconds in the sweep (warm: in a second sweep, every program compiled)."""
    rep = json.loads(sweep_folder.report(outdir, folder).read_text())
    fitted = sweep_folder.fitted(outdir, folder)
    scene = load_scene(fitted)
    m = next(iter(scene.lighting.materials.values()))
    lit = sum(len(prepare(scene, i).eye_positions) for i, v in enumerate(scene.views)
              if not v.holdout)
    row = {"folder": folder, "config": config, "subdivide": k, "wall_s": wall, "warm_s": warm,
           "compile_s": rep["seconds"]["compile"], "solve_s": rep["seconds"]["run"],
           "status": rep["solver"]["status"], "steps": rep["solver"]["steps"],
           "triangles": len(scene.mesh.triangles), "lit_vertices": lit,
           "fit": rep["image_errors"], "holdout": rep["holdout_errors"],
           "shininess": float(np.asarray(m.shininess)),
           "exposure": float(scene.views[0].exposure),
           "values": {f: np.asarray(getattr(m, f)).tolist()[:3]
                      for f in ("ambient", "diffuse", "specular")},
           "not_identified": rep["flat_profile"], "fitted": str(fitted)}
    row["shininess_binds"] = row["shininess"] >= 127.9 and config != "thesis"
    print(f"  {folder:18s} {config:10s} k={k}  ΔE00 fit {row['fit']['delta_e_mean']:5.2f} "
          f"held out {row['holdout']['delta_e_mean']:5.2f} (p95 {row['holdout']['delta_e_p95']:5.2f}, "
          f"highlight {row['holdout']['delta_e_highlight']:5.2f})"
          f"  shininess {row['shininess']:6.1f}  {wall:5.1f} s"
          + (f" (again {warm:4.1f} s)" if warm is not None else ""), flush=True)
    return row


def run_all(materials, subdivide: int, levels, work: Path) -> list[dict]:
    """Every (folder, configuration, k) fitted by `calib fit`'s sweep in this process: one
    sweep per configuration and k over the folders (a sweep's options apply to every
    scene), those the tessellation study times swept a second time (`warm_s`)."""
    groups = {(c, subdivide if c == "subdivided" else 1) for c in CONFIGS}
    groups |= {("subdivided", k) for k in levels if k > 1}
    rows = []
    for config, k in sorted(groups, key=lambda g: (CONFIGS.index(g[0]), g[1])):
        mode_args = dict(render={"shade_model": "phong"} if config == "phong" else None,
                         prefix=f"{config}-{k}", edit=edit_of(config, k))
        outdir, seconds = lib.sweep(materials, "display", work, sweep_args(config), **mode_args)
        again = None
        if config in ("preset", "subdivided"):
            again = lib.sweep(materials, "display", work, sweep_args(config), **mode_args)[1]
        rows += [row_of(f, config, k, outdir, seconds[f], again and again[f])
                 for f in materials]
    return rows


CROP = 64   # pixels on a side of the highlight crops


def brightest_crop(shown: np.ndarray, counted: np.ndarray, size: int = CROP) -> tuple:
    """(rows, cols) slices of the size x size window (inside the image) centred where the
    reference's highlight pixels (the brightest 5% of the counted ones,
    calib.results.errors.highlight) lie densest, in a (size / 2)² neighbourhood."""
    from scipy import ndimage

    from calib.results.errors import highlight

    density = ndimage.uniform_filter(highlight(shown, counted).astype(float), size // 2,
                                     mode="constant")
    cy, cx = np.unravel_index(np.argmax(density), density.shape)
    h, w = counted.shape
    top = min(max(cy - size // 2, 0), h - size)
    left = min(max(cx - size // 2, 0), w - size)
    return slice(top, top + size), slice(left, left + size)


def figure(folder: str, fits: dict, path: Path) -> None:
    """Reference | thesis' constants | fitted preset | ΔE00 of the preset, one held-out view;
    below, the same cropped around the reference's brightest region (its highlight). fits:
    per configuration, its row (`row_of`: the FITTED.toml it names)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from calib.results.errors import delta_e
    from calib.problem.targets import load_target

    from calib.problem.params import make_state
    from calib.results.images import view_image

    scenes = {c: load_scene(fits[c]["fitted"]) for c in ("thesis", "preset")}
    preset = scenes["preset"]
    view = next(i for i, v in enumerate(preset.views) if v.holdout)
    target = load_target(preset, view)
    shown = target.display(float(preset.views[view].exposure))
    drawn = {c: to_uint8(view_image(sc, view, make_state(sc))[0]) / 255.0
             for c, sc in scenes.items()}
    de = np.full(target.counted.shape, np.nan)
    de[target.counted] = delta_e(drawn["preset"][target.counted], shown[target.counted])
    crop = brightest_crop(shown, target.counted)
    fig, axes = plt.subplots(2, 4, figsize=(12, 6.4))
    panels = (("reference (Mitsuba)", shown), ("thesis' constants", drawn["thesis"]),
              ("fitted preset", drawn["preset"]))
    vmax = max(10.0, float(np.nanpercentile(de, 99)))
    for row, (cut, note) in enumerate(((np.s_[:, :], ""), (crop, ", highlight crop"))):
        for ax, (title, img) in zip(axes[row], panels):
            ax.imshow(np.clip(img[cut], 0, 1), interpolation="nearest")
            ax.set_title(title + note, fontsize=9)
        im = axes[row, 3].imshow(de[cut], cmap="magma", vmin=0, vmax=vmax,
                                 interpolation="nearest")
        axes[row, 3].set_title("ΔE00, fitted preset" + note, fontsize=9)
        fig.colorbar(im, ax=axes[row, 3], fraction=0.046)
    (rows, cols) = crop
    axes[0, 0].add_patch(plt.Rectangle((cols.start - 0.5, rows.start - 0.5), CROP, CROP,
                                       fill=False, edgecolor="cyan", linewidth=1))
    for ax in axes.ravel():
        ax.axis("off")
    fig.suptitle(f"{folder}, held-out view {view}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def tessellation_figure(rows: list, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for folder in dict.fromkeys(r["folder"] for r in rows):
        mine = [r for r in rows if r["folder"] == folder]
        v = [r["lit_vertices"] for r in mine]
        axes[0].plot(v, [r["holdout"]["delta_e_mean"] for r in mine], "o-", label=folder)
        axes[1].plot(v, [r["warm_s"] for r in mine], "o-", label=folder)
    axes[0].set(xscale="log", xlabel="lit vertices (4 fitting views)",
                ylabel="held-out ΔE00, mean", title="error against vertex count")
    axes[1].set(xscale="log", yscale="log", xlabel="lit vertices (4 fitting views)",
                ylabel="seconds, whole fit, programs compiled",
                title="fit time against vertex count")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def exposures() -> dict:
    """Per material folder, its camera exposure and the clipped fractions of its counted
    display values (at exposure 1 and at the camera's), from references.json."""
    index = json.loads((REFS / "references.json").read_text())["folders"]
    keys = ("storage_scale", "camera_exposure", "stops", "clipped_display_fraction_k1",
            "clipped_display_fraction")
    return {f: {k: index[f][k] for k in keys} for f in MATERIALS if f in index}


def _clipped(e: dict) -> str:
    return (f"{e['stops']:+.2f} | {100 * e['clipped_display_fraction_k1']:.1f}% → "
            f"{100 * e['clipped_display_fraction']:.1f}%")


def summary_table(result: dict, key: str = "delta_e_mean") -> list[str]:
    """Held-out ΔE00 (`key`: the mean or the highlight's) per material (rows) and
    configuration (columns), the preset's as a multiple of the per-pixel ceiling's, and
    the folder's camera exposure (stops) with its display values at 255 (at exposure 1 →
    at the camera's)."""
    got = {(r["folder"], r["config"]): r["holdout"][key] for r in result["rows"]}
    folders = list(dict.fromkeys(r["folder"] for r in result["rows"]))
    out = ["| material | " + " | ".join(CONFIGS) + " | preset / phong | stops | at 255 |",
           "|---|" + "---:|" * (len(CONFIGS) + 3)]
    for f in folders:
        ratio = got[f, "preset"] / got[f, "phong"]
        out.append(f"| {f} | " + " | ".join(f"{got[f, c]:.2f}" for c in CONFIGS)
                   + f" | {ratio:.2f} | {_clipped(result['exposures'][f])} |")
    return out


def thesis_exposure_table(result: dict) -> list[str]:
    """Per material, the exposure the thesis' fit chose (one for every view), in stops from
    the folder's camera exposure, and the share of the counted display values (every view)
    at 255 at it: a brighter exposure clips the target the thesis' frame is judged against."""
    from reference_exposure import clipped_fraction, counted_radiance

    out = ["| material | thesis' exposure, stops from the camera's | display values at 255 |",
           "|---|---:|---:|"]
    for r in (r for r in result["rows"] if r["config"] == "thesis"):
        e = result["exposures"][r["folder"]]
        k = r["exposure"] / e["storage_scale"]         # the thesis' camera exposure
        values = np.concatenate(counted_radiance(REFS / r["folder"], e["storage_scale"]))
        out.append(f"| {r['folder']} | {np.log2(k / e['camera_exposure']):+.2f} | "
                   f"{100 * clipped_fraction(values, k):.1f}% |")
    return out


def tables(result: dict) -> str:
    """The docs' tables: the summary, per material and configuration, the tessellation study."""
    out = summary_table(result) + [""] + summary_table(result, "delta_e_highlight") + [
        ""] + thesis_exposure_table(result) + [
        "", "| material | fit | ΔE00 mean (fit views) | p95 | highlight | RMSE /255 | ΔE00 mean "
        "(held out) | p95 | highlight | RMSE /255 | shininess |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in result["rows"]:
        f, h = r["fit"], r["holdout"]
        shin = f"{r['shininess']:.1f}" + (" (binds)" if r["shininess_binds"] else "")
        name = r["config"] + (f" (k = {r['subdivide']})" if r["config"] == "subdivided" else "")
        out.append(f"| {r['folder']} | {name} | {f['delta_e_mean']:.2f} | {f['delta_e_p95']:.2f} "
                   f"| {f['delta_e_highlight']:.2f} | {f['rmse_255']:.1f} | "
                   f"{h['delta_e_mean']:.2f} | {h['delta_e_p95']:.2f} | "
                   f"{h['delta_e_highlight']:.2f} | {h['rmse_255']:.1f} | {shin} |")
    out += ["", "| material | k | triangles | lit vertices | held-out ΔE00 | highlight | first "
            "fit (s) | again (s) | solve compile (s) | solve run (s) |",
            "|---|" + "---:|" * 9]
    for r in result["tessellation"]:
        out.append(f"| {r['folder']} | {r['subdivide']} | {r['triangles']} | {r['lit_vertices']} "
                   f"| {r['holdout']['delta_e_mean']:.2f} | {r['holdout']['delta_e_highlight']:.2f} "
                   f"| {r['wall_s']:.1f} | {r['warm_s']:.1f} "
                   f"| {r['compile_s']:.1f} | {r['solve_s']:.2f} |")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--materials", nargs="+", default=list(MATERIALS))
    ap.add_argument("--subdivide", type=int, default=4, help="k of the 'subdivided' fit")
    ap.add_argument("--levels", type=int, nargs="*", default=list(LEVELS))
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "references.json")
    ap.add_argument("--tables", action="store_true", help="print the tables of --out")
    a = ap.parse_args(argv)
    if a.tables:
        print(tables(json.loads(a.out.read_text())))
        return 0
    t0 = time.perf_counter()
    FIGURES.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as work:
        every = run_all(a.materials, a.subdivide, a.levels, Path(work))
        rows = [r for r in every if r["config"] != "subdivided" or r["subdivide"] == a.subdivide]
        for folder in a.materials:
            figure(folder, {r["config"]: r for r in rows if r["folder"] == folder},
                   FIGURES / f"references_{folder}.png")
    tess = [r for r in every if (r["config"] == "preset" and 1 in a.levels) or
            (r["config"] == "subdivided" and r["subdivide"] in a.levels)]
    for r in every:
        r.pop("fitted")
    tessellation_figure(tess, FIGURES / "tessellation.png")
    result = {"command": "python experiments/reference_study.py " + " ".join(argv or sys.argv[1:]),
              "date": now(), "total_s": time.perf_counter() - t0, "exposures": exposures(),
              "rows": rows,
              "tessellation": sorted(tess, key=lambda r: (r["folder"], r["subdivide"]))}
    a.out.write_text(json.dumps(result, indent=1) + "\n")
    print(tables(result))
    print(f"wrote {a.out} and the figures in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
