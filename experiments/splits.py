"""Ambient and diffuse: which split of a fitted preset transfers to lights placed otherwise.

    python experiments/splits.py [--materials ...] [--modes display linear] [--render]
        [--size 128] [--spp 256] [--out docs/splits.json]
    python experiments/splits.py --tables [--out docs/splits.json]   # the docs' table
    python experiments/splits.py --noise    # the references' noise floor (view 0 again)

Under the thesis rig (five lights around the eye) N·L is high wherever the camera looks, so
a material's ambient and diffuse trade: the preset library (experiments/preset_library.py)
fits them apart and may put a material's color into ambient. For a diffuse surface the two
are one albedo. Per reference folder of examples/references this fits, as `calib fit` does
(start scan, LM, outliers, diagnosis; every material's ambient, diffuse, specular and
shininess, the exposure held at the reference's), two splits:

- free  ambient and diffuse apart, as the preset library fits them;
- tied  one color for both (`--tie 'materials.(*).{ambient,diffuse}'`);

and judges both on the folder's held-out views (the thesis rig) and on a held-out rig: the
same objects, material and six cameras rendered by Mitsuba under the thesis rig's light
moved: two world-fixed point lights, a key from the side and above and a weak fill low on the
other side (LIGHTS; together about the rig's diffuse at the folder's center), and the rig's
environment (the light model's ambient plus the five lights' ambient there). Those references
are rendered once (`--render`, or when missing) into examples/references/heldout_rig/<folder>/
(viewN.png, 16-bit linear; maskN.png; viewN_srgb.png; scene.toml; index heldout_rig.json) by
experiments/references.py's own passes, masks and storage, and exposed by the folders' own rule
(experiments/reference_exposure.py: the brightest 1/3-stop camera exposure k_h at which at most
1% of the counted display values are 255).

The held-out rig's GL scene has the lights Mitsuba has, as the thesis rig's are converted
(experiments/mitsuba_scene.rig_lights): light k with the rig's colors times its gain g_k,
positional, quadratic attenuation 1/D_k² (so it falls off as the point light does, and at the
folder's center matches it), no ambient; the light model's ambient the environment. With
`--modes linear` the fits and the held-out scene draw with `framebuffer_srgb = true` too
(experiments/preset_library.py's linear mode: lighting in linear light). A fitted
preset reproduces the reference at the folder's camera exposure k_t, so every GL light value
of the held-out scene (and the light model's ambient) is multiplied by k_h / k_t: the same
gain the preset was fitted at. Errors are the project's (calib.results.errors: mean ΔE00 and
the highlight's, the reference's brightest 5% of counted pixels) of GL's 8-bit frame against
the reference's display values, over counted pixels, all six cameras of the held-out rig.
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
sys.path.insert(0, str(Path(__file__).resolve().parent))

import mitsuba_scene as ms  # noqa: E402
import preset_library as lib  # noqa: E402
import reference_exposure as rx  # noqa: E402
import reference_folders as folders  # noqa: E402
import references as refs  # noqa: E402
from calib import DEFAULT_FREE, fit, make_state  # noqa: E402
from calib.problem.params import State  # noqa: E402
from calib.problem.targets import load_target  # noqa: E402
from calib.results.errors import image_errors, summary  # noqa: E402
from calib.results.images import view_image  # noqa: E402
from calib.tables.numbers import f32_float  # noqa: E402
from model.presets import preset  # noqa: E402
from model.render import prepare  # noqa: E402
from model.state import Lighting  # noqa: E402

REFS = ROOT / "examples" / "references"
HELD = REFS / "heldout_rig"
INDEX = HELD / "heldout_rig.json"
MATERIALS = folders.TRIO_MATERIALS
LIGHTS = ((90.0, 50.0, 10.0, 1.0),     # (azimuth from +z toward +x, elevation) in degrees,
          (250.0, 15.0, 10.0, 0.35))   # distance from the center in m, gain on the rig's colors
SPLITS = {"free": (), "tied": ("materials.(*).{ambient,diffuse}",)}
SEED = 2024
COMMAND = "python experiments/splits.py"


# ----------------------------------------------------------------------------- the held-out rig
def rig_colors(name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(diffuse, specular, environment) (3,): the thesis rig's light colors and its
    environment radiance for folder `name`'s cameras (mitsuba_scene.rig_lights: the light
    model's ambient plus the five lights' ambient, attenuated, at the center)."""
    rig, view = preset("rigs", "thesis"), folders.views_of(name)[0]
    _, environment = ms.rig_lights(view["eye"], view["center"])
    return (np.asarray(rig["diffuse"][:3], np.float64),
            np.asarray(rig["specular"][:3], np.float64), environment)


def light_positions(center) -> list[np.ndarray]:
    """(3,) world position of each of LIGHTS about `center`."""
    out = []
    for az, el, dist, _ in LIGHTS:
        a, e = np.radians(az), np.radians(el)
        out.append(np.asarray(center, np.float64) + dist * np.array(
            [np.cos(e) * np.sin(a), np.sin(e), np.cos(e) * np.cos(a)]))
    return out


def mitsuba_lighting(name: str) -> tuple[list[dict], np.ndarray]:
    """Folder `name`'s held-out rig in mitsuba_scene.rig_lights' form: light k's intensity π
    · diffuse · g_k · D_k² (its GL twin's radiance on a Lambertian surface facing it at the
    center), the environment the thesis rig's (rig_colors)."""
    diffuse, _, ambient = rig_colors(name)
    lights = [dict(position=p, intensity=np.pi * diffuse * g * d * d, distance=d,
                   attenuation=1.0)
              for p, (_, _, d, g) in zip(light_positions(folders.FOLDERS[name]["center"]), LIGHTS)]
    return lights, ambient


def gl_lighting(name: str, gain: float) -> list[str]:
    """The scene file's lines for folder `name`'s held-out rig, every light value times
    `gain` (k_h/k_t)."""
    diffuse, specular, ambient = rig_colors(name)
    center = folders.FOLDERS[name]["center"]
    rgba = lambda c: folders._toml([round(float(x), 6) for x in c] + [1.0])
    lines = ["[light_model]", 'preset = "thesis"', f"ambient = {rgba(gain * ambient)}", ""]
    for p, (_, _, d, g) in zip(light_positions(center), LIGHTS):
        where = folders._toml([round(float(x), 4) for x in p] + [1.0])
        lines += ["[[lights]]", f"position = {where}", 'frame = "world"',
                  "ambient = [0.0, 0.0, 0.0, 1.0]", f"diffuse = {rgba(gain * g * diffuse)}",
                  f"specular = {rgba(gain * g * specular)}",
                  "constant_attenuation = 0.0", "linear_attenuation = 0.0",
                  f"quadratic_attenuation = {1.0 / (d * d)!r}", ""]
    return lines


def held_scene_text(name: str, size: int, exposure: float, gain: float) -> str:
    """scene.toml of the held-out rig's folder `name` (reference_folders.scene_toml, lit by it)."""
    return folders.scene_toml(name, size, exposure, gl_lighting(name, gain),
                           by="experiments/splits.py", index="heldout_rig.json")


def render_folder(mi, name: str, size: int, spp: int, camera_exposure: float) -> dict:
    """Render, mask, store and expose folder `name` under the held-out rig (as references.py's
    run_folder does under the thesis rig); its heldout_rig.json entry. `camera_exposure`: the
    thesis-rig folder's k_t."""
    t0 = time.perf_counter()
    out = HELD / name
    out.mkdir(parents=True, exist_ok=True)
    scenes = refs.folder_scenes(mi, name, size, n_lights=len(LIGHTS))
    lighting = mitsuba_lighting(name)
    scene = folders.gl_scene(held_scene_text(name, size, 1.0, 1.0), out)
    rendered, entries = [], []
    for i, view in enumerate(folders.views_of(name)):
        r = refs.render_view(mi, scenes, view, size, spp, SEED + i, lighting)
        counted, counts = refs.masks(r, prepare(scene, i).frags.coverage())
        rendered.append((r, counted))
        entries.append(dict(view=i, eye=view["eye"], seed=SEED + i, spp=spp, mask=counts,
                            seconds=round(r["seconds"], 2)))
        print(f"  {name} view {i}: {r['seconds']:.1f} s, counted {counts['counted']}, shadow "
              f"-{counts['removed_shadow']}", flush=True)
    values = np.concatenate([r["rgb"][c].ravel() for r, c in rendered])
    scale = refs.exposure_for(values)
    for e, s in zip(entries, refs.write_folder(mi, out, rendered, scale)):
        e.update(s)
    entry = dict(storage_scale=scale, thesis_camera_exposure=camera_exposure, size=size,
                 lights=[dict(position=l["position"].round(4).tolist(),
                              intensity=l["intensity"].round(5).tolist(), distance=l["distance"])
                         for l in lighting[0]],
                 environment_radiance=lighting[1].tolist(), views=entries)
    text = lambda e: held_scene_text(name, size, e, e / scale / camera_exposure)
    entry = rx.expose_written(out, entry, text)
    entry["gl_gain"] = entry["camera_exposure"] / camera_exposure
    entry["seconds"] = round(time.perf_counter() - t0, 1)
    return entry


def render_all(names, size: int, spp: int) -> None:
    """The held-out rig's folders `names`, rendered and written with their index."""
    import mitsuba_variant

    mi, variant = mitsuba_variant.select_variant("auto")
    thesis = json.loads((REFS / "references.json").read_text())["folders"]
    index = json.loads(INDEX.read_text()) if INDEX.exists() else {"folders": {}}
    for name in names:
        index["folders"][name] = render_folder(mi, name, size, spp,
                                               thesis[name]["camera_exposure"])
        print(f"{name}: {index['folders'][name]['seconds']} s, camera exposure "
              f"{index['folders'][name]['camera_exposure']:.4g}", flush=True)
    index.update(generator=f"{COMMAND} --render", variant=variant, mitsuba=mi.__version__,
                 lights=[dict(azimuth_deg=a, elevation_deg=e, distance=d, gain=g)
                         for a, e, d, g in LIGHTS], encoding=folders.ENCODING)
    INDEX.write_text(json.dumps(index, indent=1) + "\n")


def noise(names, view: int = 0) -> dict:
    """{folder: mean ΔE00 over view `view`'s counted pixels between its stored reference and
    the same view rendered again with another seed (as stored: the 16-bit rounding, the
    folder's exposure)}: the Monte Carlo noise floor of the held-out rig's errors."""
    import imageio.v3 as iio
    import mitsuba_variant

    from calib.results.errors import delta_e
    from calib.tables.io import read_png16
    from reference_materials import linear_to_srgb

    mi, _ = mitsuba_variant.select_variant("auto")
    index = json.loads(INDEX.read_text())["folders"]
    out = {}
    for name in names:
        e, size = index[name], index[name]["size"]
        r = refs.render_view(mi, refs.folder_scenes(mi, name, size, n_lights=len(LIGHTS)),
                             folders.views_of(name)[view], size, e["views"][view]["spp"],
                             SEED + 100 + view, mitsuba_lighting(name))
        again = np.rint(np.clip(r["rgb"] / e["storage_scale"], 0, 1) * 65535) / 65535
        stored = read_png16(HELD / name / f"view{view}.png") / 65535.0
        counted = iio.imread(HELD / name / f"mask{view}.png") > 0
        shown = [np.rint(255 * linear_to_srgb(np.minimum(e["view_exposure"] * x, 1.0)))[counted]
                 / 255 for x in (stored, again)]
        out[name] = float(delta_e(*shown).mean())
        print(f"  {name} view {view}: noise ΔE00 {out[name]:.3f}", flush=True)
    return out


# ----------------------------------------------------------------------------- fits and scores
def with_materials(state: State, materials: dict) -> State:
    """`state` with its materials replaced by `materials` (name -> model Material)."""
    lighting = Lighting(state.lighting.lights, {**state.lighting.materials, **materials},
                        state.lighting.light_model)
    return State(lighting, state.rig, state.views, state.first_light)


def rig_errors(name: str, materials: dict, mode: str = "display") -> dict:
    """Image errors of `materials` drawn by GL (as `mode` draws: preset_library.MODES) under
    the held-out rig of folder `name`, every view, against its references
    (calib.results.errors.summary over the views)."""
    scene = lib.mode_scene(HELD / name, mode)
    state = with_materials(make_state(scene), materials)
    views = []
    for i in range(len(scene.views)):
        image, covered = view_image(scene, i, state)
        target = load_target(scene, i)
        views.append(image_errors(image, target.display(float(state.views[i].exposure)),
                                  target.counted, covered))
    return summary(views)


def split_row(name: str, split: str, mode: str = "display") -> dict:
    """Folder `name` fitted with `split` (SPLITS), drawn as `mode` draws (display or linear),
    and judged: its fitted colors, its errors on the thesis rig's held-out views and on the
    held-out rig."""
    t0 = time.perf_counter()
    scene = lib.mode_scene(REFS / name, mode)
    result = fit(scene, DEFAULT_FREE, SPLITS[split])
    wall = time.perf_counter() - t0
    materials = result.state.lighting.materials
    values = {m: {f: [f32_float(x) for x in np.asarray(getattr(v, f))[:3]]
                  for f in ("ambient", "diffuse", "specular")}
              | {"shininess": f32_float(np.asarray(v.shininess))}
              for m, v in materials.items()}
    return dict(folder=name, mode=mode, split=split, tie=list(SPLITS[split]),
                status=result.solution.status,
                wall_s=round(wall, 1), values=values, flat_profile=result.diagnosis.flat,
                fit_errors=summary(result.diagnosis.views),
                holdout_errors=summary(list(result.holdout.values())),
                rig_errors=rig_errors(name, materials, mode))


def tables(rows: list) -> str:
    """The docs' table of the study's rows."""
    rgb = lambda c: "(" + ", ".join(f"{x:.3f}" for x in c) + ")"
    lines = ["| material | lighting | split | ambient | diffuse | thesis rig, held-out views: "
             "mean (highlight) | held-out rig: mean (highlight) |", "|---|---|---|---|---|---|---|"]
    errors = lambda e: f"{e['delta_e_mean']:.2f} ({e['delta_e_highlight']:.2f})"
    for r in rows:
        (v,) = r["values"].values()
        cells = [r["folder"], r["mode"], r["split"], rgb(v["ambient"]), rgb(v["diffuse"]),
                 errors(r["holdout_errors"]), errors(r["rig_errors"])]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--materials", nargs="+", choices=MATERIALS, default=list(MATERIALS))
    ap.add_argument("--modes", nargs="+", choices=("display", "linear"), default=["display"],
                    help="display: the thesis' renderer (the library's pbr_ presets); linear: "
                    "framebuffer_srgb (pbr_linear_)")
    ap.add_argument("--render", action="store_true", help="render the held-out rig's "
                    "references again (they are rendered anyway where missing)")
    ap.add_argument("--size", type=int, default=128, help="held-out rig render size")
    ap.add_argument("--spp", type=int, default=256, help="camera samples per pixel of the "
                    "environment pass, as references.py's --spp")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "splits.json")
    ap.add_argument("--tables", action="store_true", help="print the table of --out")
    ap.add_argument("--noise", action="store_true", help="fit nothing: render view 0 of each "
                    "held-out rig folder again with another seed and record, in --out, its "
                    "mean ΔE00 to the stored one")
    a = ap.parse_args(argv)
    if a.noise:
        record = json.loads(a.out.read_text())
        record["noise_delta_e_view0"] = {**record.get("noise_delta_e_view0", {}),
                                         **noise(a.materials)}
        a.out.write_text(json.dumps(record, indent=1) + "\n")
        return 0
    if a.tables:
        print(tables(json.loads(a.out.read_text())["rows"]))
        return 0
    t0 = time.perf_counter()
    missing = [n for n in a.materials if a.render or not (HELD / n / "scene.toml").exists()]
    if missing:
        render_all(missing, a.size, a.spp)
    rendered = time.perf_counter() - t0
    rows = []
    for mode in a.modes:
        for name in a.materials:
            for split in SPLITS:
                rows.append(split_row(name, split, mode))
                r = rows[-1]
                print(f"  {name:18s} {mode:8s} {split:5s} {r['wall_s']:5.1f} s {r['status']}: "
                      f"held-out views {r['holdout_errors']['delta_e_mean']:.2f}, held-out rig "
                      f"{r['rig_errors']['delta_e_mean']:.2f} "
                      f"(highlight {r['rig_errors']['delta_e_highlight']:.2f})", flush=True)
    old = json.loads(a.out.read_text()).get("rows", []) if a.out.exists() else []
    done = {(r["folder"], r["mode"]) for r in rows}
    keep = [r for r in old if (r["folder"], r["mode"]) not in done]
    order = {n: i for i, n in enumerate(MATERIALS)}
    rows = sorted(keep + rows, key=lambda r: (r["mode"] != "display", order[r["folder"]],
                                              list(SPLITS).index(r["split"])))
    record = json.loads(a.out.read_text()) if a.out.exists() else {}
    record.update(command=COMMAND, render_s=round(rendered, 1),
                  total_s=round(time.perf_counter() - t0, 1), rows=rows)
    a.out.write_text(json.dumps(record, indent=1) + "\n")
    print(tables(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
