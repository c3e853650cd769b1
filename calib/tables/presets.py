"""Presets in: model objects as plain tables and back, the shipped presets by name, and the
thesis' constants as a prior.

The presets themselves are data (model.presets: the thesis' constants, seed section 3.3,
exactly as its C code sets them, and the library fitted to physically based references).
Scene files name them (`[materials.steel] preset = "steel"`, `[rig] preset = "thesis"`,
`[light_model] preset = "thesis"`); code loads them by name:

    material_preset("masonry")    -> Material
    rig_preset("thesis")          -> Rig
    light_model_preset("thesis")  -> LightModel
    preset_names("materials")     -> ("masonry", "concrete", "aluminum", "wood", "steel", ...)

`values`/`from_values` turn model objects into plain tables of the fields of model.fields and
back; numbers are float32 throughout (calib.tables.numbers).
"""

from __future__ import annotations

import numpy as np

from model.fields import FIELDS
from model.presets import PresetError, preset, preset_names  # noqa: F401  (re-exported)
from model.rig import Rig
from model.state import Light, LightModel, Material

from .errors import TableError  # noqa: F401  (re-exported)
from .numbers import f32_float

_MAKERS = {"material": Material.make, "light_model": LightModel.make, "rig": Rig.make}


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
    """The materials of an exported table (calib.tables.table.load_table) or of a preset
    table, by name: an exported set of fitted materials is a preset table of its own."""
    return {name: from_values(d, "material") for name, d in table["materials"].items()}


def material_preset(name: str) -> Material:
    """The material preset `name` (the thesis': masonry, concrete, aluminum, wood, steel, seed
    3.3.3, whose emission keeps OpenGL's default (0, 0, 0, 1); or a measured one)."""
    return from_values(preset("materials", name), "material")


def rig_preset(name: str = "thesis") -> Rig:
    """The light rig `name` (seed 3.3.1): shared colors, placement factors, view scale."""
    return from_values(preset("rigs", name), "rig")


def light_model_preset(name: str = "thesis") -> LightModel:
    """The light model `name` (seed 3.3.2): global ambient, local viewer, two-sided."""
    return from_values(preset("light_models", name), "light_model")


THESIS_MATERIALS = ("masonry", "concrete", "aluminum", "wood", "steel")
