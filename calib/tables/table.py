"""The parameter table of a scene file: the document every export format writes.

`build_table(scene_path, view)` is the table of any scene (a set of preset materials, or a
fit); `load_table(path)` reads a TOML or JSON one back, numbers as float32. The document,
`schema = 1`:

    source      the exported scene file, its sha256, the view, toolkit version, date, shade model,
                framebuffer_srgb (GL_FRAMEBUFFER_SRGB on an sRGB-capable framebuffer; a table
                without it is read as false)
    fit         only for a fitted scene (its `[fit]` table, calib.tables.record): the input
                scene, the targets with their sha256, toolkit, date, solver status, steps,
                loss, image_errors, and (since 0.2) the fit's options and provenance
    light_model ambient, local_viewer, two_side
    materials   NAME -> ambient, diffuse, specular, emission (RGBA), shininess, optional back
    rig         only with a rig: its colors, factors, view_scale, falloff and effective attenuation
    lights      GL_LIGHT0.. as `scene.lighting_for(view)` sets them (view `view`'s own light
                keys in place, the rig's lights placed for its camera): index, path ("rig" for
                the rig's lights, else `lights[N]`, N the GL index), then every glLight field;
                a light whose values view `view` sets (its `lights` entry K) adds `view_light`
                = "views[V].lights[K]" and `view_keys`, the keys it sets there
    parameters  only for a fit: parameter path -> value, stderr, ci_low, ci_high, identified
                (lists, a scalar a list of one), as the fit wrote them
    unidentified  only where a fitted value is not identified: `meaning`, and `values` (one
                "ROW: columns" string per row); each such row (material, light, ...) also holds
                `unidentified = [its columns]` beside the values (calib.tables.identified)
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

from model.scene import load_scene

from .. import __version__
from .identified import flag
from .numbers import f32_float
from .presets import TableError, as_float32, values
from .record import now, read_fit, sha256

SCHEMA = 1
SUPPORTED_SCHEMAS = (1,)       # versions of the table document that load_table reads


def _schema_error(path, got) -> TableError:
    return TableError(f"{path}: schema = {got!r} is not a supported version; supported "
                      f"versions: {', '.join(map(str, SUPPORTED_SCHEMAS))}")


def build_table(scene_path, view: int = 0) -> dict:
    """The schema-1 document of scene file `scene_path`, lights placed for view `view`."""
    path = Path(scene_path)
    scene = load_scene(path)
    if not 0 <= view < len(scene.views):
        raise TableError(f"--view {view}: {path} has {len(scene.views)} view(s), valid: "
                         f"0..{len(scene.views) - 1}")
    fit = read_fit(path)
    lighting = scene.lighting_for(view)
    table = {"schema": SCHEMA,
             "source": {"scene": str(path), "sha256": sha256(path), "view": view,
                        "toolkit": __version__, "exported": now(),
                        "shade_model": scene.shade_model,
                        "framebuffer_srgb": scene.framebuffer_srgb}}
    if fit is not None:
        table["fit"] = {k: v for k, v in fit.items() if k != "parameters"}
    table["light_model"] = values(lighting.light_model, "light_model")
    table["materials"] = {n: values(m, "material") for n, m in lighting.materials.items()}
    if scene.rig is not None:
        table["rig"] = values(scene.rig, "rig")
        table["rig"].setdefault("attenuation", f32_float(scene.rig.atten()))
    table["lights"] = [{"index": i, "path": "rig" if i < scene.first_light else f"lights[{i}]",
                        **_own(scene, view, i), **values(light, "light")}
                       for i, light in enumerate(lighting.lights)]
    if fit is not None and fit["parameters"]:
        table["parameters"] = fit["parameters"]
    return flag(table)


def _own(scene, view: int, i: int) -> dict:
    """`view_light` and `view_keys` of GL light i where view `view` sets keys of it."""
    k, own = i - scene.first_light, scene.views[view].lights
    if not 0 <= k < len(own) or not own[k]:
        return {}
    return {"view_light": f"views[{view}].lights[{k}]", "view_keys": sorted(own[k])}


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
        raise _schema_error(path, doc.get("schema") if isinstance(doc, dict) else None)
    try:
        doc["light_model"] = as_float32(doc["light_model"], "light_model")
        doc["materials"] = {n: as_float32(m, "material") for n, m in doc["materials"].items()}
        doc["lights"] = [as_float32(light, "light") for light in doc["lights"]]
        if "rig" in doc:
            doc["rig"] = as_float32(doc["rig"], "rig")
    except (KeyError, ValueError, TypeError, AttributeError) as e:
        raise TableError(f"{path}: malformed table: {e}") from None
    return doc
