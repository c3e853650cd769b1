"""The values of a parameter table that the images cannot fix, and how every format marks them.

A fit records, per component of each fitted value, whether the target images identify it
(the `identified` lists of the fitted scene's `[fit.parameters]`, from calib.results.diagnosis):
a value in a gauge with another, one whose profile is flat (a highlight no vertex sees), one
with no effect on the images, or one stuck at a bound is not identified. The table carries the
fitted number anyway, so that it draws exactly what the fitted scene renders, and marks it:

    uncertainty(table, "materials.aluminum.specular", field)  -> per component s.e., interval
    marks(table, kind, path, values)   -> {field name: [unidentified columns]} of one row
    rows(table)                        -> (kind, name, path, values) per row, as formats write them
    flag(table)                        -> the table with `unidentified` lists beside the values
    unidentified_values(table)         -> ["materials.aluminum: specular_r ...", ...]

A rig light's colors are the rig's (its row path is "rig"); its position and attenuation
follow from the rig's factors, view scale and attenuation (model.rig), so they are marked
where one of those is not identified.
"""

from __future__ import annotations

from model.fields import FIELDS, Field

from ..problem.paths import Pattern

MEANING = ("not identified: the target images cannot fix this value (another value draws them "
           "as well: a gauge, a flat profile, no effect, or a bound). The number is the fit's, so "
           "the table draws what the fitted scene renders, but it is not a measurement: keep your "
           "preset's value (or one you know) for it, or fit it with images that show it")
"""What a mark means, written once into every format that marks a value."""



class UnidentifiedWarning(UserWarning):
    """A table was written with values the images cannot fix (marked in it)."""


ROW_KIND = {"light_model": "light_model", "material": "material", "back_material": "material",
            "rig": "rig", "light": "light"}
_RIG_SOURCES = {"position": ("factors", "view_scale"),
                **{f"{t}_attenuation": ("attenuation", "view_scale")
                   for t in ("constant", "linear", "quadratic")}}


def uncertainty(table: dict, path: str, f: Field) -> dict | None:
    """{stderr, ci_low, ci_high, identified}: per component of field `f` at parameter path
    `path` (None where the fit has no value), from the first parameter entry of `table` whose
    path or pattern matches; None when none does."""
    for key, entry in table.get("parameters", {}).items():
        if Pattern(key).matches(path) and "stderr" in entry:
            n = len(entry["stderr"])
            pad = [None] * max(f.size - n, 0)
            return {k: list(entry.get(k, [None] * n))[:f.size] + pad
                    for k in ("stderr", "ci_low", "ci_high")} | {
                "identified": list(entry.get("identified", [True] * n))[:f.size] + pad}
    return None


def value_path(path: str, values: dict, name: str) -> str:
    """The parameter path of field `name` of the row at `path` with `values`: a light's value
    that the exported view sets is that view's own (`views[V].lights[K].name`)."""
    if name in values.get("view_keys", ()):
        return f"{values['view_light']}.{name}"
    return f"{path}.{name}"


def row_name(kind: str, name: str, values: dict) -> str:
    """A row's name as the formats print it: a light's GL name and path, and which keys the
    exported view sets for it."""
    if kind != "light":
        return name
    own = f"; {values['view_light']}: {', '.join(values['view_keys'])}" \
        if "view_keys" in values else ""
    return f"{name} ({values['path']}{own})"


def _rig_unidentified(table: dict, name: str) -> bool:
    """Whether any fitted component of the rig's field `name` is not identified."""
    unc = uncertainty(table, f"rig.{name}", next(f for f in FIELDS["rig"] if f.name == name))
    return unc is not None and any(i is not None and not i for i in unc["identified"])


def _field_marks(table: dict, path: str, f: Field, values: dict) -> list[str]:
    """The columns of field `f` in the row at `path` whose value is not identified."""
    if path == "rig" and f.name in _RIG_SOURCES:
        return f.columns() if any(_rig_unidentified(table, s) for s in _RIG_SOURCES[f.name]) \
            else []
    unc = uncertainty(table, value_path(path, values, f.name), f)
    if unc is None:
        return []
    return [col for col, i in zip(f.columns(), unc["identified"]) if i is not None and not i]


def marks(table: dict, kind: str, path: str, values: dict) -> dict[str, list[str]]:
    """{field name: its unidentified columns} for one row of `kind` (a calib.tables.export
    row kind) at parameter path `path` with `values`; fields with none are left out."""
    out = {}
    for f in FIELDS[ROW_KIND[kind]]:
        if f.numeric and f.name in values:
            cols = _field_marks(table, path, f, values)
            if cols:
                out[f.name] = cols
    return out


def marked_columns(table: dict, kind: str, path: str, values: dict) -> list[str]:
    """Every unidentified column of one row (`marks`, flattened in field order)."""
    return [c for cols in marks(table, kind, path, values).values() for c in cols]


def rows(table: dict) -> list[tuple[str, str, str, dict]]:
    """(kind, name, path prefix, values) per row of `table`, as every format writes them:
    materials (back faces as "back_material" rows), lights (named GL_LIGHTn, their path
    "rig" or `lights[n]`), the light model, the rig."""
    out = []
    for name, m in table["materials"].items():
        out.append(("material", name, f"materials.{name}", m))
        if "back" in m:
            out.append(("back_material", name, f"materials.{name}.back", m["back"]))
    out += [("light", f"GL_LIGHT{light['index']}", light["path"], light)
            for light in table["lights"]]
    out.append(("light_model", "light_model", "light_model", table["light_model"]))
    if "rig" in table:
        out.append(("rig", "rig", "rig", table["rig"]))
    return out


def _label(kind: str, name: str, path: str, values: dict) -> str:
    """How `unidentified_values` names a row: its path, a light as `row_name` does."""
    return row_name(kind, name, values) if kind == "light" else path


def unidentified_values(table: dict) -> list[str]:
    """One "ROW: column column ..." string per row of `table` holding a value that is not
    identified (empty: every value of the table is identified, or the scene is not a fit)."""
    out = []
    for kind, name, path, values in rows(table):
        cols = marked_columns(table, kind, path, values)
        if cols:
            out.append(f"{_label(kind, name, path, values)}: {' '.join(cols)}")
    return out


def flag(table: dict) -> dict:
    """`table` with, in each row (material, back material, light, light model, rig) holding a
    value that is not identified, `unidentified = [its columns]`, and at the top an
    `unidentified` table: `meaning` (MEANING) and `values` (`unidentified_values`). A table
    whose every value is identified is returned as it is. Changes `table` in place."""
    found = unidentified_values(table)
    if not found:
        return table
    for kind, _, path, values in rows(table):
        cols = marked_columns(table, kind, path, values)
        if cols:
            values["unidentified"] = cols
    table["unidentified"] = {"meaning": MEANING, "values": found}
    return table
