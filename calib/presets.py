"""The thesis' materials, light rig and light model as data, and the one table of GL fields.

The presets live in `model/presets.toml` (seed, section 3.3, exactly as its C code sets them);
nothing here repeats a number. Scene files name them (`[materials.steel] preset = "steel"`,
`[rig] preset = "thesis"`, `[light_model] preset = "thesis"`); code loads them by name:

    material_preset("masonry")    -> Material
    rig_preset("thesis")          -> Rig
    light_model_preset("thesis")  -> LightModel
    preset_names("materials")     -> ("masonry", "concrete", "aluminum", "wood", "steel")

`FIELDS` lists, per kind of state ("material", "light", "light_model", "rig"), every constant in
GL's order with its components and its glMaterial/glLight/glLightModel name. Every export
format (calib/export.py) is generated from it, and `values`/`from_values` turn model objects
into plain tables and back. Numbers are float32 throughout; `f32_repr` is the shortest decimal
that reads back as the same float32, so a written table reproduces its values bit for bit.

Preset tables in and out: `build_table(scene_path, view)` is the parameter table of a scene file
(any scene: a set of preset materials, or a fit), a plain dict that calib/export.py writes;
`load_table(path)` reads a TOML or JSON one back and `materials_from_table` turns it into
Materials again. The document, `schema = 1`:

    source      the exported scene file, its sha256, the view, toolkit version, date, shade model
    fit         only for a fitted scene (its `[fit]` table): the input scene, the targets with
                their sha256, toolkit, date, solver status, steps, loss, image_errors
    light_model ambient, local_viewer, two_side
    materials   NAME -> ambient, diffuse, specular, emission (RGBA), shininess, optional back
    rig         only with a rig: its colors, factors, view_scale and effective attenuation
    lights      GL_LIGHT0.. as `scene.lighting_for(view)` places them: index, path ("rig" for
                the rig's lights, else `lights[N]`, N the GL index), then every glLight field
    parameters  only for a fit: parameter path -> value, stderr, ci_low, ci_high, identified
                (lists, a scalar a list of one), as the fit wrote them
"""

from __future__ import annotations

import hashlib
import json
import os
import time
import tomllib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from model.rig import Rig
from model.scene import PRESETS_FILE, load_scene
from model.state import Light, LightModel, Material

from . import __version__

SCHEMA = 1
SUPPORTED_SCHEMAS = (1,)       # versions of the table document that load_table reads
FIT_SCHEMAS = (1,)             # versions of a fitted scene's [fit] table
UNCERTAINTY = ("value", "stderr", "ci_low", "ci_high", "identified")


@dataclass(frozen=True)
class Field:
    """One GL constant: `name` as in the scene file; `components` "rgba", "xyzw", "xyz" (a
    vector), "" (a float scalar), "bool" or "str"; `gl` the pname the C header passes."""

    name: str
    components: str
    gl: str | None = None

    @property
    def numeric(self) -> bool:
        return self.components not in ("bool", "str")

    @property
    def size(self) -> int:
        """Number of floats (1 for a scalar, 0 for bool/str)."""
        return len(self.components) or int(self.numeric)

    def columns(self) -> list[str]:
        """Flat column names: `diffuse_r` .. `diffuse_a`, or the name for a scalar."""
        if len(self.components) > 1 and self.numeric:
            return [f"{self.name}_{c}" for c in self.components]
        return [self.name]


_COLORS = tuple(Field(k, "rgba", f"GL_{k.upper()}") for k in ("ambient", "diffuse", "specular"))
_SCALARS = ("spot_exponent", "spot_cutoff", "constant_attenuation", "linear_attenuation",
            "quadratic_attenuation")
FIELDS: dict[str, tuple[Field, ...]] = {
    "material": _COLORS + (Field("emission", "rgba", "GL_EMISSION"),
                           Field("shininess", "", "GL_SHININESS")),
    "light": (Field("enabled", "bool"), Field("frame", "str")) + _COLORS + (
        Field("position", "xyzw", "GL_POSITION"),
        Field("spot_direction", "xyz", "GL_SPOT_DIRECTION"))
        + tuple(Field(k, "", f"GL_{k.upper()}") for k in _SCALARS),
    "light_model": (Field("ambient", "rgba", "GL_LIGHT_MODEL_AMBIENT"),
                    Field("local_viewer", "bool", "GL_LIGHT_MODEL_LOCAL_VIEWER"),
                    Field("two_side", "bool", "GL_LIGHT_MODEL_TWO_SIDE")),
    "rig": _COLORS + (Field("factors", "xyz"), Field("view_scale", ""),
                      Field("attenuation", "")),
}
_MAKERS = {"material": Material.make, "light_model": LightModel.make, "rig": Rig.make}


class TableError(ValueError):
    """A fitted scene or parameter table that cannot be read; the message names the file."""


class PresetError(KeyError):
    """An unknown preset name or kind; the message lists the valid ones."""

    def __str__(self) -> str:
        return str(self.args[0])


def f32_repr(x) -> str:
    """The shortest decimal that reads back (as C, TOML, JSON or CSV) as the float32 of `x`:
    `f32_repr(0.614) == "0.614"`, always with a '.' ("1.0", "1.0e-07"). Independent of
    numpy's print options (legacy="1.13", which some libraries set, prints 8 digits)."""
    v = np.float32(x)
    if v == 0 or 1e-4 <= abs(v) < 1e16:
        return np.format_float_positional(v, unique=True, trim="0")
    return np.format_float_scientific(v, unique=True, trim="0")


def f32_float(x) -> float:
    """`x` as float32, returned as the Python float of its shortest decimal (0.614, not
    0.6140000224113464), so JSON and TOML writers print the short form."""
    return float(f32_repr(x))


def values(obj, kind: str) -> dict:
    """A model object (Material, Light, LightModel, Rig) as a plain dict of FIELDS[kind]:
    floats for scalars, lists of floats for vectors, bools and strings as they are; a field
    that is None (a rig following the thesis attenuation rule) is left out. A material's
    back material is added under "back"."""
    out = {}
    for f in FIELDS[kind]:
        v = getattr(obj, f.name)
        if v is None:
            continue
        if not f.numeric:
            out[f.name] = bool(v) if f.components == "bool" else str(v)
        elif f.components:
            out[f.name] = [f32_float(c) for c in np.asarray(v, np.float32).reshape(-1)]
        else:
            out[f.name] = f32_float(np.asarray(v, np.float32).reshape(()))
    if kind == "material" and obj.back is not None:
        out["back"] = values(obj.back, "material")
    return out


def as_float32(d: dict, kind: str) -> dict:
    """`d` (as `values` writes it, or read from a file) with numeric fields as float32
    (np.ndarray of the field's size, or np.float32 for scalars); "back" recursively."""
    out = dict(d)
    for f in FIELDS[kind]:
        if f.numeric and f.name in out:
            a = np.asarray(out[f.name], np.float32)
            if a.shape != ((f.size,) if f.components else ()):
                raise ValueError(f"{f.name} = {out[f.name]!r}: expected "
                                 f"{f.size if f.components else 'one'} number(s)")
            out[f.name] = a if f.components else np.float32(a)
    if kind == "material" and "back" in out:
        out["back"] = as_float32(out["back"], "material")
    return out


def from_values(d: dict, kind: str, index: int = 0):
    """The model object of a `values` dict (Material with its back, Light number `index`,
    LightModel or Rig); keys it lacks take OpenGL's (or the rig's) defaults."""
    known = {f.name for f in FIELDS[kind]}
    kw = {k: v if isinstance(v, (bool, str)) else np.asarray(v, np.float32)
          for k, v in d.items() if k in known}
    if kind == "light":
        return Light.make(index, **kw)
    if kind == "material" and "back" in d:
        kw["back"] = from_values(d["back"], "material")
    return _MAKERS[kind](**kw)


def materials_from_table(table: dict) -> dict[str, Material]:
    """The materials of an exported table (export.load_table) or of a preset table, by name:
    an exported set of fitted materials is a preset table of its own."""
    return {name: from_values(d, "material") for name, d in table["materials"].items()}


# ------------------------------------------------------------------------------- the presets
_GROUPS = {"materials": "material", "rigs": "rig", "light_models": "light_model"}


@lru_cache(maxsize=1)
def _table() -> dict:
    with open(PRESETS_FILE, "rb") as f:
        return tomllib.load(f)


def preset_names(kind: str = "materials") -> tuple[str, ...]:
    """Names of the shipped presets of `kind`: "materials", "rigs" or "light_models"."""
    if kind not in _GROUPS:
        raise PresetError(f"unknown preset kind {kind!r}; valid kinds: {', '.join(_GROUPS)}")
    return tuple(_table().get(kind, {}))


def preset_values(kind: str, name: str) -> dict:
    """The raw table of preset `name` of `kind` (as model/presets.toml writes it)."""
    table = _table().get(kind, {}) if kind in _GROUPS else None
    if table is None:
        raise PresetError(f"unknown preset kind {kind!r}; valid kinds: {', '.join(_GROUPS)}")
    if name not in table:
        raise PresetError(f"unknown {kind[:-1].replace('_', ' ')} preset {name!r}; valid "
                          f"presets: {', '.join(table)} (from {PRESETS_FILE})")
    return dict(table[name])


def material_preset(name: str) -> Material:
    """The thesis material `name` (masonry, concrete, aluminum, wood, steel), seed 3.3.3;
    emission keeps OpenGL's default (0, 0, 0, 1), which the thesis never sets."""
    return from_values(preset_values("materials", name), "material")


def rig_preset(name: str = "thesis") -> Rig:
    """The light rig `name` (seed 3.3.1): shared colors, placement factors, view scale."""
    return from_values(preset_values("rigs", name), "rig")


def light_model_preset(name: str = "thesis") -> LightModel:
    """The light model `name` (seed 3.3.2): global ambient, local viewer, two-sided."""
    return from_values(preset_values("light_models", name), "light_model")


# ------------------------------------------------------- the parameter table of a scene file
def _schema_error(path, where: str, got, supported) -> TableError:
    return TableError(f"{path}: {where}schema = {got!r} is not a supported version; supported "
                      f"versions: {', '.join(map(str, supported))}")


def read_fit(path) -> dict | None:
    """The validated `[fit]` table of a fitted scene file, or None. Parameter entries have every
    field as a list (a scalar parameter is a list of one)."""
    path = Path(path)
    with open(path, "rb") as f:
        fit = tomllib.load(f).get("fit")
    if fit is None:
        return None
    if not isinstance(fit, dict):
        raise TableError(f"{path}: [fit] must be a table")
    if fit.get("schema") not in FIT_SCHEMAS or isinstance(fit.get("schema"), bool):
        raise _schema_error(path, "[fit].", fit.get("schema"), FIT_SCHEMAS)
    params, entries = {}, fit.get("parameters", {})
    if not isinstance(entries, dict):
        raise TableError(f"{path}: [fit.parameters] must be a table of parameter paths")
    for name, entry in entries.items():
        bad = set(entry) - set(UNCERTAINTY) if isinstance(entry, dict) else {"(not a table)"}
        if bad or "value" not in entry:
            raise TableError(f"{path}: [fit.parameters.{name!r}] needs 'value' and may have "
                             f"{', '.join(UNCERTAINTY[1:])}; got {sorted(bad) or 'no value'}")
        params[name] = {k: v if isinstance(v, list) else [v] for k, v in entry.items()}
    return {**{k: v for k, v in fit.items() if k != "parameters"}, "parameters": params}


def _now() -> str:
    t = float(os.environ.get("SOURCE_DATE_EPOCH", time.time()))
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(t))


def build_table(scene_path, view: int = 0) -> dict:
    """The schema-1 document of scene file `scene_path`, lights placed for view `view`."""
    path = Path(scene_path)
    scene = load_scene(path)
    if not 0 <= view < len(scene.views):
        raise TableError(f"--view {view}: {path} has {len(scene.views)} view(s), valid: "
                         f"0..{len(scene.views) - 1}")
    fit = read_fit(path)
    lighting = scene.lighting_for(view)
    first = 5 if scene.rig is not None else 0
    table = {"schema": SCHEMA,
             "source": {"scene": str(path), "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
                        "view": view, "toolkit": __version__, "exported": _now(),
                        "shade_model": scene.shade_model}}
    if fit is not None:
        table["fit"] = {k: v for k, v in fit.items() if k != "parameters"}
    table["light_model"] = values(lighting.light_model, "light_model")
    table["materials"] = {n: values(m, "material") for n, m in lighting.materials.items()}
    if scene.rig is not None:
        table["rig"] = values(scene.rig, "rig")
        table["rig"].setdefault("attenuation", f32_float(scene.rig.atten()))
    table["lights"] = [{"index": i, "path": "rig" if i < first else f"lights[{i}]",
                        **values(light, "light")} for i, light in enumerate(lighting.lights)]
    if fit is not None and fit["parameters"]:
        table["parameters"] = fit["parameters"]
    return table


def load_table(path, fmt: str | None = None) -> dict:
    """Read a table written by `export` as "toml" or "json" (by suffix unless `fmt` is given).
    Material, light, light model and rig numbers come back as float32 (arrays or scalars)."""
    path = Path(path)
    fmt = fmt or path.suffix.lstrip(".").lower()
    if fmt not in ("toml", "json"):
        raise TableError(f"{path}: load_table reads 'toml' or 'json' tables, not {fmt!r}")
    try:
        doc = tomllib.loads(path.read_text()) if fmt == "toml" else json.loads(path.read_text())
    except OSError as e:
        raise TableError(f"{path}: cannot read the table ({e.strerror})") from None
    except ValueError as e:
        raise TableError(f"{path}: not valid {fmt.upper()}: {e}") from None
    if not isinstance(doc, dict) or doc.get("schema") not in SUPPORTED_SCHEMAS \
            or isinstance(doc.get("schema"), bool):
        raise _schema_error(path, "", doc.get("schema") if isinstance(doc, dict) else None,
                            SUPPORTED_SCHEMAS)
    try:
        doc["light_model"] = as_float32(doc["light_model"], "light_model")
        doc["materials"] = {n: as_float32(m, "material") for n, m in doc["materials"].items()}
        doc["lights"] = [as_float32(light, "light") for light in doc["lights"]]
        if "rig" in doc:
            doc["rig"] = as_float32(doc["rig"], "rig")
    except (KeyError, ValueError) as e:
        raise TableError(f"{path}: malformed table: {e}") from None
    return doc


def thesis_prior(scene) -> "State":
    """The scene's state with the thesis' constants where it has them: materials named like a
    preset (masonry, concrete, aluminum, wood, steel), the rig, the light model's ambient."""
    import equinox as eqx

    from .params import State, make_state

    state = make_state(scene)
    mats = {n: (material_preset(n) if n in preset_names("materials") else m)
            for n, m in state.lighting.materials.items()}
    lm = eqx.tree_at(lambda m: m.ambient, state.lighting.light_model,
                     light_model_preset("thesis").ambient)
    lighting = type(state.lighting)(state.lighting.lights, mats, lm)
    rig = state.rig
    if rig is not None:
        r = rig_preset("thesis")
        rig = eqx.tree_at(lambda x: (x.ambient, x.diffuse, x.specular, x.factors),
                          rig, (r.ambient, r.diffuse, r.specular, r.factors))
    return State(lighting, rig, state.first_light)
