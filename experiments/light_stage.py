"""A light-stage set rendered with Mitsuba 3: one camera, a sphere and a box, 12 known lights.

    python experiments/light_stage.py [--out examples/photos] [--spp 64] [--size 128]
        [--variant auto|llvm_ad_rgb|scalar_rgb]

The shape of a real light-stage or photometric-stereo shoot: one camera that does not move,
one sample (a gray textured roughplastic, the reference set's `concrete`), a directional
light moved between shots to 12 known directions spread over the hemisphere that faces the
camera, one image per light. No environment (a dark room) and direct illumination only, as
experiments/references.py renders (its Mitsuba meshes, materials, passes, shadow rays and
16-bit linear PNGs are reused here). These are renders, not photographs: no redistributable
photo set with known lights could be obtained for the project (docs/photos.md).

Writes scene.toml (one `[[lights]]` entry, directional, moved per view by the view's
`lights = [{ position = [x, y, z, 0] }]`; views 0..7 fitted, 8..11 `holdout = true`),
viewN.png (16-bit linear RGB, L / exposure), viewN_srgb.png, maskN.png (counted: inside the
1-pixel-eroded silhouette, one shape's pixels, facing the light and not in a cast shadow, on
the GL mesh's coverage) and photos.json (material and sources, lights, camera, times,
clipping, masks). One exposure for the whole set, as one camera setting would be: the
smallest two-digit value that at most 1% of the counted channel values exceed.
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
import mitsuba_variant  # noqa: E402
import reference_materials as rm  # noqa: E402
from model.render import prepare  # noqa: E402
from model.scene import loads_scene  # noqa: E402
from model.shapes import box  # noqa: E402
from reference_folders import FINE, _toml  # noqa: E402
from references import masks  # noqa: E402

SEED = 2016
MATERIAL = "concrete"                 # reference_materials.MATERIALS entry, GL preset of its name
SPHERE = dict(radius=0.5, segments=48, rings=24)
SPHERE_AT = [-0.65, 0.0, 0.0]
BOX = dict(size=0.8)
BOX_AT = [0.6, 0.0, 0.0]
CAMERA = dict(center=[0.0, 0.0, 0.0], distance=5.0, azimuth=25.0, elevation=20.0, fovy=30.0,
              near=0.5, far=50.0)
# (angle from the camera's axis, turn about it) in degrees, held out? The fitted views come
# first, ordered so that each prefix (1, 2, 4, 8) spreads over the hemisphere.
LIGHTS = [(25, 45, False), (55, 200, False), (55, 20, False), (25, 225, False),
          (55, 110, False), (55, 290, False), (25, 135, False), (55, 335, False),
          (25, 315, True), (55, 65, True), (55, 155, True), (55, 245, True)]
IRRADIANCE = np.pi    # W/m² of Mitsuba's directional emitter for GL diffuse = 1: a Lambertian
# surface of albedo ρ facing it has radiance ρ (GL: d_m · diffuse · n·l with d_m = ρ)


def camera() -> dict:
    """The camera as ms.sensor takes it: eye, center, up (3,) lists, fovy, near, far."""
    c = CAMERA
    a, e = np.radians(c["azimuth"]), np.radians(c["elevation"])
    eye = np.asarray(c["center"]) + c["distance"] * np.array(
        [np.cos(e) * np.sin(a), np.sin(e), np.cos(e) * np.cos(a)])
    return dict(eye=[round(float(x), 4) for x in eye], center=list(c["center"]),
                up=[0.0, 1.0, 0.0], fovy=c["fovy"], near=c["near"], far=c["far"])


def light_directions() -> np.ndarray:
    """(12, 3) unit directions toward the lights, rounded to 1e-4 (what scene.toml holds):
    cos θ w + sin θ (cos φ u + sin φ v) in the camera's frame (w toward the camera, u right,
    v up), θ, φ from LIGHTS."""
    cam = camera()
    w = np.subtract(cam["eye"], cam["center"])
    w = w / np.linalg.norm(w)
    u = np.cross(cam["up"], w)
    u = u / np.linalg.norm(u)
    v = np.cross(w, u)
    out = []
    for theta, phi, _ in LIGHTS:
        t, p = np.radians(theta), np.radians(phi)
        d = np.cos(t) * w + np.sin(t) * (np.cos(p) * u + np.sin(p) * v)
        out.append(np.round(d / np.linalg.norm(d), 4))
    return np.array(out)


def scene_toml(size: int, exposure: float) -> str:
    """The GL side in the scene format (docs/scene.md): one directional light moved per view."""
    cam = camera()
    lines = ["# A Mitsuba 3 light-stage set (rendered, not photographed), written by "
             "experiments/light_stage.py", "# (regenerate, do not edit). Targets are linear "
             "radiance / exposure; see photos.json.", "", "[viewport]", f"width = {size}",
             f"height = {size}", "", "[camera]", 'projection = "perspective"',
             f"fovy = {cam['fovy']!r}", f"near = {cam['near']!r}", f"far = {cam['far']!r}",
             f"eye = {_toml(cam['eye'])}", f"center = {_toml(cam['center'])}",
             f"up = {_toml(cam['up'])}", "", "[light_model]", "ambient = [0.0, 0.0, 0.0, 1.0]",
             "", "[render]", 'shade_model = "smooth"', "background = [0.0, 0.0, 0.0]", "",
             f"[materials.{MATERIAL}]", f"preset = {_toml(MATERIAL)}", "", "[[lights]]",
             "ambient = [0.0, 0.0, 0.0, 1.0]", "diffuse = [1.0, 1.0, 1.0, 1.0]",
             "specular = [1.0, 1.0, 1.0, 1.0]", "position = [0.0, 0.0, 1.0, 0.0]", "",
             "[[objects]]", 'mesh = "sphere"', f"params = {_toml(SPHERE)}",
             f"material = {_toml(MATERIAL)}", f"translate = {_toml(SPHERE_AT)}", "",
             "[[objects]]", 'mesh = "box"', f"params = {_toml(BOX)}",
             f"material = {_toml(MATERIAL)}", f"translate = {_toml(BOX_AT)}", ""]
    for i, (d, (_, _, holdout)) in enumerate(zip(light_directions(), LIGHTS)):
        lines += ["[[views]]", f'target = "view{i}.png"', f'mask = "mask{i}.png"',
                  'encoding = "linear"', f"exposure = {_toml(float(exposure))}",
                  f"lights = [{{ position = {_toml([*map(float, d), 0.0])} }}]"]
        lines += ["holdout = true"] if holdout else []
        lines.append("")
    return "\n".join(lines)


def flat_material() -> str:
    """Register and name MATERIAL without its texture: the same BSDF, a uniform albedo of the
    texture's measured mean (for telling texture's share of the error)."""
    m = {k: v for k, v in rm.MATERIALS[MATERIAL].items() if k != "albedo"}
    m["diffuse_reflectance"] = {"type": "rgb", "value": rm.MATERIALS[MATERIAL]["albedo"]["mean"]}
    m["sources"] = [*m["sources"][:1], "untextured: the measured mean albedo everywhere"]
    rm.MATERIALS[MATERIAL + "_flat"] = m
    return MATERIAL + "_flat"


def parts(material: str = MATERIAL) -> list[dict]:
    """The Mitsuba geometry: the true sphere (fine UV sphere) and the exact box."""
    return [ms.uv_sphere(SPHERE_AT, SPHERE["radius"], FINE["segments"], FINE["rings"],
                         material), *ms.planar_parts(box(BOX["size"], material=material),
                                                     BOX_AT)]


def render_light(mi, geometry: list[dict], bsdfs: dict, direction: np.ndarray, size: int,
                 spp: int, seed: int) -> dict:
    """One shot under the directional light toward `direction` (3,): linear radiance rgb
    (H, W, 3), coverage alpha (H, W), first hits, cast shadow and lit (H, W) bool (the
    shading normal faces the light, n · l > ms.FACING), the seconds."""
    t0 = time.perf_counter()
    d = direction / np.linalg.norm(direction)
    emitter = {"type": "directional", "direction": (-d).tolist(),
               "irradiance": {"type": "rgb", "value": [IRRADIANCE] * 3}}
    scene = ms.build_scene(mi, geometry, bsdfs, emitter)
    rgba = ms.render_pass(mi, scene, camera(), size, spp * ms.POINT_SPP_DIVISOR, seed, False)
    hits = ms.first_hits(mi, scene, camera(), size)
    far = [dict(position=np.asarray(CAMERA["center"]) + 1e3 * d)]   # a point along the light
    shadow = ms.shadowed(mi, scene, hits, far)
    lit = hits["hit"] & (hits["normal"] @ d > ms.FACING)
    return dict(rgb=rgba[..., :3], alpha=rgba[..., 3], hits=hits, shadow=shadow, lit=lit,
                occluded=np.zeros(lit.shape, bool), seconds=time.perf_counter() - t0)


def exposure_for(values: np.ndarray, fraction: float = 0.01) -> float:
    """The smallest two-significant-digit exposure that at most `fraction` of `values`
    exceed."""
    q = float(np.quantile(values, 1 - fraction))
    digits = 10.0 ** (np.floor(np.log10(q)) - 1)
    return float(np.ceil(q / digits) * digits)


def write_set(mi, out: Path, size: int, shots: list, exposure: float) -> list[dict]:
    """viewN.png (16-bit, round(65535 min(L / s, 1))), viewN_srgb.png, maskN.png, scene.toml;
    per view the fraction of counted channel values whose display value is 255."""
    import imageio.v3 as iio

    out.mkdir(parents=True, exist_ok=True)
    stats = []
    for i, (r, counted) in enumerate(shots):
        scaled = np.clip(r["rgb"] / exposure, 0.0, 1.0)
        ms.write_png16(mi, out / f"view{i}.png", np.rint(scaled * 65535).astype(np.uint16))
        display = np.rint(rm.linear_to_srgb(scaled) * 255).astype(np.uint8)
        iio.imwrite(out / f"view{i}_srgb.png", display)
        iio.imwrite(out / f"mask{i}.png", (counted * 255).astype(np.uint8))
        stats.append(dict(display_255_counted=float(np.mean(display[counted] == 255))))
    (out / "scene.toml").write_text(scene_toml(size, exposure))
    return stats


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "examples" / "photos")
    ap.add_argument("--spp", type=int, default=64, help="camera samples per pixel")
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--variant", default="auto", choices=mitsuba_variant.VARIANTS)
    ap.add_argument("--flat", action="store_true", help="the material without its texture "
                    "(uniform mean albedo): a control for experiments/photo_study.py")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    try:
        mi, variant = mitsuba_variant.select_variant(args.variant)
    except RuntimeError as e:
        sys.exit(f"light_stage.py: {e}")
    print(f"mitsuba {mi.__version__}, variant {variant}", flush=True)
    footprint = 2 * CAMERA["distance"] * np.tan(np.radians(CAMERA["fovy"]) / 2) / args.size
    material = flat_material() if args.flat else MATERIAL
    geometry = parts(material)
    bsdfs = {material: rm.bsdf(mi, material, footprint)}
    gl = loads_scene(scene_toml(args.size, 1.0), args.out, "scene.toml")
    shots, views = [], []
    for i, d in enumerate(light_directions()):
        r = render_light(mi, geometry, bsdfs, d, args.size, args.spp, SEED + i)
        gl_cov = prepare(gl, i).frags.coverage()
        counted, counts = masks(r, gl_cov)
        counts.pop("removed_environment_occlusion")
        counts["removed_unlit"] = int((counted & ~r["lit"]).sum())
        counted = counted & r["lit"]
        counts["counted"] = int(counted.sum())
        covered = r["alpha"] >= 0.5
        iou = float((covered & gl_cov).sum() / max((covered | gl_cov).sum(), 1))
        shots.append((r, counted))
        theta, phi, holdout = LIGHTS[i]
        views.append(dict(view=i, light_direction=d.tolist(), angle_from_camera_deg=theta,
                          turn_deg=phi, holdout=holdout, seed=SEED + i,
                          seconds=round(r["seconds"], 2), mask=counts,
                          gl_coverage_iou=round(iou, 4)))
        print(f"  view {i}: {r['seconds']:.1f} s, IoU {iou:.4f}, counted {counts['counted']}, "
              f"shadow -{counts['removed_shadow']}, unlit -{counts['removed_unlit']}, "
              f"outside GL -{counts['removed_outside_gl']}", flush=True)
    values = np.concatenate([r["rgb"][c].ravel() for r, c in shots])
    exposure = exposure_for(values)
    for v, s in zip(views, write_set(mi, args.out, args.size, shots, exposure)):
        v.update(s)
    meta = dict(
        what="RENDERED with Mitsuba 3, not photographed: a light-stage set made the way "
             "examples/references is, standing in for real photographs under known lights, "
             "none of which could be obtained with a licence to redistribute (docs/photos.md)",
        generator="python experiments/light_stage.py", mitsuba=mi.__version__, variant=variant,
        integrator=dict(type="direct", hide_emitters=True, emitter_samples=1, bsdf_samples=0),
        sampler="multijitter", spp=args.spp * ms.POINT_SPP_DIVISOR, size=args.size,
        camera=camera(), light=dict(type="directional", irradiance=IRRADIANCE,
                                    gl="diffuse = specular = 1, ambient 0, position = "
                                       "[direction, 0]"),
        material=dict(reference=material, gl_preset=MATERIAL, **rm.MATERIALS[material]),
        objects=dict(sphere=dict(SPHERE, translate=SPHERE_AT), box=dict(BOX, translate=BOX_AT)),
        exposure=exposure, clipped_fraction_counted=float(np.mean(values > exposure)),
        encoding="viewN.png = round(65535 min(L / exposure, 1)), 16-bit RGB, linear",
        views=views, seconds=round(time.perf_counter() - t0, 1))
    (args.out / "photos.json").write_text(json.dumps(meta, indent=1) + "\n")
    print(f"exposure {exposure}, total {meta['seconds']} s ({variant})")


if __name__ == "__main__":
    main()
