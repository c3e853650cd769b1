"""The scene file (TOML, DESIGN.md) <-> model objects."""

from __future__ import annotations

import inspect
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .camera import Camera, CameraError
from . import mesh as meshes_
from .mesh import Mesh, MeshError, merge
from .rig import Rig
from .state import MAX_LIGHTS, Light, Lighting, LightModel, Material, StateError, validate


@dataclass(frozen=True)
class View:
    """One image to render or fit: a camera, and optionally a target image, a mask, a weight."""

    camera: Camera
    target: Path | None = None
    mask: Path | None = None
    weight: float = 1.0


@dataclass(frozen=True, eq=False)
class Scene:
    """Everything a render needs. With a `rig`, its five lights are GL_LIGHT0..4 of every view
    and `lighting.lights` follow them (GL_LIGHT5..)."""

    width: int
    height: int
    lighting: Lighting
    mesh: Mesh
    views: tuple[View, ...]
    shade_model: str = "smooth"
    background: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rig: Rig | None = None
    path: Path | None = None

    def lighting_for(self, view: int = 0) -> Lighting:
        """The lighting of view `view`, rig lights placed for its camera."""
        cam = self.views[view].camera
        return resolve_lighting(self.lighting, self.rig, cam.eye, cam.center)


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


PRESETS_FILE = Path(__file__).with_name("presets.toml")
RGBA, XYZW, XYZ = "rgba", "xyzw", "xyz"
SCHEMA = {
    "viewport": {"width": "pos_int", "height": "pos_int"},
    "camera": {"projection": ("perspective", "frustum", "ortho"), "fovy": float,
               "aspect": float, "left": float, "right": float, "bottom": float, "top": float,
               "near": float, "far": float, "eye": XYZ, "center": XYZ, "up": XYZ},
    "light_model": {"preset": str, "ambient": RGBA, "local_viewer": bool, "two_side": bool},
    "render": {"shade_model": ("smooth", "flat"), "background": XYZ},
    "light": {"enabled": bool, "frame": ("world", "eye"), "ambient": RGBA, "diffuse": RGBA,
              "specular": RGBA, "position": XYZW, "spot_direction": XYZ, "spot_exponent": float,
              "spot_cutoff": float, "constant_attenuation": float,
              "linear_attenuation": float, "quadratic_attenuation": float},
    "material": {"preset": str, "ambient": RGBA, "diffuse": RGBA, "specular": RGBA,
                 "emission": RGBA, "shininess": float, "back": dict},
    "rig": {"preset": str, "ambient": RGBA, "diffuse": RGBA, "specular": RGBA, "factors": XYZ,
            "view_scale": float, "attenuation": float},
    "object": {"mesh": str, "material": str, "params": dict, "crease_angle": float,
               "scale": float, "translate": XYZ},
    "view": {"target": str, "mask": str, "weight": float},
}
SCHEMA["view"].update(SCHEMA["camera"])
TOP = ("viewport", "camera", "light_model", "render", "lights", "materials", "rig", "objects",
       "views", "fit")  # [fit]: provenance and uncertainties a fit writes; rendering ignores it


def _read(table, kind: str, where: str) -> dict:
    """Check a TOML table against SCHEMA[kind]: unknown keys, types, finiteness, lengths."""
    if not isinstance(table, dict):
        raise SceneError(f"{where}: expected a table, got {type(table).__name__}")
    schema, out = SCHEMA[kind], {}
    for key, value in table.items():
        at = f"{where}.{key}"
        if key not in schema:
            raise SceneError(f"{at}: unknown key {key!r}; valid keys: {', '.join(schema)}")
        t = schema[key]
        if isinstance(t, tuple):
            if value not in t:
                raise SceneError(f"{at} = {value!r}; valid values: {', '.join(map(repr, t))}")
        elif t in (RGBA, XYZW, XYZ):
            n = {RGBA: (3, 4), XYZW: (4,), XYZ: (3,)}[t]
            ok = isinstance(value, list) and len(value) in n and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
            if not ok:
                raise SceneError(f"{at} = {value!r}: expected {' or '.join(map(str, n))} numbers")
            if not all(np.isfinite(value)):
                raise SceneError(f"{at} = {value!r}: every component must be finite")
            value = [float(v) for v in value] + ([1.0] if t == RGBA and len(value) == 3 else [])
        elif t is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise SceneError(f"{at} = {value!r}: expected a number")
            if not np.isfinite(value):
                raise SceneError(f"{at} = {value!r}: must be finite")
            value = float(value)
        elif t == "pos_int":
            if isinstance(value, bool) or not isinstance(value, int) or not 0 < value <= 16384:
                raise SceneError(f"{at} = {value!r}: expected an integer in [1, 16384]")
        elif not isinstance(value, t):
            raise SceneError(f"{at} = {value!r}: expected {t.__name__}")
        out[key] = value
    return out


def _presets() -> dict:
    with open(PRESETS_FILE, "rb") as f:
        return tomllib.load(f)


def _with_preset(values: dict, group: str, where: str) -> dict:
    name = values.pop("preset", None)
    if name is None:
        return values
    table = _presets()[group]
    if name not in table:
        raise SceneError(f"{where}.preset = {name!r}; valid presets: {', '.join(table)}")
    return {**table[name], **values}


def _material(table, where: str) -> Material:
    v = _with_preset(_read(table, "material", where), "materials", where)
    back = v.pop("back", None)
    if back is not None:
        back = _material(back, f"{where}.back")
        if back.back is not None:
            raise SceneError(f"{where}.back.back: a back material has no back of its own")
    return Material.make(**v, back=back)


def _camera(values: dict, width: int, height: int, where: str) -> Camera:
    try:
        return Camera.make(width=width, height=height, **values)
    except CameraError as e:
        raise SceneError(f"{where}: {e}") from None


def loads_scene(text: str, base: Path = Path("."), name: str = "<scene>") -> Scene:
    """Parse scene-file text; relative paths resolve against `base`."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"{name}: not valid TOML: {e}") from None
    for key in doc:
        if key not in TOP:
            raise SceneError(f"{name}: unknown key {key!r}; valid keys: {', '.join(TOP)}")
    vp = _read(doc.get("viewport", {}), "viewport", f"{name}: viewport")
    width, height = vp.get("width", 256), vp.get("height", 256)
    cam = _read(doc.get("camera", {}), "camera", f"{name}: camera")
    lm = _with_preset(_read(doc.get("light_model", {}), "light_model", f"{name}: light_model"),
                      "light_models", f"{name}: light_model")
    rnd = _read(doc.get("render", {}), "render", f"{name}: render")
    rig = None
    if "rig" in doc:
        rig = Rig.make(**_with_preset(_read(doc["rig"], "rig", f"{name}: rig"), "rigs",
                                      f"{name}: rig"))
        if not float(rig.view_scale) > 0:
            raise SceneError(f"{name}: rig.view_scale = {float(rig.view_scale)} must be > 0")
    lights_raw = doc.get("lights", [])
    first = 5 if rig is not None else 0
    if not isinstance(lights_raw, list) or first + len(lights_raw) > MAX_LIGHTS:
        raise SceneError(f"{name}: lights: {first + len(lights_raw)} lights "
                         f"({first} from the rig); OpenGL has at most {MAX_LIGHTS}")
    lights = tuple(Light.make(first + i, **_read(t, "light", f"{name}: lights[{i}]"))
                   for i, t in enumerate(lights_raw))
    materials = {m: _material(t, f"{name}: materials.{m}")
                 for m, t in doc.get("materials", {}).items()}
    lighting = Lighting(lights, materials, LightModel.make(**lm))
    try:
        validate(lighting, name)
    except StateError as e:
        raise SceneError(str(e)) from None
    objects = doc.get("objects", [])
    if not isinstance(objects, list) or not objects:
        raise SceneError(f"{name}: objects: at least one [[objects]] entry is needed")
    meshes = []
    for i, t in enumerate(objects):
        values = _read(t, "object", f"{name}: objects[{i}]")
        scale = values.pop("scale", 1.0)
        if not scale > 0:
            raise SceneError(f"{name}: objects[{i}].scale = {scale}: must be > 0")
        m = _object(values, base, f"{name}: objects[{i}]")
        offset = np.asarray(values.get("translate", (0.0, 0.0, 0.0)))
        meshes.append(replace(m, positions=m.positions * scale + offset))
    names = tuple(materials)
    for i, m in enumerate(meshes):
        missing = [n for n in m.material_names if n not in materials]
        if missing:
            raise SceneError(f"{name}: objects[{i}] uses material(s) {missing} that "
                             f"[materials] does not define; defined: {list(names)}")
    mesh = merge(meshes, names)
    views = []
    for i, t in enumerate(doc.get("views", [])):
        v = _read(t, "view", f"{name}: views[{i}]")
        files = {k: base / v.pop(k) for k in ("target", "mask") if k in v}
        weight = v.pop("weight", 1.0)
        if not weight > 0:
            raise SceneError(f"{name}: views[{i}].weight = {weight}: must be > 0")
        views.append(View(_camera({**cam, **v}, width, height, f"{name}: views[{i}]"),
                          files.get("target"), files.get("mask"), weight))
    if not views:
        views = [View(_camera(cam, width, height, f"{name}: camera"))]
    return Scene(width, height, lighting, mesh, tuple(views), rnd.get("shade_model", "smooth"),
                 tuple(rnd.get("background", (0.0, 0.0, 0.0))), rig, None)


def _object(values: dict, base: Path, where: str) -> Mesh:
    from . import shapes  # noqa: PLC0415  (procedural shapes are only needed here)

    if "mesh" not in values:
        raise SceneError(f"{where}.mesh: missing; give an OBJ path or one of the built-in "
                         f"shapes {', '.join(shapes.SHAPES)}")
    values = {k: v for k, v in values.items() if k != "translate"}
    ref, material = values["mesh"], values.get("material", "default")
    crease = values.get("crease_angle", 30.0)
    try:
        if ref.lower().endswith(".obj"):
            if "params" in values:
                raise SceneError(f"{where}.params: only built-in shapes take params")
            return meshes_.load_obj(base / ref, material, crease)
        if ref not in shapes.SHAPES:
            raise SceneError(f"{where}.mesh = {ref!r}: not an .obj path and not a built-in "
                             f"shape; shapes: {', '.join(shapes.SHAPES)}")
        params = dict(values.get("params", {}))
        if "material" in values:
            if "material" not in inspect.signature(shapes.SHAPES[ref]).parameters:
                raise SceneError(f"{where}.material: the built-in shape {ref!r} has its own "
                                 "materials; define them under [materials] instead")
            params["material"] = material
        return shapes.make_shape(ref, **params)
    except (MeshError, ValueError, TypeError) as e:
        if isinstance(e, SceneError):
            raise
        raise SceneError(f"{where}: {e}") from None


def load_scene(path) -> Scene:
    """Read a scene file; errors name the file and the key."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise SceneError(f"{path}: cannot read the scene file ({e.strerror})") from None
    return replace(loads_scene(text, path.parent, str(path)), path=path)
