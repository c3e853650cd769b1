"""A physically based reference set rendered with Mitsuba 3: targets OpenGL did not draw.

    pip install -e '.[references]'        # mitsuba; apt-get install libllvm19 for llvm_ad_rgb
    python experiments/references.py [--out examples/references] [--only NAME ...]
        [--spp 256] [--size 256] [--variant auto|llvm_ad_rgb|scalar_rgb]
    python experiments/references.py --expose-only [--only NAME ...]   # no Mitsuba needed

Folders: six materials (masonry, concrete, aluminum_polished, aluminum_brushed, wood, steel)
on one geometry, a sphere, a box and a cylinder standing apart, seen by the same six cameras
(4 fitted, 2 held out); and the thesis' `building` and `frame` structures, six views each.
The untextured twins masonry_plain, concrete_plain, wood_plain are those textured folders
but for the albedo: one constant, the texture's mean (reference_materials.plain_twin).
Direct illumination only (Mitsuba's `direct` integrator: OpenGL has no interreflection)
from point lights at the thesis rig's five positions and a constant environment standing in
for GL's ambient (experiments/mitsuba_scene.py says how they are scaled).

Each folder gets scene.toml (the GL-side scene: the project's coarse shapes, thesis presets,
views with target, mask, encoding = "linear", exposure, holdout), viewN.png (16-bit linear
RGB, L / s, s the folder's storage scale), viewN_srgb.png (8-bit, the view as the fit shows
it: sRGB(clip(exposure · stored)), to look at) and maskN.png (255 =
counted: inside the 1-pixel-eroded silhouette of one object, lit by every rig light that
faces it, and, in the trio, not darkened by more than 1/255 by environment that another
object hides). references.json records materials, sources, lights, times, clipping and
masks; tiny/ holds a 32x32 render for tests/test_references_render.py. Every view is
checked against the project's rasterizer of scene.toml (coverage IoU, every counted pixel
covered by the GL mesh).

The views' exposure is s · k, k the folder's camera exposure (experiments/reference_exposure:
the brightest 1/3-stop step <= 1 at which at most 1% of the counted display values are 255),
chosen from the stored 16-bit targets; `--expose-only` chooses it again for committed folders
and rewrites their scene.toml, sRGB copies and references.json entries without rendering.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from scipy import ndimage

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import mitsuba_scene as ms  # noqa: E402
import mitsuba_variant  # noqa: E402
import reference_exposure as rx  # noqa: E402
import reference_materials as rm  # noqa: E402
from model.render import prepare  # noqa: E402
from reference_folders import (ENCODING, FOLDERS, GL_PRESET, gl_scene, parts_of,  # noqa: E402
                               scene_toml, views_of)

SEED = 1997
SPP = 256

# ----------------------------------------------------------------------------- one view
ENV_OCCLUSION = 1 / 255   # environment hidden by other objects changes the pixel's sRGB by
# more than this: OpenGL's ambient is never occluded


def render_view(mi, scenes: dict, view: dict, size: int, spp: int, seed: int,
                lighting=None) -> dict:
    """Render one view: linear radiance rgb (H, W, 3), coverage alpha (H, W), first hits, the
    shadow test under its lights and (trio) the environment-occlusion test (H, W) bool:
    the environment that other objects hide (the pixel's object rendered alone with the same
    samples, at spp / 4, minus the full scene) would raise the pixel's sRGB by more than
    ENV_OCCLUSION in some channel; returns them with the lights and the seconds. The lights
    are the thesis rig's for the view's camera (mitsuba_scene.rig_lights), or `lighting`:
    (lights, environment radiance) in that form, one light per scene of scenes["lights"]."""
    t0 = time.perf_counter()
    lights, ambient = lighting or ms.rig_lights(view["eye"], view["center"])
    ms.place_lights(mi, scenes, lights, ambient)
    rgb, alpha, env, alone = ms.render_passes(mi, scenes, view, size, spp, seed)
    hits = ms.first_hits(mi, scenes["env"], view, size)
    shadow = ms.shadowed(mi, scenes["env"], hits, lights)
    occluded = np.zeros(alpha.shape, bool)
    if alone is not None:
        centers = np.array([(p["positions"].min(0) + p["positions"].max(0)) / 2
                            for p in scenes["parts"]])
        owner = np.argmin(np.linalg.norm(hits["position"][..., None, :] - centers, axis=-1), -1)
        lost = np.take_along_axis(alone, owner[None, ..., None], 0)[0] - env
        gain = rm.linear_to_srgb(rgb + lost) - rm.linear_to_srgb(rgb)
        occluded = hits["hit"] & (gain.max(-1) > ENV_OCCLUSION)
    return dict(rgb=rgb, alpha=alpha, hits=hits, shadow=shadow, occluded=occluded,
                lights=lights, ambient=ambient, seconds=time.perf_counter() - t0)


def masks(r: dict, gl_coverage: np.ndarray) -> tuple[np.ndarray, dict]:
    """(H, W) bool counted pixels and the count each rule removes, in order: pixels covered
    (alpha >= 1/2), minus the 1-pixel erosion of the silhouette (3x3), minus pixels whose 3x3
    neighbourhood sees two shapes (edges between objects, materials), minus shadowed ones,
    minus environment-occluded ones (trio), minus any left outside the GL mesh's coverage
    (expected none)."""
    covered = r["alpha"] >= 0.5
    inside = ndimage.binary_erosion(covered, np.ones((3, 3), bool), border_value=0)
    inside &= r["hits"]["hit"]
    ids = np.where(r["hits"]["hit"], r["hits"]["shape"], -1)
    one = (ndimage.maximum_filter(ids, 3, mode="nearest") ==
           ndimage.minimum_filter(ids, 3, mode="nearest"))
    steps = [inside & one]
    for rule in (~r["shadow"], ~r["occluded"], gl_coverage):
        steps.append(steps[-1] & rule)
    names = ("removed_shadow", "removed_environment_occlusion", "removed_outside_gl")
    counts = dict(covered=int(covered.sum()), removed_silhouette=int((covered & ~inside).sum()),
                  removed_object_edges=int((inside & ~one).sum()))
    counts.update({n: int((a & ~b).sum()) for n, a, b in zip(names, steps, steps[1:])})
    counts["counted"] = int(steps[-1].sum())
    return steps[-1], counts


def footprint(name: str, size: int) -> float:
    """Meters per pixel at the folder's center distance: 2 D tan(fovy / 2) / size."""
    return 2 * FOLDERS[name]["distance"] * np.tan(np.radians(30.0) / 2) / size


def folder_scenes(mi, name: str, size: int, n_lights: int = 5) -> dict:
    """The folder's Mitsuba scenes (mitsuba_scene.build_scenes, `n_lights` point-light scenes:
    the rig's five by default; each trio object alone too, for the environment-occlusion
    test), textures prefiltered, and its `parts`."""
    parts = parts_of(name)
    scenes = ms.build_scenes(mi, parts, footprint(name, size),
                             alone=FOLDERS[name]["kind"] == "trio", n_lights=n_lights)
    return dict(scenes, parts=parts)


TINY = dict(name="masonry", view=0, size=32, spp=64, seed=0)


def render_tiny(name: str = "masonry", view: int = 0, size: int = 32, spp: int = 64,
                seed: int = 0, variant: str = "auto") -> np.ndarray:
    """(size, size, 3) float64 linear radiance of view `view` of folder `name`, rendered as
    the full set is (same geometry, materials, lights, passes), small: for tests."""
    mi, _ = mitsuba_variant.select_variant(variant)
    return render_view(mi, folder_scenes(mi, name, size), views_of(name)[view], size, spp,
                       seed)["rgb"]


def write_tiny(out: Path, variant: str) -> dict:
    """tiny/render.npy (float32 TINY render) and tiny/tiny.json: how it was made and the
    noise level, the RMS difference of two renders with seeds 0 and 1."""
    a = render_tiny(**TINY, variant=variant)
    b = render_tiny(**{**TINY, "seed": 1}, variant=variant)
    (out / "tiny").mkdir(parents=True, exist_ok=True)
    np.save(out / "tiny" / "render.npy", a.astype(np.float32))
    meta = dict(args=TINY, variant=variant, noise_rms=float(np.sqrt(np.mean((a - b) ** 2))),
                mean=float(a.mean()), made_by="experiments/references.py: render_tiny(**args)")
    (out / "tiny" / "tiny.json").write_text(json.dumps(meta, indent=1) + "\n")
    return meta


# ----------------------------------------------------------------------------- a folder
def exposure_for(values: np.ndarray) -> float:
    """The folder's storage scale s: the smallest power of two (1..64) that at most 1e-4 of
    the counted channel values exceed (what the 16-bit store holds: L / s)."""
    for s in 2.0 ** np.arange(7):
        if np.mean(values > s) <= 1e-4:
            return float(s)
    return 64.0


def write_folder(mi, out: Path, rendered: list, exposure: float) -> list:
    """viewN.png (16-bit, round(65535 min(L / s, 1))) and maskN.png; per view the fraction of
    channel values the store clips (L > s), of all pixels and of the counted ones."""
    import imageio.v3 as iio

    out.mkdir(parents=True, exist_ok=True)
    stats = []
    for i, (r, counted) in enumerate(rendered):
        scaled = np.clip(r["rgb"] / exposure, 0.0, 1.0)
        ms.write_png16(mi, out / f"view{i}.png", np.rint(scaled * 65535).astype(np.uint16))
        iio.imwrite(out / f"mask{i}.png", (counted * 255).astype(np.uint8))
        stats.append(dict(clipped_fraction=float(np.mean(r["rgb"] > exposure)),
                          clipped_fraction_counted=float(np.mean(r["rgb"][counted] > exposure))))
    return stats


def run_folder(mi, name: str, out: Path, size: int, spp: int, seed: int) -> dict:
    """Render, check, mask and write folder `name`; returns its references.json entry."""
    t0 = time.perf_counter()
    scenes = folder_scenes(mi, name, size)
    build = time.perf_counter() - t0
    views = views_of(name)
    scene = gl_scene(scene_toml(name, size, 1.0), out / name)
    rendered, entries = [], []
    for i, view in enumerate(views):
        r = render_view(mi, scenes, view, size, spp, seed + i)
        gl_cov = prepare(scene, i).frags.coverage()
        counted, counts = masks(r, gl_cov)
        covered = r["alpha"] >= 0.5
        iou = float((covered & gl_cov).sum() / max((covered | gl_cov).sum(), 1))
        rendered.append((r, counted))
        entries.append(dict(view=i, eye=view["eye"], center=view["center"], up=view["up"],
                            fovy=view["fovy"], near=view["near"], far=view["far"],
                            azimuth_deg=view["azimuth"], elevation_deg=view["elevation"],
                            holdout=view["holdout"],
                            spp=dict(environment=spp, point_light=max(1, spp // 4),
                                     environment_bsdf_samples=ms.ENV_BSDF_SAMPLES),
                            seed=seed + i, seconds=round(r["seconds"], 2), mask=counts,
                            gl_coverage_iou=round(iou, 4),
                            max_radiance_counted=float(r["rgb"][counted].max(initial=0.0)),
                            lights=[dict(position=l["position"].round(4).tolist(),
                                         intensity=l["intensity"].round(5).tolist(),
                                         distance=round(l["distance"], 4),
                                         attenuation=round(l["attenuation"], 6))
                                    for l in r["lights"]],
                            environment_radiance=r["ambient"].round(6).tolist()))
        print(f"  {name} view {i}: {r['seconds']:.1f} s, IoU {iou:.4f}, counted "
              f"{counts['counted']}, shadow -{counts['removed_shadow']}, environment -"
              f"{counts['removed_environment_occlusion']}, outside GL -"
              f"{counts['removed_outside_gl']}", flush=True)
        if iou < 0.97 or counts["removed_outside_gl"]:
            print(f"  WARNING {name} view {i}: Mitsuba's and the GL mesh's coverage disagree",
                  flush=True)
    values = np.concatenate([r["rgb"][c].ravel() for r, c in rendered])
    scale = exposure_for(values)
    twin = FOLDERS[name].get("twin_of")
    twin = dict(twin_of=twin, albedo=rm.plain_twin(twin)["albedo"]["constant"]) if twin else {}
    for e, s in zip(entries, write_folder(mi, out / name, rendered, scale)):
        e.update(s)
    return rx.expose_written(out / name, dict(
                kind=FOLDERS[name]["kind"], **twin, storage_scale=scale,
                clipped_fraction=float(np.mean(values > scale)),
                materials={gl: dict(reference=ref, gl_preset=GL_PRESET.get(gl, gl),
                                    **rm.material(ref)) for gl, ref in
                           FOLDERS[name]["materials"].items()},
                scene_build_seconds=round(build, 2),
                seconds=round(time.perf_counter() - t0, 1), views=entries),
                lambda e: scene_toml(name, size, e))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "examples" / "references")
    ap.add_argument("--only", nargs="+", choices=sorted(FOLDERS) + ["tiny"], metavar="NAME",
                    help="folders to regenerate (and/or 'tiny', the test render); default all")
    ap.add_argument("--spp", type=int, default=SPP, help="camera samples per pixel of the "
                    "environment pass (x 8 BSDF samples); each point-light pass takes 1/4 "
                    "(default %(default)s)")
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--variant", default="auto", choices=("auto", "llvm_ad_rgb", "scalar_rgb"))
    ap.add_argument("--expose-only", action="store_true", help="render nothing: choose the "
                    "committed folders' camera exposure again from their stored targets and "
                    "rewrite their scene.toml, sRGB copies and references.json entries")
    args = ap.parse_args(argv)
    index_path = args.out / "references.json"
    if args.expose_only:
        return rx.expose_index(index_path, args.only, scene_toml, ENCODING)
    t0 = time.perf_counter()
    try:
        mi, variant = mitsuba_variant.select_variant(args.variant)
    except RuntimeError as e:                   # llvm_ad_rgb asked for where it would abort
        sys.exit(f"references.py: {e}")
    print(f"mitsuba {mi.__version__}, variant {variant}", flush=True)
    index = json.loads(index_path.read_text()) if index_path.exists() else {"folders": {}}
    for name in [n for n in args.only or FOLDERS if n != "tiny"]:
        index["folders"][name] = run_folder(mi, name, args.out, args.size, args.spp, SEED)
        index["folders"][name]["variant"] = variant
        print(f"{name}: {index['folders'][name]['seconds']} s, view exposure "
              f"{index['folders'][name]['view_exposure']:.4g}", flush=True)
    if not args.only or "tiny" in args.only:
        index["tiny"] = write_tiny(args.out, variant)
    total = time.perf_counter() - t0
    index.update(generator="python experiments/references.py", mitsuba=mi.__version__,
                 variant=variant, integrator=dict(type="direct", hide_emitters=True, passes=
                 "one per rig light (emitter sampling only, spp / 4 camera samples) + one "
                 "for the environment (BSDF sampling only, spp camera x 8 BSDF samples)"),
                 sampler="multijitter", size=args.size, seed=SEED,
                 encoding=ENCODING,
                 seconds_last_run=round(total, 1))
    index["folders"] = {k: index["folders"][k] for k in FOLDERS if k in index["folders"]}
    index_path.parent.mkdir(parents=True, exist_ok=True)
    index_path.write_text(json.dumps(index, indent=1) + "\n")
    print(f"total {total:.1f} s ({variant})")


if __name__ == "__main__":
    main()
