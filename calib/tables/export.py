"""Fitted constants as a parameter table a renderer uses: C header, TOML, JSON, CSV, Markdown.

    table = build_table("fitted.toml", view=0)    # the schema-1 document (calib.tables.table)
    text  = dumps(table, "c")                     # or "toml", "json", "csv", "md"
    export("fitted.toml", "c", "lighting.h", force=False, view=0)
    load_table("lighting.json")                   # back, numbers as float32

Every format is generated from the one table of GL fields (model.fields); every number is
written as the shortest decimal of its float32 (calib.tables.numbers), so C, TOML, JSON and
CSV read back as the scene's float32 bit for bit. The C header: calib.tables.cheader.
"""

from __future__ import annotations

import csv
import io
import json
import re
from pathlib import Path

from model.fields import FIELDS, Field

from ..problem.paths import Pattern
from .io import OutputError, atomic_write
from .numbers import f32_repr, plain, toml_text  # noqa: F401  (toml_text re-exported)
from .presets import TableError
from .table import SCHEMA, build_table, load_table  # noqa: F401  (re-exported)

FORMATS = ("c", "toml", "json", "csv", "md")
_ROW_KIND = {"light_model": "light_model", "material": "material", "back_material": "material",
             "rig": "rig", "light": "light"}


class ExportError(TableError):
    """A table that cannot be written in the asked format; the message says why and what to do."""


def cell_texts(v, f: Field) -> list[str]:
    """The text of value `v` of field `f`, one string per component."""
    if f.components == "bool":
        return ["true" if v else "false"]
    if not f.numeric:
        return [str(v)]
    return [f32_repr(x) for x in (v if f.components else [v])]


# ------------------------------------------------------------------------- rows and uncertainty
def _rows(table: dict) -> list[tuple[str, str, str, dict]]:
    """(kind, name, path prefix, values) per row: materials (back faces as "back_material"
    rows), lights, the light model, the rig."""
    rows = []
    for name, m in table["materials"].items():
        rows.append(("material", name, f"materials.{name}", m))
        if "back" in m:
            rows.append(("back_material", name, f"materials.{name}.back", m["back"]))
    rows += [("light", f"GL_LIGHT{light['index']}", light["path"], light)
             for light in table["lights"]]
    rows.append(("light_model", "light_model", "light_model", table["light_model"]))
    if "rig" in table:
        rows.append(("rig", "rig", "rig", table["rig"]))
    return rows


def _uncertainty(table: dict, path: str, f: Field) -> tuple[list, list] | None:
    """(stderr, identified) per component of `f` at `path` (None where the fit has no value),
    from the first parameter entry whose path or pattern matches; None when none does."""
    for key, entry in table.get("parameters", {}).items():
        if Pattern(key).matches(path) and "stderr" in entry:
            pad = [None] * max(f.size - len(entry["stderr"]), 0)
            return (list(entry["stderr"]) + pad,
                    list(entry.get("identified", [True] * len(entry["stderr"]))) + pad)
    return None


def _err(x, identified) -> str:
    return "–" if x is None else (f"{float(x):.2g}" if identified else "n.i.")


def _columns(table: dict, rows) -> tuple[list[dict], list[str]]:
    """Flat cells per row (values and `_stderr` columns) and the ordered column names."""
    order, out = ["kind", "name", "path"], []
    for kind, name, path, vals in rows:
        cells = {"kind": kind, "name": name, "path": path}
        for f in FIELDS[_ROW_KIND[kind]]:
            if f.name not in vals:
                continue
            unc = _uncertainty(table, f"{path}.{f.name}", f)
            for i, (col, cell) in enumerate(zip(f.columns(), cell_texts(vals[f.name], f))):
                cells[col] = cell
                if unc is not None and unc[0][i] is not None:
                    cells[f"{col}_stderr"] = repr(float(unc[0][i]))
        out.append(cells)
    for kind in dict.fromkeys(r[0] for r in rows):
        for f in FIELDS[_ROW_KIND[kind]]:
            for col in f.columns():
                order += [c for c in (col, f"{col}_stderr") if c not in order
                          and any(c in cells for cells in out)]
    return out, order


def to_csv(table: dict) -> str:
    """One row per material (and back material), light, light model and rig, told apart by
    the `kind` column; one column per component (`diffuse_r`..`diffuse_a`, empty where a kind
    has no such constant), `<column>_stderr` beside each column the fit gave a stderr for."""
    cells, order = _columns(table, _rows(table))
    buf = io.StringIO()
    writer = csv.DictWriter(buf, order, lineterminator="\n")
    writer.writeheader()
    writer.writerows(cells)
    return buf.getvalue()


_MD_SECTIONS = (("Materials", ("material", "back_material")), ("Lights", ("light",)),
                ("Light model", ("light_model",)), ("Rig", ("rig",)))


def to_md(table: dict) -> str:
    """Markdown: provenance and fit quality, then one table per kind of state; a vector is one
    "r g b a" cell, and a fitted constant gets a "±" column of standard errors."""
    src, fit = table["source"], table.get("fit")
    out = [f"# Parameter table: `{src['scene']}`", "",
           f"- exported by calib {src['toolkit']} on {src['exported']}, view {src['view']}, "
           f"sha256 `{src['sha256']}`"]
    if fit is not None:
        out.append(f"- fit of `{fit.get('scene', '?')}` by calib {fit.get('toolkit', '?')} on "
                   f"{fit.get('date', '?')}: status {fit.get('status', '?')}, "
                   f"{fit.get('steps', '?')} steps, loss {fit.get('loss', '?')}")
        errors = ", ".join(f"{k} {v:.4g}" if isinstance(v, (int, float)) else f"{k} {v}"
                           for k, v in fit.get("image_errors", {}).items())
        out += [f"- image errors: {errors}"] if errors else []
        out += [f"- target `{t.get('path')}` sha256 `{t.get('sha256')}`"
                for t in fit.get("targets", [])]
        out.append("- ± is one standard error per component; n.i.: not identified by the images")
    rows = _rows(table)
    for title, kinds in _MD_SECTIONS:
        sel = [r for r in rows if r[0] in kinds]
        if not sel:
            continue
        fields = FIELDS[_ROW_KIND[kinds[0]]]
        header, lines = ["name"] + [h for f in fields for h in (f.name, "±")], []
        for kind, name, path, vals in sel:
            line = [f"{name} (back)" if kind == "back_material" else
                    f"{name} ({vals['path']})" if kind == "light" else name]
            for f in fields:         # a value column, then its ± column (empty unless fitted)
                unc = _uncertainty(table, f"{path}.{f.name}", f)
                line.append(" ".join(cell_texts(vals[f.name], f)) if f.name in vals else "")
                line.append("" if unc is None else " ".join(map(_err, *unc)))
            lines.append([c.replace("|", "\\|") for c in line])
        keep = [i for i in range(len(header)) if header[i] != "±"
                or any(line[i] for line in lines)]
        out += ["", f"## {title}", "", *("| " + " | ".join(r[i] for i in keep) + " |"
                                          for r in [header, ["---"] * len(header)] + lines)]
    return "\n".join(out) + "\n"


def to_toml(table: dict) -> str:
    """The document as TOML, with a comment line saying what it is (`toml_text`)."""
    return f"# calib parameter table, schema {SCHEMA}\n" + toml_text(table)


def to_json(table: dict) -> str:
    """The document as JSON, indented."""
    return json.dumps(plain(table), indent=2) + "\n"


def dumps(table: dict, fmt: str, guard: str = "CALIB_PARAMETERS_H") -> str:
    """The text of `table` in format `fmt` (one of FORMATS); `guard` names the C include guard."""
    if fmt == "c":
        from .cheader import to_c

        return to_c(table, guard)
    writers = {"toml": to_toml, "json": to_json, "csv": to_csv, "md": to_md}
    if fmt not in writers:
        raise ExportError(f"unknown format {fmt!r}; valid formats: {', '.join(FORMATS)}")
    return writers[fmt](table)


def guard_for(output) -> str:
    """The include guard of a header written to `output`: CALIB_ and its file name as a C
    identifier ("lighting.h" -> CALIB_LIGHTING_H)."""
    g = re.sub(r"[^0-9A-Za-z]+", "_", Path(output).name).strip("_").upper()
    return f"CALIB_{g}" if g else "CALIB_PARAMETERS_H"


def export(scene_path, fmt: str, output, force: bool = False, view: int = 0) -> Path:
    """Write scene file `scene_path` as a `fmt` table to `output`, atomically; an existing
    `output` is replaced only with `force` (else OutputError, the old file untouched)."""
    output = Path(output)
    if fmt not in FORMATS:
        raise ExportError(f"unknown format {fmt!r}; valid formats: {', '.join(FORMATS)}")
    if not force and output.exists():
        raise OutputError(f"{output}: exists; pass --force to replace it")
    text = dumps(build_table(scene_path, view), fmt, guard_for(output))
    try:
        return atomic_write(output, text, force)
    except OutputError:
        raise
    except OSError as e:
        raise OutputError(f"{output}: cannot write it ({e.strerror or e})") from None
