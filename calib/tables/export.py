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
import warnings
from pathlib import Path

from model.fields import FIELDS, Field

from .identified import (MEANING, ROW_KIND, UnidentifiedWarning, marked_columns, row_name,
                         uncertainty, unidentified_values, value_path)
from .identified import rows as _rows
from .io import OutputError, atomic_write
from .numbers import f32_repr, plain, toml_text  # noqa: F401  (toml_text re-exported)
from .presets import TableError
from .table import SCHEMA, build_table, load_table  # noqa: F401  (re-exported)

FORMATS = ("c", "toml", "json", "csv", "md")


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
def _err(x, identified) -> str:
    return "–" if x is None else (f"{float(x):.2g}" if identified else "n.i.")


def _interval(lo, hi, identified) -> str:
    return "–" if identified is None else (f"[{lo:.4g}, {hi:.4g}]" if identified and lo is not None
                                           and hi is not None else "n.i.")


def _columns(table: dict, rows) -> tuple[list[dict], list[str]]:
    """Flat cells per row (values, `_stderr` columns, the `unidentified` columns) and the
    ordered column names (`unidentified` only where a value is not identified)."""
    order, out = ["kind", "name", "path"], []
    for kind, name, path, vals in rows:
        cells = {"kind": kind, "name": name, "path": path}
        for f in FIELDS[ROW_KIND[kind]]:
            if f.name not in vals:
                continue
            unc = uncertainty(table, value_path(path, vals, f.name), f)
            for i, (col, cell) in enumerate(zip(f.columns(), cell_texts(vals[f.name], f))):
                cells[col] = cell
                if unc is not None and unc["stderr"][i] is not None:
                    cells[f"{col}_stderr"] = repr(float(unc["stderr"][i]))
        cols = marked_columns(table, kind, path, vals)
        if cols:
            cells["unidentified"] = " ".join(cols)
        out.append(cells)
    if any("unidentified" in cells for cells in out):
        order.append("unidentified")
    for kind in dict.fromkeys(r[0] for r in rows):
        for f in FIELDS[ROW_KIND[kind]]:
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


def _md_section(table: dict, sel, fields) -> list[list[str]]:
    """Header and rows of one Markdown table: name, the columns the images cannot fix, then
    per field its value, "±" (standard errors) and "95% interval" (columns no row fills are
    dropped by the caller)."""
    header = ["name", "not identified"] + [h for f in fields
                                           for h in (f.name, "±", "95% interval")]
    lines = []
    for kind, name, path, vals in sel:
        line = [f"{name} (back)" if kind == "back_material" else row_name(kind, name, vals),
                " ".join(marked_columns(table, kind, path, vals))]
        for f in fields:       # a value column, its ± and interval columns (empty unless fitted)
            unc = uncertainty(table, value_path(path, vals, f.name), f)
            line.append(" ".join(cell_texts(vals[f.name], f)) if f.name in vals else "")
            line += ["", ""] if unc is None else [
                " ".join(map(_err, unc["stderr"], unc["identified"])),
                " ".join(map(_interval, unc["ci_low"], unc["ci_high"], unc["identified"]))]
        lines.append([c.replace("|", "\\|") for c in line])
    return [header, *lines]


def to_md(table: dict) -> str:
    """Markdown: provenance and fit quality (the image errors by their names), then one table
    per kind of state; a vector is one "r g b a" cell; a fitted constant gets a "±" column of
    standard errors and a "95% interval" column, and a row with values the images cannot fix
    a "not identified" column naming them."""
    from ..results.errors import error_text

    src, fit = table["source"], table.get("fit")
    out = [f"# Parameter table: `{src['scene']}`", "",
           f"- exported by calib {src['toolkit']} on {src['exported']}, view {src['view']}, "
           f"sha256 `{src['sha256']}`"]
    if src.get("framebuffer_srgb"):
        out.append("- linear light: drawn with GL_FRAMEBUFFER_SRGB on an sRGB-capable "
                   "framebuffer (`[render] framebuffer_srgb = true`)")
    if fit is not None:
        out.append(f"- fit of `{fit.get('scene', '?')}` by calib {fit.get('toolkit', '?')} on "
                   f"{fit.get('date', '?')}: status {fit.get('status', '?')}, "
                   f"{fit.get('steps', '?')} steps, loss {fit.get('loss', '?')}")
        for key, what in (("image_errors", "image errors"),
                          ("holdout_errors", "held-out image errors"),
                          ("holdout_nuisance_errors",
                           "held-out image errors with their own nuisance values fitted")):
            if fit.get(key):
                out.append(f"- {what}: {error_text(fit[key])}")
        out += [f"- target `{t.get('path')}` sha256 `{t.get('sha256')}`"
                for t in fit.get("targets", [])]
        out.append("- ± is one standard error per component, and the 95% interval is the "
                   "fit's; n.i.: not identified by the images, –: not fitted")
    found = unidentified_values(table)
    if found:
        out.append(f"- **{len(found)} row(s) hold values the images cannot fix** (the "
                   f"\"not identified\" column): {MEANING}")
    rows = _rows(table)
    for title, kinds in _MD_SECTIONS:
        sel = [r for r in rows if r[0] in kinds]
        if not sel:
            continue
        header, *lines = _md_section(table, sel, FIELDS[ROW_KIND[kinds[0]]])
        keep = [i for i in range(len(header)) if header[i] not in ("±", "95% interval",
                                                                 "not identified")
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


def export(scene_path, fmt: str, output, force: bool = False, view: int = 0,
           strict: bool = False) -> Path:
    """Write scene file `scene_path` as a `fmt` table to `output`, atomically; an existing
    `output` is replaced only with `force` (else OutputError, the old file untouched). With
    `strict`, a table holding a value the images cannot fix is an ExportError naming them,
    and nothing is written; without, the table marks them and an UnidentifiedWarning names
    them."""
    output = Path(output)
    if fmt not in FORMATS:
        raise ExportError(f"unknown format {fmt!r}; valid formats: {', '.join(FORMATS)}")
    if not force and output.exists():
        raise OutputError(f"{output}: exists; pass --force to replace it")
    table = build_table(scene_path, view)
    found = unidentified_values(table)
    if strict and found:
        raise ExportError(f"{scene_path}: --strict: {len(found)} row(s) hold values the "
                          f"images cannot fix (not identified): {'; '.join(found)}; {output} "
                          "not written. Hold them at your preset's values (leave them out of "
                          "--free) and refit, or export without --strict to have them marked")
    text = dumps(table, fmt, guard_for(output))
    try:
        path = atomic_write(output, text, force)
    except OutputError:
        raise
    except OSError as e:
        raise OutputError(f"{output}: cannot write it ({e.strerror or e})") from None
    if found:
        warnings.warn(UnidentifiedWarning(
            f"{output} holds values the images cannot fix, marked not identified: "
            f"{'; '.join(found)}; keep your preset's values for them (--strict refuses such "
            "a table)"), stacklevel=2)
    return path
