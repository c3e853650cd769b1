"""The Mitsuba 3 side of the physically based reference set (experiments/references.py).

Texture coordinates and meshes, the thesis rig as Mitsuba emitters, the camera, rendering,
first hits and shadow rays, PNG files (the materials and textures are in
reference_materials.py, the choice of variant in mitsuba_variant.py). Arrays are numpy
float64 unless said; images are (H, W, C), row 0 at the top.
"""

from __future__ import annotations

import numpy as np

from model.mesh import Mesh
from model.presets import preset
from model.rig import Rig
from reference_materials import bsdf, tile_of


# ----------------------------------------------------------------------------- geometry
# A part is dict(positions (V, 3), normals (V, 3) unit, uv (V, 2), triangles (T, 3) int,
# counter-clockwise seen from outside, material str): one Mitsuba mesh.
def uv_sphere(center, radius: float, segments: int, rings: int, material: str) -> dict:
    """A fine UV sphere with exact normals and spherical texture coordinates: u = φ/2π · n
    (n = round(2πr / tile) repeats around), v = θ r / tile (θ from +y); the seam column is
    duplicated so u runs 0..n without wrapping inside a triangle."""
    tile = tile_of(material)
    theta = np.pi * np.arange(rings + 1) / rings
    phi = 2 * np.pi * np.arange(segments + 1) / segments
    t, p = np.meshgrid(theta, phi, indexing="ij")                    # (rings+1, segments+1)
    n = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], -1).reshape(-1, 3)
    reps = max(1, round(2 * np.pi * radius / tile))
    u = p / (2 * np.pi) * reps
    u[[0, -1], :-1] += 0.5 * reps / segments                         # pole corners: mid-column
    uv = np.stack([u, t * radius / tile], -1).reshape(-1, 2)
    at = np.arange((rings + 1) * (segments + 1)).reshape(rings + 1, segments + 1)
    a, b, c, d = at[:-1, :-1], at[:-1, 1:], at[1:, 1:], at[1:, :-1]  # (r,c) (r,c+1) ...
    upper = np.stack([a, b, c], -1)[1:].reshape(-1, 3)               # none at the north pole
    lower = np.stack([a, c, d], -1)[:-1].reshape(-1, 3)              # none at the south pole
    return dict(positions=np.asarray(center) + radius * n, normals=n, uv=uv,
                triangles=np.concatenate([upper, lower]), material=material)


def uv_cylinder(center, radius: float, height: float, segments: int, material: str) -> dict:
    """A fine closed cylinder, axis on y: side with exact radial normals, u = φ/2π · n,
    v = y / tile; flat caps (normals ±y) with planar u, v = x / tile, z / tile."""
    tile = tile_of(material)
    phi = 2 * np.pi * np.arange(segments + 1) / segments
    radial = np.stack([np.cos(phi), 0 * phi, np.sin(phi)], -1)      # (S+1, 3)
    reps = max(1, round(2 * np.pi * radius / tile))
    pos, nrm, uv, tri = [], [], [], []
    for y in (-height / 2, height / 2):                              # side rows 0 (bottom), 1
        pos.append(radius * radial + [0, y, 0])
        nrm.append(radial)
        uv.append(np.stack([phi / (2 * np.pi) * reps, np.full_like(phi, y / tile)], -1))
    c = np.arange(segments)
    b0, b1, t0, t1 = c, c + 1, segments + 1 + c, segments + 2 + c
    tri += [np.stack([b0, t0, t1], -1), np.stack([b0, t1, b1], -1)]
    for y, sign in ((height / 2, 1.0), (-height / 2, -1.0)):         # caps: center + ring
        base = sum(len(q) for q in pos)
        ring = radius * radial[:-1] + [0, y, 0]
        pts = np.concatenate([[[0.0, y, 0.0]], ring])
        pos.append(pts)
        nrm.append(np.tile([0.0, sign, 0.0], (len(pts), 1)))
        uv.append((pts[:, [0, 2]] + np.asarray(center)[[0, 2]]) / tile)
        k = 1 + (c + 1) % segments
        fan = [np.zeros_like(c), k, 1 + c] if sign > 0 else [np.zeros_like(c), 1 + c, k]
        tri.append(base + np.stack(fan, -1))
    return dict(positions=np.asarray(center) + np.concatenate(pos), normals=np.concatenate(nrm),
                uv=np.concatenate(uv), triangles=np.concatenate(tri), material=material)


def planar_parts(mesh: Mesh, offset=(0.0, 0.0, 0.0), scale: float = 1.0,
                 rename: dict | None = None) -> list[dict]:
    """One part per material of a flat-faced project Mesh (box, building, frame), placed as
    the scene file does (positions · scale + offset), its material renamed by `rename` (GL
    name -> MATERIALS name): each vertex projected along its normal's dominant axis, u, v =
    (z, y), (x, z) or (x, y) world meters / tile."""
    positions = mesh.positions * scale + np.asarray(offset)
    axis = np.argmax(np.abs(mesh.normals), axis=1)
    pick = np.array([[2, 1], [0, 2], [0, 1]])[axis]                  # (V, 2) coordinates
    parts = []
    for m, name in enumerate(mesh.material_names):
        name = (rename or {}).get(name, name)
        tris = mesh.triangles[mesh.triangle_material == m]
        used, local = np.unique(tris, return_inverse=True)
        uv = np.take_along_axis(positions[used], pick[used], axis=1) / tile_of(name)
        parts.append(dict(positions=positions[used], normals=mesh.normals[used], uv=uv,
                          triangles=local.reshape(-1, 3), material=name))
    return parts


def mitsuba_mesh(mi, part: dict, bsdf_object, name: str):
    """A mitsuba Mesh (float32 buffers, vertex normals and texture coordinates) of a part."""
    props = mi.Properties()
    props["bsdf"] = bsdf_object
    mesh = mi.Mesh(name, len(part["positions"]), len(part["triangles"]), props, True, True)
    params = mi.traverse(mesh)
    params["vertex_positions"] = np.ravel(part["positions"]).astype(np.float32)
    params["vertex_normals"] = np.ravel(part["normals"]).astype(np.float32)
    params["vertex_texcoords"] = np.ravel(part["uv"]).astype(np.float32)
    params["faces"] = np.ravel(part["triangles"]).astype(np.uint32)
    params.update()
    return mesh


# ----------------------------------------------------------------------------- lights, camera
def rig_lights(eye, center) -> tuple[list[dict], np.ndarray]:
    """The thesis rig (the `thesis` rig and light-model presets) for a camera at
    `eye` looking at `center`, as Mitsuba emitters: five dicts {position (3,), intensity (3,),
    distance D, attenuation att} with att = 1/(kc + kl D + kq D²) of the GL light and
    I = π · diffuse · att · D², and the constant environment radiance (3,) = global ambient
    + Σ_k att_k ambient_k. The factor π makes GL's constants the physical ones: a Lambertian
    surface of albedo ρ facing light k at the center has radiance ρ · diffuse · att (GL's
    diffuse term with d_m = ρ), and under the environment ρ · L_env (GL's ambient term)."""
    center = np.asarray(center, np.float64)
    ambient = np.asarray(preset("light_models", "thesis")["ambient"][:3], np.float64)
    out = []
    for light in Rig.make(**preset("rigs", "thesis")).lights(eye, center):
        pos = np.asarray(light.position[:3], np.float64)
        dist = float(np.linalg.norm(pos - center))
        att = 1.0 / float(light.constant_attenuation + light.linear_attenuation * dist +
                          light.quadratic_attenuation * dist * dist)
        out.append(dict(position=pos, intensity=np.pi * np.asarray(light.diffuse[:3], np.float64)
                        * att * dist ** 2, distance=dist, attenuation=att))
        ambient = ambient + att * np.asarray(light.ambient[:3], np.float64)
    return out, ambient


def sensor(mi, view: dict, size: int, sampler: dict):
    """A perspective sensor as gluPerspective(fovy, 1, near, far) + gluLookAt(eye, center, up):
    vertical field of view, `size`² rgba film with a box filter (alpha = coverage)."""
    return mi.load_dict({
        "type": "perspective", "fov": view["fovy"], "fov_axis": "y",
        "near_clip": view["near"], "far_clip": view["far"],
        "to_world": mi.ScalarTransform4f().look_at(origin=view["eye"], target=view["center"],
                                                   up=view["up"]),
        "film": {"type": "hdrfilm", "width": size, "height": size, "pixel_format": "rgba",
                 "rfilter": {"type": "box"}, "sample_border": False},
        "sampler": sampler})


# ----------------------------------------------------------------------------- rendering
def build_scene(mi, parts: list[dict], bsdfs: dict, emitter: dict):
    """A Mitsuba scene of the parts (their BSDFs from `bsdfs` by material) and one emitter."""
    d = {"type": "scene", "light": emitter}
    for i, part in enumerate(parts):
        d[f"shape{i}"] = mitsuba_mesh(mi, part, bsdfs[part["material"]], f"shape{i}")
    return mi.load_dict(d)


def build_scenes(mi, parts: list[dict], footprint_m: float = 0.0, alone: bool = False,
                 n_lights: int = 5) -> dict:
    """The Mitsuba scenes of one folder over the same meshes: `lights`, `n_lights` (the
    rig's five) scenes with one point emitter each (placed per view by `place_lights`), and
    `env`, one with only the constant environment, so that none is rendered with the noise
    of choosing among emitters; with `alone`, also one environment scene per part (`alone`),
    in which nothing else occludes the environment. BSDFs are made once per material,
    textures prefiltered for pixels of `footprint_m` meters."""
    bsdfs = {name: bsdf(mi, name, footprint_m)
             for name in dict.fromkeys(p["material"] for p in parts)}
    point = {"type": "point", "position": [0.0, 0.0, 0.0],
             "intensity": {"type": "rgb", "value": [0.0] * 3}}
    env = {"type": "constant", "radiance": {"type": "rgb", "value": [0.0] * 3}}
    return dict(lights=[build_scene(mi, parts, bsdfs, point) for _ in range(n_lights)],
                env=build_scene(mi, parts, bsdfs, env),
                alone=[build_scene(mi, [p], bsdfs, env) for p in parts] if alone else [])


def place_lights(mi, scenes: dict, lights: list[dict], ambient: np.ndarray) -> None:
    """Move light scene k's point emitter to light k (the rig's, or any lights of that form,
    one per light scene); set the environment radiance."""
    for scene, light in zip(scenes["lights"], lights):
        params = mi.traverse(scene)
        params["light.position"] = mi.ScalarPoint3f(*map(float, light["position"]))
        params["light.intensity.value"] = mi.Color3f(*map(float, light["intensity"]))
        params.update()
    for scene in [scenes["env"], *scenes["alone"]]:
        params = mi.traverse(scene)
        params["light.radiance.value"] = mi.Color3f(*map(float, ambient))
        params.update()


ENV_BSDF_SAMPLES = 8     # BSDF samples per camera sample in the environment pass
POINT_SPP_DIVISOR = 4    # a point-light pass takes spp / 4 camera samples: only the pixel
# footprint varies there (a point light has no sampling noise of its own)


def render_pass(mi, scene, view: dict, size: int, spp: int, seed: int, env: bool) -> np.ndarray:
    """(H, W, 4) rgba of one pass: `direct`, multi-jittered pixel samples; the environment
    by BSDF sampling only (spp × ENV_BSDF_SAMPLES: cosine/GGX sampling beats uniform
    sampling of a constant emitter), a point light by emitter sampling (spp / 4)."""
    n = spp if env else max(1, spp // POINT_SPP_DIVISOR)
    sens = sensor(mi, view, size, {"type": "multijitter", "sample_count": n})
    integrator = mi.load_dict({"type": "direct", "hide_emitters": True,
                               "emitter_samples": 0 if env else 1,
                               "bsdf_samples": ENV_BSDF_SAMPLES if env else 0})
    return np.array(mi.render(scene, sensor=sens, integrator=integrator, spp=n, seed=seed),
                    dtype=np.float64)


def render_passes(mi, scenes: dict, view: dict, size: int, spp: int, seed: int):
    """Direct illumination of one view: (H, W, 3) float64 linear radiance (the five point
    passes, seeds 16 seed + k, and the environment pass, seed 16 seed + 5) and (H, W)
    coverage (the environment pass's film alpha); with `alone` scenes also the pieces of
    the environment-occlusion test, each at spp / 4 with one seed (16 seed + 6): the full
    environment (H, W, 3) and each part's alone (P, H, W, 3); where nothing occludes they
    are the same numbers. Without, those two are None."""
    rgb = sum(render_pass(mi, s, view, size, spp, seed * 16 + k, False)[..., :3]
              for k, s in enumerate(scenes["lights"]))
    env = render_pass(mi, scenes["env"], view, size, spp, seed * 16 + 5, True)
    if not scenes["alone"]:
        return rgb + env[..., :3], env[..., 3], None, None
    n = max(1, spp // POINT_SPP_DIVISOR)
    check = [render_pass(mi, s, view, size, n, seed * 16 + 6, True)[..., :3]
             for s in [scenes["env"], *scenes["alone"]]]
    return rgb + env[..., :3], env[..., 3], check[0], np.array(check[1:])


def first_hits(mi, scene, view: dict, size: int) -> dict:
    """The surface seen through each pixel center (aov integrator, one unjittered stratified
    sample): position (H, W, 3), shading and geometric normals (H, W, 3), shape (H, W) index,
    hit (H, W) bool."""
    sens = sensor(mi, view, size, {"type": "stratified", "sample_count": 1, "jitter": False})
    aov = mi.load_dict({"type": "aov", "aovs": "p:position,n:sh_normal,g:geo_normal,"
                        "s:shape_index,d:depth"})
    a = np.array(mi.render(scene, sensor=sens, integrator=aov, spp=1), dtype=np.float64)
    return dict(position=a[..., 0:3], normal=a[..., 3:6], geo=a[..., 6:9],
                shape=np.rint(a[..., 9]).astype(int), hit=a[..., 10] > 0)


def occluded(mi, scene, origins: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """(N,) bool: something lies between origins (N, 3) and targets (N, 3) (scene.ray_test;
    vectorized in the LLVM variant, a loop in scalar_rgb)."""
    d = targets - origins
    dist = np.linalg.norm(d, axis=1)
    d = d / np.maximum(dist, 1e-30)[:, None]
    if mi.variant() == "scalar_rgb":
        out = []
        for o, v, t in zip(origins, d, dist * (1 - 1e-5)):
            ray = mi.Ray3f(mi.Point3f(*o), mi.Vector3f(*v))
            ray.maxt = float(t)
            out.append(bool(scene.ray_test(ray)))
        return np.array(out, bool)
    if len(origins) == 0:
        return np.zeros(0, bool)
    ray = mi.Ray3f(mi.Point3f(*origins.T.astype(np.float32)),
                   mi.Vector3f(*d.T.astype(np.float32)))
    ray.maxt = mi.Float((dist * (1 - 1e-5)).astype(np.float32))
    return np.array(scene.ray_test(ray), dtype=bool)


FACING = 0.01   # a light faces a point when n · l > 0.01 (0.6° above its horizon): closer to
# grazing, a fine tessellation's facets, not the true surface, decide (and the light adds < 1 %)


def shadowed(mi, scene, hits: dict, lights: list[dict]) -> np.ndarray:
    """(H, W) bool: the pixel's first-hit point faces some rig light (shading normal · l >
    FACING) that another surface hides (shadow rays from the point, offset along the
    geometric normal toward the light)."""
    hit = hits["hit"]
    p, n, g = hits["position"][hit], hits["normal"][hit], hits["geo"][hit]
    out = np.zeros(hit.sum(), bool)
    eps = 1e-4 * max(1.0, float(np.abs(p).max(initial=1.0)))
    for light in lights:
        to_light = light["position"] - p
        faces = np.sum(n * to_light, axis=1) > FACING * np.linalg.norm(to_light, axis=1)
        side = np.sign(np.sum(g * to_light, axis=1))[:, None]
        origins = p + side * g * eps
        out[faces] |= occluded(mi, scene, origins[faces],
                               np.broadcast_to(light["position"], origins.shape)[faces])
    full = np.zeros(hit.shape, bool)
    full[hit] = out
    return full


# ----------------------------------------------------------------------------- files
def write_png16(mi, path, image: np.ndarray) -> None:
    """(H, W, 3) uint16 as a 16-bit RGB PNG (libpng through mitsuba.Bitmap, linear, no sRGB
    chunk). Read it back with pypng (or imagecodecs, mitsuba.Bitmap): Pillow and imageio's
    default plugin return only the high 8 bits of a 16-bit RGB PNG."""
    mi.Bitmap(np.ascontiguousarray(image, np.uint16), mi.Bitmap.PixelFormat.RGB).write(str(path))
