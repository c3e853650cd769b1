"""The thesis' figure set (seed, Figures 3.1-3.13), its constants examined, and a fit of them.

1. Figures. The built-in structures under the thesis' constants (`[rig] preset = "thesis"`,
   `[light_model] preset = "thesis"`, the five material presets), gluPerspective(30, 4/3, 1,
   9999999), view scale S = 1, drawn by real OpenGL (Mesa through OSMesa): the building from
   seven viewpoints (3.1-3.7), the steel dome (3.8), and frames of steel with concrete (3.9,
   3.10), wood (3.11), aluminum (3.12), concrete and masonry (3.13).
2. Fitted constants, side by side. Every material starts at OpenGL's defaults and its ambient,
   diffuse, specular and shininess (50 values) are fitted to two TRAINING images that are not
   in the figure set (one scene holding the building and, 300 m away, a frame with all five
   materials, one view of each: one problem, two views). The fitted table then draws all 13
   figures; each is compared with the thesis-constant image it never saw.
3. The thesis' choices. For S = 0.5, 1, 2, 4 (the camera held, S moving the rig's lights and
   their attenuation, as the project reads section 3.3.1): the fraction of object pixel
   channels at 255 in every figure; the attenuation k_c = atten against the claim that it is
   always >= 1; each light's share of the picture (Fig. 3.1's view, drawn with that light
   alone), and the light-to-surface distances that make GL_LIGHT1-4 (k_c = k_l = atten)
   nearly dark.

    python experiments/thesis_figures.py [--size 320 240] [--backend opengl|model]
        [--out docs/thesis_figures.json] [--figures docs/figures]

Writes thesis_figures.png (contact sheet: thesis constants | fitted constants | |difference|
× 10, per figure), thesis_saturation.png (Fig. 3.1's view at each S, saturated channels in
magenta) and the JSON of every number; prints the Markdown tables of docs/experiments.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import io
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "experiments"))

import numpy as np
import tomli_w
from robustness import ALL

import model  # noqa: F401
from calib import Params, fit, make_state
from examples.scenes import at_defaults
from model import Lighting, image, loads_scene, prepare, thesis_attenuation, to_uint8

M5 = ("masonry", "concrete", "aluminum", "wood", "steel")
SCALES = (0.5, 1.0, 2.0, 4.0)
BUILDING_C = [0.0, 8.0, 0.0]
FRAME_C = [0.0, 3.5, 0.0]
# (figure, title, object, eye, center); frames: switches of model.shapes.frame
FIGURES = [
    ("3.1", "Cobleigh Hall (1)", {"mesh": "building"}, [55, 28, 75], BUILDING_C),
    ("3.2", "Cobleigh Hall (2)", {"mesh": "building"}, [-60, 22, 72], BUILDING_C),
    ("3.3", "Cobleigh Hall (3)", {"mesh": "building"}, [0, 10, 95], BUILDING_C),
    ("3.4", "Cobleigh Hall (4)", {"mesh": "building"}, [-72, 26, -60], BUILDING_C),
    ("3.5", "Cobleigh Hall (5)", {"mesh": "building"}, [88, 14, 14], BUILDING_C),
    ("3.6", "Cobleigh Hall (6)", {"mesh": "building"}, [30, 88, 45], BUILDING_C),
    ("3.7", "Cobleigh Hall (7)", {"mesh": "building"}, [22, 3, 38], [0, 9, 0]),
    ("3.8", "The steel semi-sphere structure", {"mesh": "dome"}, [22, 14, 30], [0, 4, 0]),
    ("3.9", "The steel and concrete structure (1)",
     {"mesh": "frame", "params": {"deck": False, "panels": False, "infill": False}},
     [23, 13.5, 30], FRAME_C),
    ("3.10", "The steel and concrete structure (2)",
     {"mesh": "frame", "params": {"bays_x": 4, "stories": 3, "deck": False, "panels": False,
                                  "infill": False}}, [-30, 20, 30], [0, 5, 0]),
    ("3.11", "The steel and wood structure",
     {"mesh": "frame", "params": {"slabs": False, "panels": False, "infill": False}},
     [20, 17, 28], FRAME_C),
    ("3.12", "The steel and aluminum structure",
     {"mesh": "frame", "params": {"slabs": False, "deck": False, "infill": False}},
     [18, 9, 30], FRAME_C),
    ("3.13", "The steel, concrete and masonry structure",
     {"mesh": "frame", "params": {"deck": False, "panels": False}}, [-22, 11, -28], FRAME_C),
]
TRAIN_OFFSET = [-300.0, 0.0, 0.0]    # where the training scene puts its frame
TRAIN_VIEWS = [([70, 45, -60], BUILDING_C),                       # building, back-right, high
               ([-300 + 26, 15, 26], [-300, 3.5, 0])]            # frame with all five materials


def base_doc(size, view_scale: float = 1.0) -> dict:
    return {"viewport": {"width": size[0], "height": size[1]},
            "camera": {"projection": "perspective", "fovy": 30.0, "near": 1.0,
                       "far": 9999999.0, "up": [0.0, 1.0, 0.0]},
            "light_model": {"preset": "thesis"},
            "rig": {"preset": "thesis", "view_scale": view_scale},
            "render": {"shade_model": "smooth", "background": [0.1, 0.1, 0.15]},
            "materials": {m: {"preset": m} for m in M5}}


def figure_scene(fig, size, view_scale: float = 1.0):
    _, _, obj, eye, center = fig
    doc = base_doc(size, view_scale)
    doc["camera"].update(eye=[float(x) for x in eye], center=[float(x) for x in center])
    doc["objects"] = [obj]
    return loads_scene(tomli_w.dumps(doc))


def training_scene(size):
    doc = base_doc(size)
    doc["camera"].update(eye=TRAIN_VIEWS[0][0], center=TRAIN_VIEWS[0][1])
    doc["objects"] = [{"mesh": "building"}, {"mesh": "frame", "translate": TRAIN_OFFSET}]
    doc["views"] = [{"eye": [float(x) for x in e], "center": [float(x) for x in c]}
                    for e, c in TRAIN_VIEWS]
    return loads_scene(tomli_w.dumps(doc))


class Drawer:
    """8-bit images of a scene view: real OpenGL (Mesa) or the model."""

    def __init__(self, backend: str):
        self.backend = backend
        if backend == "opengl":
            from model.opengl import render_gl

            self._gl = render_gl

    def __call__(self, scene, view: int = 0, lighting=None) -> np.ndarray:
        if self.backend == "opengl":
            return self._gl(scene, view, lighting)
        lighting = scene.lighting_for(view) if lighting is None else lighting
        return to_uint8(image(prepare(scene, view), lighting))


def covered(scene, view: int = 0) -> np.ndarray:
    """(H, W) pixels some triangle covers (the object, not the background)."""
    frags = prepare(scene, view).frags
    mask = np.zeros(scene.width * scene.height, bool)
    mask[np.asarray(frags.pixel)] = True
    return mask.reshape(scene.height, scene.width)


def with_materials(lighting: Lighting, materials: dict) -> Lighting:
    return Lighting(lighting.lights, {k: materials[k] for k in lighting.materials},
                    lighting.light_model)


# --------------------------------------------------------------------------- the fit
def fit_thesis(draw, size) -> dict:
    """Fit every material's ambient, diffuse, specular, shininess from GL defaults to the
    training images of the thesis constants."""
    truth = training_scene(size)
    targets = [draw(truth, i) / 255.0 for i in range(len(truth.views))]
    t0 = time.perf_counter()
    result = fit(at_defaults(truth, ("ambient", "diffuse", "specular", "shininess")), ALL,
                 targets=targets, outliers=False)
    diag = result.diagnosis
    true = Params(make_state(truth), result.problem.params.groups).start_values()
    rows = [{"parameter": label, "thesis": float(t), "fitted": float(v),
             "stderr": None if not np.isfinite(s) else float(s), "identified": bool(ok)}
            for label, t, v, s, ok in zip(diag.labels, true, result.values, diag.stderr,
                                          diag.identified)]
    sol = result.solution
    return {"materials": dict(result.state.lighting.materials), "rows": rows,
            "status": sol.status, "steps": sol.steps, "seconds": time.perf_counter() - t0,
            "training_rmse_255": [v["rmse_255"] for v in diag.views],
            "saturated_target": [v["saturated_target"] for v in diag.views],
            "unidentified": diag.unidentified, "no_effect": diag.no_effect}


# --------------------------------------------------------------------------- the S study
def saturation(img: np.ndarray, mask: np.ndarray) -> float:
    """Fraction of the object's pixel channels at 255."""
    return float(np.mean(img[mask] == 255))


def light_shares(scene, draw) -> dict:
    """Mean over object pixels (1/255) of the image lit by one part alone: the global ambient
    (no light on), then each GL light alone (global ambient 0); and the full image."""
    lighting = scene.lighting_for(0)
    mask = covered(scene)
    dark = dataclasses.replace(lighting.light_model, ambient=np.array([0, 0, 0, 1], np.float32))
    off = [dataclasses.replace(light, enabled=False) for light in lighting.lights]
    out = {"global ambient": Lighting(tuple(off), lighting.materials, lighting.light_model)}
    for i in range(len(lighting.lights)):
        lights = tuple(lighting.lights[j] if j == i else off[j] for j in range(len(off)))
        out[f"GL_LIGHT{i}"] = Lighting(lights, lighting.materials, dark)
    out["all"] = lighting
    return {k: float(draw(scene, 0, v)[mask].mean()) for k, v in out.items()}


def light_distances(scene) -> list[float]:
    """Median distance (m) from each rig light to the visible vertices of view 0."""
    geometry = prepare(scene, 0)
    lighting = scene.lighting_for(0)
    mv = np.asarray(geometry.modelview)
    out = []
    for light in lighting.lights:
        p = mv @ np.asarray(light.position, np.float64)
        d = np.linalg.norm(np.asarray(geometry.eye_positions) - p[:3] / p[3], axis=1)
        out.append(float(np.median(d)))
    return out


def attenuation_rows(size) -> list[dict]:
    rows = []
    for s in SCALES:
        scene = figure_scene(FIGURES[0], size, s)
        k = float(thesis_attenuation(s))
        dist = light_distances(scene)
        eye_d = float(np.linalg.norm(np.subtract(FIGURES[0][3], FIGURES[0][4])))
        rows.append({"S": s, "atten": k, "claim_holds": k >= 1.0, "light0_factor": 1.0 / k,
                     "light0_distance_from_center": 1.05 * eye_d / s,
                     "median_distance": dist,
                     "lights1_4_factor": [1.0 / (k + k * d) for d in dist[1:]]})
    return rows


# --------------------------------------------------------------------------- pictures
def _thumb(img: np.ndarray, factor: int) -> np.ndarray:
    h, w = img.shape[0] // factor * factor, img.shape[1] // factor * factor
    x = img[:h, :w].astype(np.float64).reshape(h // factor, factor, w // factor, factor, 3)
    return np.rint(x.mean(axis=(1, 3))).astype(np.uint8)


def _png(path: Path, rgb: np.ndarray, colors: int = 192) -> None:
    """A palette PNG (the sheets are flat renders: 192 colors keep them small)."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(rgb).quantize(colors, method=Image.Quantize.MEDIANCUT,
                                  dither=Image.Dither.NONE).save(buf, "PNG", optimize=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(buf.getvalue())


def _label(ax_img: np.ndarray, lines: list[str]) -> np.ndarray:
    from PIL import Image, ImageDraw

    im = Image.fromarray(ax_img)
    d = ImageDraw.Draw(im)
    for k, line in enumerate(lines):
        d.text((3, 2 + 11 * k), line, fill=(255, 255, 255))
    return np.asarray(im)


def contact_sheet(panels: list[tuple[str, np.ndarray, np.ndarray, dict]], path: Path,
                  factor: int, command: str) -> None:
    """Per figure: thesis | fitted | |fitted − thesis| × 10, two figures per sheet row."""
    cells = []
    for fig_id, thesis, fitted, m in panels:
        diff = np.clip(np.abs(fitted.astype(int) - thesis.astype(int)) * 10, 0, 255)
        t, f, dd = (_thumb(x.astype(np.uint8), factor) for x in (thesis, fitted, diff))
        t = _label(t, [f"Fig. {fig_id} thesis"])
        f = _label(f, [f"Fig. {fig_id} fitted", f"RMSE {m['rmse_255']:.2f}/255"])
        dd = _label(dd, ["|diff| x 10"])
        cells.append(np.concatenate([t, f, dd], axis=1))
    h = cells[0].shape[0]
    gap = 4
    if len(cells) % 2:
        cells.append(np.zeros_like(cells[0]))
    rows = [np.concatenate([a, np.full((h, gap, 3), 255, np.uint8), b], axis=1)
            for a, b in zip(cells[::2], cells[1::2])]
    sep = np.full((gap, rows[0].shape[1], 3), 255, np.uint8)
    sheet = np.concatenate([x for r in rows for x in (r, sep)], axis=0)
    foot = np.zeros((14, sheet.shape[1], 3), np.uint8)
    sheet = np.concatenate([sheet, _label(foot, [command])], axis=0)
    _png(path, sheet)


def saturation_strip(size, draw, path: Path, factor: int, command: str) -> None:
    tiles = []
    for s in SCALES:
        scene = figure_scene(FIGURES[0], size, s)
        img = draw(scene).copy()
        mask = covered(scene)
        hot = (img == 255).any(axis=-1) & mask
        img[hot] = (255, 0, 255)
        tiles.append(_label(_thumb(img, factor),
                            [f"S = {s:g}: {saturation(draw(scene), mask):.1%} at 255"]))
    strip = np.concatenate([np.concatenate(tiles, axis=1)], axis=0)
    foot = np.zeros((14, strip.shape[1], 3), np.uint8)
    _png(path, np.concatenate([strip, _label(foot, [command])], axis=0))


# --------------------------------------------------------------------------- tables
def markdown(res: dict) -> str:
    out = ["| figure | " + " | ".join(f"S = {s:g}" for s in SCALES) + " |",
           "|---|" + "---:|" * len(SCALES)]
    for f in res["figures"]:
        out.append(f"| {f['figure']} {f['title']} | " +
                   " | ".join(f"{x:.1%}" for x in f["saturated"]) + " |")
    out += ["", ("| S | atten = k_c | >= 1 (claim)? | GL_LIGHT0 factor 1/k_c | GL_LIGHT0 "
                 "distance from C (m) | median light-surface distance L1..L4 (m) | "
                 "GL_LIGHT1..4 factor 1/(k_c(1+d)) |"), "|---:|---:|---|---:|---:|---|---|"]
    for r in res["attenuation"]:
        out.append(f"| {r['S']:g} | {r['atten']:.3f} | {'yes' if r['claim_holds'] else 'no'} | "
                   f"{r['light0_factor']:.3f} | {r['light0_distance_from_center']:.1f} | "
                   + ", ".join(f"{d:.0f}" for d in r["median_distance"][1:]) + " | "
                   + ", ".join(f"{x:.4f}" for x in r["lights1_4_factor"]) + " |")
    keys = list(res["light_shares"][0]["share"])
    out += ["", "| S | " + " | ".join(keys) + " |", "|---:|" + "---:|" * len(keys)]
    for r in res["light_shares"]:
        out.append(f"| {r['S']:g} | " + " | ".join(f"{r['share'][k]:.1f}" for k in keys) + " |")
    out += ["", "| figure | RMSE (1/255) | pixels off > 2/255 | max diff |", "|---|---:|---:|---:|"]
    for f in res["figures"]:
        m = f["fitted"]
        out.append(f"| {f['figure']} | {m['rmse_255']:.2f} | {m['off_2']:.2%} | {m['max']} |")
    out += ["", "| material | ambient: thesis → fitted | diffuse | specular | shininess |",
            "|---|---|---|---|---|"]
    by = {}
    for r in res["fit"]["rows"]:
        name, field = r["parameter"].split(".")[1:3]
        by.setdefault(name, {}).setdefault(field.split("[")[0], []).append(r)

    def cell(rows):
        t = ", ".join(f"{r['thesis']:.3g}" for r in rows)
        f = ", ".join(f"{r['fitted']:.3g}" for r in rows)
        ses = [r["stderr"] for r in rows]
        se = "not identified" if any(x is None for x in ses) else f"s.e. ≤ {max(ses):.2g}"
        return f"{t} → {f} ({se})"

    for name, fields in by.items():
        out.append(f"| {name} | " + " | ".join(cell(fields[k]) for k in
                                                ("ambient", "diffuse", "specular", "shininess"))
                   + " |")
    return "\n".join(out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--tables", type=Path, metavar="JSON",
                   help="only print the Markdown tables of a JSON this script wrote")
    p.add_argument("--size", nargs=2, type=int, default=[320, 240])
    p.add_argument("--backend", choices=("opengl", "model"), default="opengl")
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "thesis_figures.json")
    p.add_argument("--figures", type=Path, default=ROOT / "docs" / "figures")
    args = p.parse_args(argv)
    if args.tables:
        print(markdown(json.loads(args.tables.read_text())))
        return 0
    size, draw = tuple(args.size), Drawer(args.backend)
    command = "python experiments/thesis_figures.py" + (
        f" --backend {args.backend}" if args.backend != "opengl" else "")
    t0 = time.perf_counter()
    fit = fit_thesis(draw, size)
    print(f"fit: {fit['status']} in {fit['steps']} steps, {fit['seconds']:.0f} s; training "
          f"RMSE {fit['training_rmse_255']}", flush=True)
    figures, panels = [], []
    for fig in FIGURES:
        scene = figure_scene(fig, size)
        mask = covered(scene)
        thesis = draw(scene)
        fitted = draw(scene, 0, with_materials(scene.lighting_for(0), fit["materials"]))
        d = np.abs(fitted.astype(int) - thesis.astype(int))
        m = {"rmse_255": float(np.sqrt(np.mean(d[mask] ** 2))),
             "off_2": float(np.mean(d[mask].max(axis=-1) > 2)), "max": int(d.max())}
        sat = []
        for s in SCALES:
            sc = figure_scene(fig, size, s)
            sat.append(saturation(thesis if s == 1.0 else draw(sc), mask))
        figures.append({"figure": fig[0], "title": fig[1], "eye": fig[3], "center": fig[4],
                        "object": fig[2], "saturated": sat, "fitted": m})
        panels.append((fig[0], thesis, fitted, m))
        print(f"Fig. {fig[0]:5s} saturated {' '.join(f'{x:6.1%}' for x in sat)}  fitted RMSE "
              f"{m['rmse_255']:.2f}/255", flush=True)
    shares = [{"S": s, "share": light_shares(figure_scene(FIGURES[0], size, s), draw)}
              for s in SCALES]
    res = {"size": size, "backend": args.backend, "figures": figures,
           "attenuation": attenuation_rows(size), "light_shares": shares,
           "fit": {k: v for k, v in fit.items() if k != "materials"},
           "seconds": time.perf_counter() - t0}
    factor = 2 if size[0] >= 256 else 1
    contact_sheet(panels, args.figures / "thesis_figures.png", factor, command)
    saturation_strip(size, draw, args.figures / "thesis_saturation.png", factor, command)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=1, default=float) + "\n")
    print(markdown(res))
    print(f"wrote {args.out}, {args.figures / 'thesis_figures.png'}, "
          f"{args.figures / 'thesis_saturation.png'} ({res['seconds']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
