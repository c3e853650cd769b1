"""What GL's ambient term cannot draw: a coat's reflection of its surroundings.

OpenGL's ambient term is one color per material, the same from every direction. The
references stand a constant environment in for it, and a coated material (a rough dielectric
over the diffuse base, experiments/reference_materials.py) reflects that environment more at
grazing angles, by Fresnel's law, and lets less of it through to the base. So the light it
sends back from the environment varies over the surface and whitens toward the silhouettes
and on faces seen edge-on. On lacquered wood (GGX α = 0.1 over a dark, saturated albedo) that
is large; on pale, rough concrete it is small.

Per untextured twin (`<material>_plain`: one albedo, so that the texture plays no part):

1. The environment pass alone is rendered again, twice with other seeds (Mitsuba, the
   reference's own scene, passes and samples: experiments/mitsuba_scene.py). The two differ
   by noise only; their mean, E, is the environment's share of each pixel.
2. A counterfactual target replaces that share by its mean response over every counted pixel
   of every view (per channel, times each view's environment radiance): L − E + C · ambient.
   That is what a view-independent ambient term can draw at best. ΔE00 between the reference
   and this target is the cost of the replacement alone (the swap of one render's E for the
   other's, beside it, is the noise floor).
3. The twin is fitted to both targets as the decomposition fits it (experiments/
   decomposition.py: Gouraud and per fragment; and per fragment with the rig's specular
   fitted too, the best mode found for wood_plain), and judged on the held-out views.

    pip install -e '.[references]'     # Mitsuba 3 (libllvm19 for llvm_ad_rgb, else scalar_rgb)
    python experiments/coat_ambient.py [--twins masonry_plain concrete_plain wood_plain]
                                       [--spp 256] [--out docs/coat_ambient.json]
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "experiments"))

import mitsuba_scene as ms  # noqa: E402
import mitsuba_variant  # noqa: E402
import preset_library as lib  # noqa: E402
import reference_folders as folders  # noqa: E402
import references as refs  # noqa: E402
from calib import DEFAULT_FREE, fit  # noqa: E402
from calib.problem.color import linear_to_srgb  # noqa: E402
from calib.problem.targets import load_target  # noqa: E402
from calib.results.errors import delta_e, summary  # noqa: E402
from calib.results.record import now  # noqa: E402
from decomposition import TWINS  # noqa: E402

# (name, `[render]` keys, free patterns): the twin's fits, as experiments/decomposition.py
# fits it (preset, per_fragment) and per fragment with the rig's specular too
FITS = [("gouraud", None, list(DEFAULT_FREE)),
        ("per_fragment", {"shade_model": "phong"}, list(DEFAULT_FREE)),
        ("per_fragment_rig_specular", {"shade_model": "phong"},
         list(DEFAULT_FREE) + ["rig.specular"])]
SEEDS = (5000, 6000)   # the environment passes' seeds (per view + i); the set used 16 seed + 5


def environment(mi, name: str, size: int, spp: int) -> np.ndarray:
    """(2, views, H, W, 3): folder `name`'s environment pass, each view rendered twice (SEEDS),
    as the reference renders it (the rig's environment radiance for the view's camera)."""
    scenes = refs.folder_scenes(mi, name, size)
    out = []
    for seed in SEEDS:
        passes = []
        for i, view in enumerate(folders.views_of(name)):
            lights, ambient = ms.rig_lights(view["eye"], view["center"])
            ms.place_lights(mi, scenes, lights, ambient)
            passes.append(ms.render_pass(mi, scenes["env"], view, size, spp, seed + i,
                                         True)[..., :3])
        out.append(passes)
    return np.array(out)


def display(radiance: np.ndarray, k: float) -> np.ndarray:
    """sRGB display values of linear radiance at camera exposure k (clipped to white)."""
    return np.asarray(linear_to_srgb(np.clip(k * radiance, 0.0, 1.0)))


def counterfactual(mi, name: str, env: np.ndarray, index: dict, into: Path) -> dict:
    """Write folder `name` with the environment's share of each pixel made constant into
    `into` (scene.toml and masks as they are, viewN.png the new targets); and return the
    environment's response (per unit radiance) over the counted pixels, and ΔE00 of the
    reference against the new targets and against the other render's environment (noise)."""
    entry, src = index[name], lib.REFS / name
    s, k = entry["storage_scale"], entry["camera_exposure"]
    ambient = np.array([v["environment_radiance"][0] for v in entry["views"]])
    scene = lib.mode_scene(src, "display")
    targets = [load_target(scene, i) for i in range(len(scene.views))]
    mean_env = env.mean(axis=0)
    response = np.concatenate([(mean_env[i] / ambient[i])[t.counted]
                               for i, t in enumerate(targets)])
    constant = response.mean(axis=0)
    into.mkdir(parents=True, exist_ok=True)
    for p in src.iterdir():
        if p.name == "scene.toml" or p.name.startswith("mask"):
            shutil.copy(p, into / p.name)
    replaced, noise, held = [], [], []
    for i, t in enumerate(targets):
        radiance = np.asarray(t.values, np.float64) * s
        new = radiance - mean_env[i] + constant * ambient[i]
        swapped = radiance - env[0, i] + env[1, i]
        shown, c = display(radiance, k), t.counted
        replaced.append(delta_e(display(new, k)[c], shown[c]))
        noise.append(delta_e(display(swapped, k)[c], shown[c]))
        held.append(scene.views[i].holdout)
        ms.write_png16(mi, into / f"view{i}.png", np.round(65535 * np.clip(new / s, 0, 1)))
    return {"albedo": entry["albedo"], "response_mean": constant.tolist(),
            "response_p5": np.percentile(response, 5, axis=0).tolist(),
            "response_p95": np.percentile(response, 95, axis=0).tolist(),
            "delta_e_constant": float(np.concatenate(replaced).mean()),
            "delta_e_constant_held_out": float(np.concatenate(
                [d for d, h in zip(replaced, held) if h]).mean()),
            "delta_e_noise": float(np.concatenate(noise).mean())}


def fits(folder: Path) -> dict:
    """{FITS name: held-out mean and highlight ΔE00} of the twin in `folder`."""
    out = {}
    for label, render, free in FITS:
        r = fit(lib.mode_scene(folder, "display", render), free)
        h = summary(list(r.holdout.values()))
        out[label] = {"status": r.solution.status, "delta_e_mean": h["delta_e_mean"],
                      "delta_e_highlight": h["delta_e_highlight"]}
    return out


def markdown(rows: list) -> str:
    both = lambda e: f"{e['delta_e_mean']:.2f} / {e['delta_e_highlight']:.2f}"
    lines = ["| twin | environment response, mean (p5–p95), blue | reference → constant "
             "(held-out) | noise | " + " | ".join(f"{n}: reference → constant"
                                                   for n, _, _ in FITS) + " |",
             "|---|---:|---:|---:|" + "---:|" * len(FITS)]
    for r in rows:
        c = r["counterfactual"]
        lines.append(
            f"| {r['twin']} | {c['response_mean'][2]:.3f} ({c['response_p5'][2]:.3f}–"
            f"{c['response_p95'][2]:.3f}) | {c['delta_e_constant']:.2f} "
            f"({c['delta_e_constant_held_out']:.2f}) | {c['delta_e_noise']:.2f} | "
            + " | ".join(f"{both(r['reference'][n])} → {both(r['constant'][n])}"
                         for n, _, _ in FITS) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--twins", nargs="+", default=list(TWINS), choices=list(TWINS))
    ap.add_argument("--spp", type=int, default=256)
    ap.add_argument("--variant", default="auto", choices=("auto", "llvm_ad_rgb", "scalar_rgb"))
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "coat_ambient.json")
    ap.add_argument("--tables", type=Path, help="print the table of a JSON this script wrote")
    a = ap.parse_args(argv)
    if a.tables:
        print(markdown(json.loads(a.tables.read_text())["rows"]))
        return 0
    mi, variant = mitsuba_variant.select_variant(a.variant)
    index = json.loads((lib.REFS / "references.json").read_text())
    t0, rows = time.perf_counter(), []
    with tempfile.TemporaryDirectory() as tmp:
        for name in a.twins:
            env = environment(mi, name, index["size"], a.spp)
            made = Path(tmp) / name
            row = {"twin": name,
                   "counterfactual": counterfactual(mi, name, env, index["folders"], made),
                   "reference": fits(lib.REFS / name), "constant": fits(made)}
            rows.append(row)
            print(markdown([row]).splitlines()[-1], flush=True)
    a.out.write_text(json.dumps({"command": "python experiments/coat_ambient.py",
                                 "date": now(), "variant": variant, "spp": a.spp,
                                 "seeds": list(SEEDS), "seconds": time.perf_counter() - t0,
                                 "rows": rows}, indent=1) + "\n")
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
