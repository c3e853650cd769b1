"""Photos under known lights: held-out error against the number of shots fitted jointly.

    python experiments/light_stage.py --flat --out /tmp/photos_flat     # the control set
    python experiments/photo_study.py [--flat /tmp/photos_flat] [--no-write]

examples/photos (experiments/light_stage.py: one camera, a sphere and a box of one textured
gray material, one directional light at a known direction per shot) fitted as `calib fit`
fits it, the material's diffuse, specular and shininess free (the lights carry no ambient,
so a material ambient has nothing to show), on the first 1, 2, 4 and 8 of the 8 fitted shots;
every fit is scored on the same 4 held-out shots, with the fitted values only and with each
held-out shot's own light intensity fitted (`nuisance=["views[*].lights[0].diffuse"]`).
Beside them, for what is left in the error: each of the 8 fitted shots alone (the one-photo
fit's spread), the 8 shots with GL lighting in linear light (`framebuffer_srgb`), the 8 shots
compared as display images (the sRGB previews, `encoding = "display"`: a camera whose
response is taken as the display's), the 8 shots with every light direction in the scene file
turned by 2° (a chrome ball's error), and the 8 shots of the same set rendered without the
texture (`--flat`), with Gouraud and with per-pixel (`phong`) lighting. Prints the table and writes it into docs/benchmarks.md ("Photos under
known lights") and the figures into docs/photo_study.json.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import re
import sys
import textwrap
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from calib import fit  # noqa: E402
from calib.results.errors import summary  # noqa: E402
from model import load_scene  # noqa: E402

FREE = ("materials.*.diffuse", "materials.*.specular", "materials.*.shininess")
NUISANCE = ("views[*].lights[0].diffuse",)
COUNTS = (1, 2, 4, 8)
SECTION = "## Photos under known lights"
TURN_DEG = 2.0        # the light-direction error of a chrome ball about 50 pixels across


def turned_lights(scene, degrees: float = TURN_DEG, seed: int = 0):
    """The scene with every view's light direction turned by `degrees` about a random axis
    perpendicular to it (fixed seed): what a measured direction's error does to the fit."""
    import jax.numpy as jnp

    rng = np.random.default_rng(seed)
    views = []
    for v in scene.views:
        p = np.asarray(v.lights[0]["position"], float)
        d = p[:3] / np.linalg.norm(p[:3])
        axis = np.cross(d, rng.normal(size=3))
        axis /= np.linalg.norm(axis)
        t = np.radians(degrees)
        turned = d * np.cos(t) + np.cross(axis, d) * np.sin(t)
        light = dict(v.lights[0], position=jnp.asarray([*turned, 0.0], jnp.float32))
        views.append(dataclasses.replace(v, lights=(light, *v.lights[1:])))
    return dataclasses.replace(scene, views=tuple(views))


def subset(scene, fitted: list[int], display: bool = False):
    """The scene with only views `fitted` fitted, the held-out views kept, the other fitted
    views dropped; with `display`, every target its sRGB preview compared as a display image."""
    views = [v for i, v in enumerate(scene.views) if i in fitted or v.holdout]
    if display:
        views = [dataclasses.replace(v, target=v.target.with_name(v.target.stem + "_srgb.png"),
                                     encoding="display", exposure=1.0) for v in views]
    return dataclasses.replace(scene, views=tuple(views))


def run(scene, label: str, fitted: list[int], **kw) -> dict:
    """One fit: its label, the shots fitted, status, seconds, fitted and held-out errors (the
    held-out ones both ways) and the fitted material."""
    t0 = time.perf_counter()
    result = fit(subset(scene, fitted, kw.pop("display", False)), FREE, nuisance=NUISANCE, **kw)
    seconds = time.perf_counter() - t0
    held = summary(list(result.holdout.values()))
    own = summary([n.errors for n in result.holdout_nuisance.values()])
    row = dict(label=label, fitted=fitted, status=result.solution.status, seconds=seconds,
               fitted_errors=summary(result.diagnosis.views), held_out=held,
               held_out_nuisance=own,
               values={k: round(float(v), 4) for k, v in zip(result.diagnosis.labels,
                                                              result.values)})
    print(f"{label:34s} {row['status']:10s} {seconds:6.1f} s  fitted ΔE00 "
          f"{row['fitted_errors']['delta_e_mean']:5.2f}  held out {held['delta_e_mean']:5.2f} "
          f"(highlight {held['delta_e_highlight']:5.2f}; own intensity "
          f"{own['delta_e_mean']:5.2f})", flush=True)
    return row


def table(rows: list[dict]) -> str:
    head = ("| fit | shots fitted | status | fit (s) | ΔE00 fitted | ΔE00 held out | highlight "
            "ΔE00 held out | ΔE00 held out, own intensity |\n|---|---|---|---:|---:|---:|---:|---:|")
    body = [f"| {r['label']} | {', '.join(map(str, r['fitted']))} | {r['status']} | "
            f"{r['seconds']:.1f} | {r['fitted_errors']['delta_e_mean']:.2f} | "
            f"{r['held_out']['delta_e_mean']:.2f} | {r['held_out']['delta_e_highlight']:.2f} | "
            f"{r['held_out_nuisance']['delta_e_mean']:.2f} |" for r in rows]
    return "\n".join([head, *body])


def write_section(text: str) -> None:
    """Put `text` into docs/benchmarks.md as the section SECTION (replaced if present)."""
    path = ROOT / "docs" / "benchmarks.md"
    doc = path.read_text()
    pattern = re.compile(rf"^{re.escape(SECTION)}\n.*?(?=^## |\Z)", re.S | re.M)
    doc = pattern.sub(lambda _: text, doc) if pattern.search(doc) else doc.rstrip() + "\n\n" + text
    path.write_text(doc)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--photos", type=Path, default=ROOT / "examples" / "photos")
    ap.add_argument("--flat", type=Path, help="the untextured control set (light_stage.py "
                    "--flat --out DIR); left out if not given")
    ap.add_argument("--no-write", action="store_true", help="print only")
    args = ap.parse_args(argv)
    scene = load_scene(args.photos / "scene.toml")
    order = [i for i, v in enumerate(scene.views) if not v.holdout]
    rows = [run(scene, f"{n} shot{'s' * (n > 1)} jointly", order[:n]) for n in COUNTS]
    singles = [run(scene, f"shot {i} alone", [i]) for i in order[1:]]
    extra = [run(dataclasses.replace(scene, framebuffer_srgb=True), "8 shots, linear light",
                 order),
             run(scene, "8 shots, display targets", order, display=True),
             run(turned_lights(scene), f"8 shots, lights off by {TURN_DEG:g}°", order)]
    if args.flat:
        flat = load_scene(args.flat / "scene.toml")
        extra += [run(flat, "8 shots, untextured control", order),
                  run(dataclasses.replace(flat, shade_model="phong"),
                      "8 shots, untextured, per-pixel lighting", order)]
    every = [rows[0], *singles]
    held = [r["held_out"]["delta_e_mean"] for r in every]
    spread = (f"One shot alone, each of the 8 in turn: held-out ΔE00 {min(held):.2f}..."
              f"{max(held):.2f}, mean {sum(held) / len(held):.2f}.")
    print(spread)
    doc = "\n".join([
        SECTION, "", "    python experiments/light_stage.py --flat --out /tmp/photos_flat",
        "    python experiments/photo_study.py --flat /tmp/photos_flat", "", textwrap.fill(
        "examples/photos ([photos.md](photos.md): rendered by Mitsuba 3 as a light stage "
        "would photograph, one camera, a sphere and a box of one textured gray material, one "
        "known directional light per shot, 128²) fitted jointly on the first 1, 2, 4 and 8 "
        "of its 8 fitted shots, the material's diffuse, specular and shininess free, and "
        "scored on the same 4 held-out shots: with the fitted values, and with each held-out "
        "shot's own light intensity fitted (`--nuisance 'views[*].lights[0].diffuse'`). "
        "*highlight* is the held-out targets' brightest 5% (calib.results.errors). *fit* is "
        "the whole `calib.fit` call, compilation included (the first fit compiles more). "
        "Below the line: the 8 shots with lighting in linear light, compared as display "
        "images (the sRGB previews), with the scene file's light directions turned by "
        f"{TURN_DEG:g}°, and rendered without the texture (Gouraud, then per-pixel "
        "lighting). Figures in docs/photo_study.json.", 95), "",
        table(rows), "|  |  |  |  |  |  |  |  |", table(extra).split("\n", 2)[2], "",
        spread, ""])
    print(doc)
    if not args.no_write:
        write_section(doc)
        (ROOT / "docs" / "photo_study.json").write_text(json.dumps(
            dict(rows=rows, singles=singles, extra=extra), indent=1) + "\n")


if __name__ == "__main__":
    main()
