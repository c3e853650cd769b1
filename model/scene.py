"""The scene file (TOML, docs/scene.md) <-> model objects.

The keys of the GL tables ([light_model], [[lights]], [materials.NAME], [rig]) and their types
come from the one table of GL values (model.fields); the others are the viewport, camera,
render, object and view keys below. Every error names the file and the key and says what is
valid.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .camera import Camera, CameraError
from .fields import FIELDS, MAX_LIGHTS
from .mesh import Mesh, MeshError, merge
from .objects import OBJECT_KEYS, PLACEMENT_KEYS, ObjectError, load_object, placement
from .perview import view_light, view_lights, view_mesh
from .presets import PresetError, preset
from .rig import RIG_LIGHTS, Rig
from .state import (Light, Lighting, LightModel, Material, StateError, check_all, leaves,
                    validate)

ENCODINGS = ("display", "linear")


@dataclass(frozen=True)
class View:
    """One image to render or fit: a camera, and optionally a target image, a mask, a weight;
    `encoding` of the target ("display": compared as is; "linear": scene-referred radiance,
    compared as sRGB(exposure · target)), its `exposure`, and whether it is held out of the fit
    (`holdout`: only evaluated). `lights`: per [[lights]] entry (possibly fewer), the fields
    this view sets for it (name -> model leaf or switch; model.perview); `objects`: per
    [[objects]] entry (possibly fewer), its (4, 4) transform in this view or None."""

    camera: Camera
    target: Path | None = None
    mask: Path | None = None
    weight: float = 1.0
    encoding: str = "display"
    exposure: float = 1.0
    holdout: bool = False
    lights: tuple[dict, ...] = ()
    objects: tuple[np.ndarray | None, ...] = ()


@dataclass(frozen=True, eq=False)
class Scene:
    """Everything a render needs. With a `rig`, its five lights are GL_LIGHT0..4 of every view
    and `lighting.lights` follow them (GL_LIGHT5..). `framebuffer_srgb`: GL_FRAMEBUFFER_SRGB
    is enabled on an sRGB-capable color buffer (model.framebuffer: fragments and the clear
    color are sRGB-encoded as they are written). `object_vertices`: where each object's
    vertices start in `mesh` (one more entry than objects: the end), for per-view transforms."""

    width: int
    height: int
    lighting: Lighting
    mesh: Mesh
    views: tuple[View, ...]
    shade_model: str = "smooth"
    background: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rig: Rig | None = None
    path: Path | None = None
    meshes: tuple[Path, ...] = ()
    framebuffer_srgb: bool = False
    object_vertices: tuple[int, ...] = ()

    @property
    def inputs(self) -> tuple[Path, ...]:
        """Every file the scene reads: the scene file, its OBJ meshes, targets and masks."""
        views = tuple(p for v in self.views for p in (v.target, v.mask) if p is not None)
        return ((self.path,) if self.path is not None else ()) + self.meshes + views

    @property
    def first_light(self) -> int:
        """The GL index of `lighting.lights[0]`: after the rig's lights, if any."""
        return RIG_LIGHTS if self.rig is not None else 0

    def lighting_for(self, view: int = 0) -> Lighting:
        """The lighting of view `view`: the scene's lights with the view's own keys (its
        `lights`), the rig's lights placed for its camera."""
        v = self.views[view]
        own = Lighting(view_lights(self.lighting.lights, v.lights), self.lighting.materials,
                       self.lighting.light_model) if v.lights else self.lighting
        return resolve_lighting(own, self.rig, v.camera.eye, v.camera.center)

    def mesh_for(self, view: int = 0) -> Mesh:
        """The geometry of view `view`: `mesh` with the view's own object transforms."""
        return view_mesh(self.mesh, self.object_vertices, self.views[view].objects)

    def with_materials(self, materials: dict[str, Material]) -> "Scene":
        """The same scene with other materials (by name)."""
        lighting = Lighting(self.lighting.lights, materials, self.lighting.light_model)
        return replace(self, lighting=lighting)


def resolve_lighting(lighting: Lighting, rig: Rig | None, eye, center) -> Lighting:
    """`lighting` with the rig's five lights, placed for a camera at `eye` looking at `center`,
    as GL_LIGHT0..4 before its own lights (the rig may be None)."""
    if rig is None:
        return lighting
    return Lighting(rig.lights(eye, center) + tuple(lighting.lights), lighting.materials,
                    lighting.light_model)


# ----------------------------------------------------------------------------- reading
class SceneError(ValueError):
    """A scene file that cannot be rendered; the message names the file, the key and why."""


RGBA, XYZW, XYZ = "rgba", "xyzw", "xyz"
FLOAT32_MAX = float(np.finfo(np.float32).max)
COORDINATE_MAX = 1e9  # |camera and placement numbers|: keeps every matrix product finite


def _gl_schema(kind: str) -> dict:
    """The scene-file keys of a GL table, from model.fields."""
    out = {}
    for f in FIELDS[kind]:
        out[f.name] = (f.choices if f.choices else bool if f.components == "bool" else
                       f.components if f.components else float)
    return out


_CAMERA = {"projection": ("perspective", "frustum", "ortho"), "fovy": float, "aspect": float,
           "left": float, "right": float, "bottom": float, "top": float, "near": float,
           "far": float, "eye": XYZ, "center": XYZ, "up": XYZ}
SCHEMA = {
    "viewport": {"width": "pos_int", "height": "pos_int"},
    "camera": _CAMERA,
    "light_model": {"preset": str, **_gl_schema("light_model")},
    "render": {"shade_model": ("smooth", "flat", "phong"), "background": XYZ,
               "framebuffer_srgb": bool},
    "light": _gl_schema("light"),
    "material": {"preset": str, **_gl_schema("material"), "back": dict},
    "rig": {"preset": str, **_gl_schema("rig")},
    "object": OBJECT_KEYS,
    "view": {**_CAMERA, "target": str, "mask": str, "weight": float, "encoding": ENCODINGS,
             "exposure": float, "holdout": bool, "lights": list, "objects": list},
    "view_object": PLACEMENT_KEYS,
}
TOP = {"viewport": dict, "camera": dict, "light_model": dict, "render": dict, "lights": list,
       "materials": dict, "rig": dict, "objects": list, "views": list,
       "fit": dict}  # [fit]: provenance and uncertainties a fit writes; rendering ignores it
_FLOAT32_KINDS = ("light", "material", "light_model", "rig")  # GL's own numbers are float32
_SHAPES = {RGBA: (3, 4), XYZW: (4,), XYZ: (3,)}


def _number(value, at: str, limit: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SceneError(f"{at} = {value!r}: expected a number")
    if not np.isfinite(value):
        raise SceneError(f"{at} = {value!r}: must be finite")
    if abs(value) > limit:
        raise SceneError(f"{at} = {value!r}: too large; |value| <= {limit:.3g}")
    return float(value)


def read_table(table, kind: str, where: str) -> dict:
    """Check a TOML table against SCHEMA[kind]: unknown keys, types, finiteness, lengths."""
    if not isinstance(table, dict):
        raise SceneError(f"{where}: expected a table, got {type(table).__name__}")
    schema, out = SCHEMA[kind], {}
    limit = FLOAT32_MAX if kind in _FLOAT32_KINDS else COORDINATE_MAX
    for key, value in table.items():
        at = f"{where}.{key}"
        if key not in schema:
            raise SceneError(f"{at}: unknown key {key!r}; valid keys: {', '.join(schema)}")
        t = schema[key]
        if isinstance(t, tuple):
            if not isinstance(value, str) or value not in t:
                raise SceneError(f"{at} = {value!r}; valid values: {', '.join(map(repr, t))}")
        elif t in _SHAPES:
            n = _SHAPES[t]
            if not isinstance(value, list) or len(value) not in n:
                raise SceneError(f"{at} = {value!r}: expected {' or '.join(map(str, n))} numbers")
            value = [_number(v, f"{at}[{i}]", limit) for i, v in enumerate(value)]
            value += [1.0] if t == RGBA and len(value) == 3 else []
        elif t is float:
            value = _number(value, at, limit)
        elif t in ("pos_int", "count"):
            top = 16384 if t == "pos_int" else 64
            if isinstance(value, bool) or not isinstance(value, int) or not 0 < value <= top:
                raise SceneError(f"{at} = {value!r}: expected an integer in [1, {top}]")
        elif t is bool and not isinstance(value, bool):
            raise SceneError(f"{at} = {value!r}: expected a boolean, true or false")
        elif isinstance(t, type) and not isinstance(value, t):
            raise SceneError(f"{at} = {value!r}: expected {t.__name__}")
        out[key] = value
    return out


def _with_preset(values: dict, group: str, where: str) -> dict:
    name = values.pop("preset", None)
    if name is None:
        return values
    try:
        return {**preset(group, name), **values}
    except PresetError as e:
        raise SceneError(f"{where}.preset = {name!r}: {e}") from None


def _material(table, where: str) -> Material:
    v = _with_preset(read_table(table, "material", where), "materials", where)
    back = v.pop("back", None)
    if back is not None:
        back = _material(back, f"{where}.back")
        if back.back is not None:
            raise SceneError(f"{where}.back.back: a back material has no back of its own")
    return Material.make(**v, back=back)


MATERIAL_NAME_FORBIDDEN = ".[]*{},()"  # they would make parameter paths ambiguous


def _check_material_name(m: str, name: str) -> None:
    if not m or any(c in m for c in MATERIAL_NAME_FORBIDDEN) or m != m.strip():
        raise SceneError(f"{name}: materials.{m!r}: a material name must be non-empty, without "
                         "surrounding spaces and without '.', '[', ']', '*', '{', '}', ',', "
                         "'(' or ')' (they would make parameter paths and patterns such as "
                         "materials.NAME.diffuse ambiguous)")


def _camera(values: dict, width: int, height: int, where: str) -> Camera:
    try:
        return Camera.make(width=width, height=height, **values)
    except CameraError as e:
        raise SceneError(f"{where}: {e}") from None


def _top(doc: dict, key: str, name: str):
    """doc[key] checked against its TOML kind: a table ([key]) or an array of tables ([[key]])."""
    value = doc.get(key, TOP[key]())
    if TOP[key] is list and isinstance(value, dict):
        raise SceneError(f"{name}: {key} is a table; write [[{key}]] (an array of tables, one "
                         f"per entry), not [{key}]")
    if not isinstance(value, TOP[key]):
        raise SceneError(f"{name}: {key} = {value!r}: expected "
                         f"{'[[' + key + ']] entries' if TOP[key] is list else 'a [' + key + '] table'}")
    return value


def loads_scene(text: str, base: Path = Path("."), name: str = "<scene>") -> Scene:
    """Parse scene-file text; relative paths resolve against `base`."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"{name}: not valid TOML: {e}") from None
    for key in doc:
        if key not in TOP:
            raise SceneError(f"{name}: unknown key {key!r}; valid keys: {', '.join(TOP)}")
    vp = read_table(_top(doc, "viewport", name), "viewport", f"{name}: viewport")
    width, height = vp.get("width", 256), vp.get("height", 256)
    cam = read_table(_top(doc, "camera", name), "camera", f"{name}: camera")
    lm = _with_preset(read_table(_top(doc, "light_model", name), "light_model",
                                 f"{name}: light_model"), "light_models", f"{name}: light_model")
    rnd = read_table(_top(doc, "render", name), "render", f"{name}: render")
    rig = None
    if "rig" in doc:
        rig = Rig.make(**_with_preset(read_table(_top(doc, "rig", name), "rig", f"{name}: rig"),
                                      "rigs", f"{name}: rig"))
        if not float(rig.view_scale) > 0:
            raise SceneError(f"{name}: rig.view_scale = {float(rig.view_scale)} must be > 0")
    lights_raw = _top(doc, "lights", name)
    first = RIG_LIGHTS if rig is not None else 0
    if first + len(lights_raw) > MAX_LIGHTS:
        raise SceneError(f"{name}: lights: {first + len(lights_raw)} lights "
                         f"({first} from the rig); OpenGL has at most {MAX_LIGHTS}")
    lights = tuple(Light.make(first + i, **read_table(t, "light", f"{name}: lights[{i}]"))
                   for i, t in enumerate(lights_raw))
    tables = _top(doc, "materials", name)
    for m in tables:
        _check_material_name(m, name)
    materials = {m: _material(t, f"{name}: materials.{m}") for m, t in tables.items()}
    lighting = Lighting(lights, materials, LightModel.make(**lm))
    try:
        validate(lighting, name)
    except StateError as e:
        raise SceneError(str(e)) from None
    objects = _top(doc, "objects", name)
    mesh, offsets = _mesh(objects, base, name, tuple(materials))
    obj_files = tuple(base / t["mesh"] for t in objects
                      if isinstance(t.get("mesh"), str) and t["mesh"].lower().endswith(".obj"))
    views = []
    for i, t in enumerate(_top(doc, "views", name)):
        where = f"{name}: views[{i}]"
        v = read_table(t, "view", where)
        files = {k: base / v.pop(k) for k in ("target", "mask") if k in v}
        extra = {k: v.pop(k) for k in ("weight", "encoding", "exposure", "holdout") if k in v}
        if "lights" in v:
            extra["lights"] = _view_lights(v.pop("lights"), lights, first, where)
        if "objects" in v:
            extra["objects"] = _view_objects(v.pop("objects"), len(objects), where)
        for k in ("weight", "exposure"):
            if k in extra and not extra[k] > 0:
                raise SceneError(f"{where}.{k} = {extra[k]}: must be > 0")
        if extra.get("exposure", 1.0) != 1.0 and extra.get("encoding", "display") != "linear":
            raise SceneError(f"{where}.exposure = {extra['exposure']:g}: an exposure scales a "
                             "linear target (encoding = \"linear\"); this view's target is "
                             "displayed as it is (encoding = \"display\"), so leave exposure "
                             "out or set encoding = \"linear\"")
        views.append(View(_camera({**cam, **v}, width, height, where), **files, **extra))
    if not views:
        views = [View(_camera(cam, width, height, f"{name}: camera"))]
    return Scene(width, height, lighting, mesh, tuple(views), rnd.get("shade_model", "smooth"),
                 tuple(rnd.get("background", (0.0, 0.0, 0.0))), rig, None, obj_files,
                 rnd.get("framebuffer_srgb", False), offsets)


def _entries(values: list, count: int, what: str, where: str) -> None:
    """A view's `lights` or `objects` list: at most `count` tables (one per scene entry)."""
    if len(values) > count:
        raise SceneError(f"{where}.{what}[{count}]: the scene has {count} [[{what}]] "
                         f"entr{'y' if count == 1 else 'ies'}, so a view's {what} list has at "
                         f"most {count} (entry k changes the scene's k-th [[{what}]] entry; "
                         "{} leaves one as it is)")


def _view_lights(values: list, lights: tuple[Light, ...], first: int, where: str) -> tuple:
    """The view's own keys of each [[lights]] entry (model.perview), checked like GL's."""
    if len(values) > len(lights) and first:
        raise SceneError(f"{where}.lights[{len(lights)}]: the scene has {len(lights)} "
                         f"[[lights]] entries after the rig's {first} lights; a view's lights "
                         "list addresses the [[lights]] entries only (entry k is GL_LIGHT"
                         f"{first} + k), the rig's lights are placed for each view already")
    _entries(values, len(lights), "lights", where)
    out = []
    for k, t in enumerate(values):
        at = f"{where}.lights[{k}]"
        own = leaves("light", read_table(t, "light", at), first + k, fill=False)
        try:
            check_all(view_light(lights[k], own), "light", at)
        except StateError as e:
            raise SceneError(str(e)) from None
        out.append(own)
    return tuple(out)


def _view_objects(values: list, count: int, where: str) -> tuple:
    """The view's own transform of each [[objects]] entry ((4, 4) or None)."""
    _entries(values, count, "objects", where)
    out = []
    for k, t in enumerate(values):
        at = f"{where}.objects[{k}]"
        v = read_table(t, "view_object", at)
        try:
            out.append(placement(v.get("rotate"), v.get("translate")) if v else None)
        except ObjectError as e:
            raise SceneError(f"{at}.{e}") from None
    return tuple(out)


def _mesh(objects: list, base: Path, name: str, materials: tuple[str, ...]) -> tuple:
    """The scene's objects, in draw order, as one Mesh over the defined materials, and where
    each object's vertices start in it (and the end)."""
    if not objects:
        raise SceneError(f"{name}: objects: at least one [[objects]] entry is needed")
    meshes = []
    for i, t in enumerate(objects):
        where = f"{name}: objects[{i}]"
        try:
            m = load_object(read_table(t, "object", where), base)
        except ObjectError as e:
            raise SceneError(f"{where}.{e}") from None
        except SceneError:
            raise
        except (MeshError, ValueError, TypeError) as e:
            raise SceneError(f"{where}: {e}") from None
        missing = [n for n in m.material_names if n not in materials]
        if missing:
            raise SceneError(f"{where} uses material(s) {missing} that [materials] does not "
                             f"define; defined: {list(materials)}")
        meshes.append(m)
    return merge(meshes, materials), tuple(int(x) for x in
                                           np.cumsum([0] + [len(m.positions) for m in meshes]))


def load_scene(path) -> Scene:
    """Read a scene file; errors name the file and the key."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise SceneError(f"{path}: cannot read the scene file ({e.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise SceneError(f"{path}: not a text (UTF-8) scene file: byte {e.start} is "
                         f"0x{raw[e.start]:02x}") from None
    return replace(loads_scene(text, path.parent, str(path)), path=path)
