"""The reference set's folders, as data: what each shows (the trio of shapes or one of the
thesis' structures), in which material, from which cameras, and the GL-side scene file
(scene.toml) that draws it. experiments/references.py renders them.

    FOLDERS["masonry"]          # kind, materials, center, distance, near, far, views
    views_of("masonry")         # the six cameras: eye, center, up, fovy, near, far, holdout
    parts_of("masonry")         # Mitsuba's geometry: the true surfaces, one part per material
    scene_toml("masonry", 256, exposure)   # the folder's scene file
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

import mitsuba_scene as ms
import reference_materials as rm
from model.scene import SceneError, loads_scene
from model.shapes import box, make_shape

FINE = dict(segments=512, rings=256)        # Mitsuba's sphere and cylinder: the true surface
TRIO_MATERIALS = ("masonry", "concrete", "aluminum_polished", "aluminum_brushed", "wood",
                  "steel")
GL_PRESET = {"masonry": "masonry", "concrete": "concrete", "aluminum_polished": "aluminum",
             "aluminum_brushed": "aluminum", "wood": "wood", "steel": "steel"}
# The trio, as the scene file draws it (OpenGL's coarse tessellation) and Mitsuba renders it.
TRIO = [dict(mesh="sphere", params=dict(radius=0.6, segments=24, rings=12),
             translate=[-1.299, 0.6, 0.75]),
        dict(mesh="box", params=dict(size=1.0), translate=[1.299, 0.5, 0.75]),
        dict(mesh="cylinder", params=dict(radius=0.45, height=1.2, segments=24),
             translate=[0.0, 0.6, -1.5])]           # centers 1.5 m from the y axis, 120° apart
# (azimuth from +z toward +x, elevation) in degrees, held out?  Chosen (from a search over
# azimuth and elevation) so that no object hides or shadows another under the rig.
TRIO_VIEWS = [(0, 20, False), (130, 35, False), (180, -10, False), (300, 50, False),
              (60, 30, True), (210, 45, True)]
STRUCTURE_VIEWS = [(35, 18, False), (125, 28, False), (215, 12, False), (305, 35, False),
                   (80, 22, True), (260, 30, True)]
FOLDERS = {name: dict(kind="trio", materials={name: name}, center=[0.0, 0.6, 0.0],
                      distance=9.0, near=0.5, far=100.0, views=TRIO_VIEWS)
           for name in TRIO_MATERIALS}
FOLDERS["building"] = dict(kind="structure", shape="building", center=[0.0, 9.3, 0.0],
                           distance=120.0, near=1.0, far=400.0, views=STRUCTURE_VIEWS,
                           materials={"masonry": "masonry", "concrete": "concrete",
                                      "aluminum": "aluminum_polished"})
FOLDERS["frame"] = dict(kind="structure", shape="frame", center=[0.0, 3.5, 0.0],
                        distance=50.0, near=0.5, far=200.0, views=STRUCTURE_VIEWS,
                        materials={"steel": "steel", "concrete": "concrete", "wood": "wood",
                                   "aluminum": "aluminum_polished", "masonry": "masonry"})
# A twin is its textured trio folder in every respect (GL material and preset included) but
# for the reference material, the untextured twin of the original's.
FOLDERS.update({name + rm.PLAIN: dict(FOLDERS[name], materials={name: name + rm.PLAIN},
                                      twin_of=name) for name in rm.TWINNED})
ENCODING = ("viewN.png = round(65535 min(L / storage_scale, 1)), 16-bit RGB, linear; the "
            "views' exposure = storage_scale x camera_exposure; viewN_srgb.png = round(255 "
            "sRGB(min(view_exposure x viewN.png / 65535, 1)))")
NEW_VIEW_KEYS = ("encoding", "exposure", "holdout")   # view keys older parsers do not know


def views_of(name: str) -> list[dict]:
    """The folder's cameras: dicts eye, center, up (3,) lists rounded to 1e-4 (what
    scene.toml holds), fovy, near, far, holdout; eye = center + D (cos e sin a, sin e,
    cos e cos a)."""
    f = FOLDERS[name]
    out = []
    for az, el, holdout in f["views"]:
        a, e = np.radians(az), np.radians(el)
        eye = np.asarray(f["center"]) + f["distance"] * np.array(
            [np.cos(e) * np.sin(a), np.sin(e), np.cos(e) * np.cos(a)])
        out.append(dict(eye=[round(float(x), 4) for x in eye], center=list(f["center"]),
                        up=[0.0, 1.0, 0.0], fovy=30.0, near=f["near"], far=f["far"],
                        holdout=holdout, azimuth=az, elevation=el))
    return out


def parts_of(name: str) -> list[dict]:
    """The folder's Mitsuba geometry as parts (mitsuba_scene): the trio's true surfaces (fine
    UV sphere and cylinder, the exact box) or the structure's exact mesh, one part per
    material, each part's material the reference definition's name."""
    f = FOLDERS[name]
    if f["kind"] == "trio":
        (mat,) = f["materials"].values()
        s, b, c = TRIO
        return [ms.uv_sphere(s["translate"], s["params"]["radius"], FINE["segments"],
                             FINE["rings"], mat),
                *ms.planar_parts(box(b["params"]["size"], material=mat), b["translate"]),
                ms.uv_cylinder(c["translate"], c["params"]["radius"], c["params"]["height"],
                               FINE["segments"], mat)]
    return ms.planar_parts(make_shape(f["shape"]), rename=f["materials"])


# ----------------------------------------------------------------------------- scene file
def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + " }"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(float(value)) if isinstance(value, float) else str(value)


RIG_LIGHTING = ["[light_model]", 'preset = "thesis"', "", "[rig]", 'preset = "thesis"', ""]
"""The scene file's lights: the thesis' light model and rig."""


def scene_toml(name: str, size: int, exposure: float, lighting: list[str] = RIG_LIGHTING,
               by: str = "experiments/references.py", index: str = "references.json") -> str:
    """The GL side of folder `name` in the scene format (docs/scene.md), with the new view
    keys encoding, exposure and holdout; `lighting`: the scene file's lines that light it
    (default the thesis rig), `by` and `index` the script and record its header names."""
    f, views = FOLDERS[name], views_of(name)
    lines = [f"# Mitsuba 3 reference targets for the GL scene below: folder {name!r}, written "
             f"by {by}", "# (regenerate, do not edit). Targets are linear "
             "radiance / storage scale; each view's exposure = storage scale x camera",
             "# exposure (at most 1% of the counted display values at 255); see "
             f"{index}.", "",
             "[viewport]", f"width = {size}", f"height = {size}", "", "[camera]",
             'projection = "perspective"', "fovy = 30.0", f"near = {f['near']!r}",
             f"far = {f['far']!r}", "", *lighting, "[render]", 'shade_model = "smooth"',
             "background = [0.0, 0.0, 0.0]", ""]
    for gl_name in f["materials"]:
        lines += [f"[materials.{gl_name}]", f"preset = {_toml(GL_PRESET.get(gl_name, gl_name))}",
                  ""]
    objects = TRIO if f["kind"] == "trio" else [dict(mesh=f["shape"])]
    for obj in objects:
        lines += ["[[objects]]", f"mesh = {_toml(obj['mesh'])}"]
        if "params" in obj:
            lines.append(f"params = {_toml(obj['params'])}")
        if f["kind"] == "trio":
            lines += [f"material = {_toml(next(iter(f['materials'])))}",
                      f"translate = {_toml(obj['translate'])}"]
        lines.append("")
    for i, v in enumerate(views):
        lines += ["[[views]]", f"eye = {_toml(v['eye'])}", f"center = {_toml(v['center'])}",
                  f"up = {_toml(v['up'])}", f'target = "view{i}.png"', f'mask = "mask{i}.png"',
                  'encoding = "linear"', f"exposure = {_toml(float(exposure))}"]
        lines += ["holdout = true"] if v["holdout"] else []
        lines.append("")
    return "\n".join(lines)


def gl_scene(text: str, base: Path):
    """The scene of scene.toml text as the project's parser reads it; a parser that does not
    know the view keys encoding, exposure, holdout yet reads it without them."""
    try:
        return loads_scene(text, base, "scene.toml")
    except SceneError:
        keep = [ln for ln in text.splitlines()
                if not re.match(rf"\s*({'|'.join(NEW_VIEW_KEYS)})\s*=", ln)]
        return loads_scene("\n".join(keep), base, "scene.toml")
