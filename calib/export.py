"""Fitted constants as a parameter table a renderer uses: C header, TOML, JSON, CSV, Markdown.

    table = build_table("fitted.toml", view=0)    # the schema-1 document (calib.presets)
    text  = dumps(table, "c")                     # or "toml", "json", "csv", "md"
    export("fitted.toml", "c", "lighting.h", force=False, view=0)
    load_table("lighting.json")                   # back, numbers as float32

Every format is generated from one table of fields (`presets.FIELDS`); every number is written
as the shortest decimal of its float32 (`presets.f32_repr`), so C, TOML, JSON and CSV read back
as the scene's float32 bit for bit.

C names: a material name becomes NAME by replacing each run of characters that are not ASCII
letters or digits with one '_', dropping '_' at either end and upper-casing ("steel-beam" ->
STEEL_BEAM), so no identifier has a reserved leading '_' or "__". "M_" is prefixed when NAME
starts with a digit ("2x4" -> M_2X4) or like an OpenGL macro (GL, GLU or GLX alone or followed
by '_': "gl" -> M_GL); a name with no letter or digit becomes "M". Two materials that map to
one NAME ("a-b" and "a_b"), or any generated identifier used twice ("steel" with a back
material and "steel_back"), is an ExportError naming both.
"""

from __future__ import annotations

import csv
import io
import json
import re
from pathlib import Path

import numpy as np
import tomli_w

from .io import OutputError, atomic_write
from .presets import (FIELDS, SCHEMA, Field, TableError, build_table, f32_float,  # noqa: F401
                      f32_repr, load_table)

FORMATS = ("c", "toml", "json", "csv", "md")
_ROW_KIND = {"light_model": "light_model", "material": "material", "back_material": "material",
             "rig": "rig", "light": "light"}


class ExportError(TableError):
    """A table that cannot be written in the asked format; the message says why and what to do."""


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


def _pattern(key: str) -> re.Pattern:
    return re.compile(re.escape(key).replace(r"\*", r"[^.\[\]]+") + "$")


def _uncertainty(table: dict, path: str, f: Field) -> tuple[list, list] | None:
    """(stderr, identified) per component of `f` at `path` (None where the fit has no value),
    from the first parameter entry whose path or pattern matches; None when none does."""
    for key, entry in table.get("parameters", {}).items():
        if _pattern(key).match(path) and "stderr" in entry:
            pad = [None] * max(f.size - len(entry["stderr"]), 0)
            return (list(entry["stderr"]) + pad,
                    list(entry.get("identified", [True] * len(entry["stderr"]))) + pad)
    return None


def _cells(v, f: Field) -> list[str]:
    if f.components == "bool":
        return ["true" if v else "false"]
    if not f.numeric:
        return [str(v)]
    return [f32_repr(x) for x in (v if f.components else [v])]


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
            for i, (col, cell) in enumerate(zip(f.columns(), _cells(vals[f.name], f))):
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
                line.append(" ".join(_cells(vals[f.name], f)) if f.name in vals else "")
                line.append("" if unc is None else " ".join(map(_err, *unc)))
            lines.append([c.replace("|", "\\|") for c in line])
        keep = [i for i in range(len(header)) if header[i] != "±"
                or any(line[i] for line in lines)]
        out += ["", f"## {title}", "", *("| " + " | ".join(r[i] for i in keep) + " |"
                                          for r in [header, ["---"] * len(header)] + lines)]
    return "\n".join(out) + "\n"


def _plain(obj):
    """`obj` with float32 arrays and scalars (a `load_table` result) as short Python floats."""
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [_plain(v) for v in obj]
    return f32_float(obj) if isinstance(obj, np.floating) else obj


_NUMBER_ARRAY = re.compile(r"\[\n((?:[ ]+(?:[-+0-9.eE]+|true|false),\n)+)[ ]*\]")


def to_toml(table: dict) -> str:
    """The document as TOML (tomli_w), with a comment line saying what it is; arrays of numbers
    or booleans on one line (`diffuse = [0.6, 0.15, 0.1, 1.0]`)."""
    text = tomli_w.dumps(_plain(table))
    text = _NUMBER_ARRAY.sub(lambda m: "[" + ", ".join(
        item.strip().rstrip(",") for item in m.group(1).splitlines()) + "]", text)
    return f"# calib parameter table, schema {SCHEMA}\n" + text


def to_json(table: dict) -> str:
    """The document as JSON, indented."""
    return json.dumps(_plain(table), indent=2) + "\n"


def dumps(table: dict, fmt: str, guard: str = "CALIB_PARAMETERS_H") -> str:
    """The text of `table` in format `fmt` (one of FORMATS); `guard` names the C include guard."""
    if fmt == "c":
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


# ------------------------------------------------------------------------------- the C header
_GL_PREFIX = re.compile(r"(GL|GLU|GLX)(_|$)")
_OWN = ("CALIB_MAYBE_UNUSED", "calib_material", "calib_apply_material", "calib_apply_lights")
_PLACEMENT = ("position", "spot_direction")   # transformed by the modelview current at the call
_IN = "    "


def c_name(name: str) -> str:
    """The C NAME of material `name`: each run of characters that are not ASCII letters or
    digits becomes one '_' (none at either end), then upper case; "M_" in front of a name that
    starts with a digit or like GL_/GLU_/GLX_, and "M" for a name with no letter or digit."""
    n = re.sub(r"[^0-9A-Za-z]+", "_", name).strip("_").upper()
    if n and not n[0].isdigit() and not _GL_PREFIX.match(n):
        return n
    return f"M_{n}" if n else "M"


def c_names(names) -> dict[str, str]:
    """Material name -> C NAME (`c_name`); ExportError when two names map to one."""
    out, seen = {}, {}
    for name in names:
        n = c_name(name)
        if n in seen:
            raise ExportError(f"materials {seen[n]!r} and {name!r} both map to the C name {n} "
                              "(each run of characters that are not ASCII letters or digits "
                              "becomes '_', then upper case); rename one of them")
        seen[n], out[name] = name, n
    return out


def _claim(idents: dict, ident: str, owner: str) -> str:
    if ident in idents:
        raise ExportError(f"the C identifier {ident} would be generated for both "
                          f"{idents[ident]} and {owner}; rename a material")
    idents[ident] = owner
    return ident


def _c_decls(prefix: str, vals: dict, fields, owner: str, idents: dict) -> list[str]:
    """`static const GLfloat PREFIX_FIELD[n] = {...};` for each numeric GL field of `vals`."""
    out = []
    for f in fields:
        if f.gl is None or not f.numeric or f.name not in vals:
            continue
        ident = _claim(idents, f"{prefix}_{f.name.upper()}", owner)
        lits = [c + "f" for c in _cells(vals[f.name], f)]
        out.append(f"static const GLfloat {ident}[{f.size}] = {{ {', '.join(lits)} }};"
                   if f.components else f"static const GLfloat {ident} = {lits[0]};")
    return out


def _c_calls(func: str, target: str | None, prefix: str, vals: dict, fields) -> list[str]:
    """The gl{func}fv / f / i calls that load `vals` (declared by `_c_decls` under `prefix`)."""
    head, out = [target] if target else [], []
    for f in fields:
        if f.gl is None or f.name not in vals:
            continue
        if f.components == "bool":
            arg, suffix = "GL_TRUE" if vals[f.name] else "GL_FALSE", "i"
        else:
            arg, suffix = f"{prefix}_{f.name.upper()}", "fv" if f.components else "f"
        out.append(f"{func}{suffix}({', '.join(head + [f.gl, arg])});")
    return out


def _comment(text: str) -> str:
    """Text made safe inside a C comment (no comment delimiters, no trigraphs)."""
    return text.replace("*/", "* /").replace("/*", "/ *").replace("??", "? ?")


def _block(lines: list[str], depth: int = 1) -> list[str]:
    return [_IN * depth + line if line else "" for line in lines]


def to_c(table: dict, guard: str = "CALIB_PARAMETERS_H") -> str:
    """A C89 / C++ header: the constants as `static const GLfloat` arrays, `enum calib_material`,
    `calib_apply_material(face, m)` (the thesis' switch, seed 3.3.3) and `calib_apply_lights()`."""
    from model.state import MAX_LIGHTS

    mats, lights = table["materials"], table["lights"]
    if not mats:
        raise ExportError(f"{table['source']['scene']}: no materials; a C header needs one")
    names = c_names(mats)
    idents = {ident: "the header itself" for ident in (guard, *_OWN)}
    decls, cases, enum = ["/* Materials (front, and back where a back material exists). */"], [], []
    mfields = FIELDS["material"]
    for name, m in mats.items():
        n, owner = names[name], f"material {name!r}"
        enum.append(_claim(idents, f"CALIB_{n}", owner))
        decls += _c_decls(n, m, mfields, owner, idents)
        if "back" not in m:
            body = _c_calls("glMaterial", "face", n, m, mfields)
        else:
            decls += _c_decls(f"{n}_BACK", m["back"], mfields, owner, idents)
            body = ["if (face != GL_BACK) {", *_block(_c_calls("glMaterial", "GL_FRONT", n, m,
                                                               mfields)),
                    "}", "if (face != GL_FRONT) {",
                    *_block(_c_calls("glMaterial", "GL_BACK", f"{n}_BACK", m["back"], mfields)),
                    "}"]
        cases += [f"case CALIB_{n}:", *_block(body + ["break;"])]

    lm = table["light_model"]
    decls += ["", "/* Light model and lights. */"]
    decls += _c_decls("CALIB_LIGHT_MODEL", lm, FIELDS["light_model"], "the light model", idents)
    body = ["glEnable(GL_LIGHTING);",
            *_c_calls("glLightModel", None, "CALIB_LIGHT_MODEL", lm, FIELDS["light_model"])]
    eye = []
    params = [f for f in FIELDS["light"] if f.name not in _PLACEMENT]
    placement = [f for f in FIELDS["light"] if f.name in _PLACEMENT]
    for i in range(MAX_LIGHTS):
        gl, prefix = f"GL_LIGHT{i}", f"CALIB_LIGHT{i}"
        if i >= len(lights):
            body.append(f"glDisable({gl});")
            continue
        light = lights[i]
        decls += _c_decls(prefix, light, FIELDS["light"], gl, idents)
        body += [f"/* {gl}: {_comment(light['path'])}, {light['frame']} frame */",
                 f"{'glEnable' if light['enabled'] else 'glDisable'}({gl});",
                 *_c_calls("glLight", gl, prefix, light, params)]
        (body if light["frame"] == "world" else eye).extend(
            _c_calls("glLight", gl, prefix, light, placement))
    local = []
    if eye:
        local = ["GLint mode;", ""]
        body += ["/* Eye-frame lights: set under an identity modelview, then restored. */",
                 "glGetIntegerv(GL_MATRIX_MODE, &mode);", "glMatrixMode(GL_MODELVIEW);",
                 "glPushMatrix();", "glLoadIdentity();", *eye, "glPopMatrix();",
                 "glMatrixMode((GLenum) mode);"]

    src, fit = table["source"], table.get("fit")
    about = [f"{guard}: OpenGL 1.x lighting constants exported by calib {src['toolkit']}",
             f"from {src['scene']} (view {src['view']}, sha256 {src['sha256']}) on "
             f"{src['exported']}."]
    if fit is not None:
        about.append(f"Fitted from {fit.get('scene', '?')}: status {fit.get('status', '?')}, "
                     f"{fit.get('steps', '?')} steps, loss {fit.get('loss', '?')}.")
    about += [
        "",
        "calib_apply_material(face, CALIB_<NAME>) replaces the thesis' switch (seed, section",
        "3.3.3): it sets GL_AMBIENT, GL_DIFFUSE, GL_SPECULAR, GL_EMISSION and GL_SHININESS.",
        "GL_FRONT_AND_BACK sets the front values on front faces and, for a material with a back",
        "material (NAME_BACK_*), the back values on back faces; GL_FRONT or GL_BACK sets one",
        "side (GL_BACK of a material without a back material gets its front values).",
        "",
        "calib_apply_lights() enables GL_LIGHTING, sets the light model and GL_LIGHT0..7",
        "(enabled or disabled, every glLight parameter). Call it with the viewing matrix",
        "(gluLookAt) as the current modelview: world-frame lights are transformed by it.",
        "Eye-frame lights are set inside glPushMatrix/glLoadIdentity/glPopMatrix on the",
        "modelview stack, which is left as it was, as is the matrix mode. The constants",
        f"assume glEnable(GL_NORMALIZE) and glShadeModel(GL_{src['shade_model'].upper()}).",
        "",
        "C names: each run of characters of a material name that are not ASCII letters or",
        "digits becomes one '_' (none at either end), then upper case; M_ is prefixed to a",
        "name that starts with a digit or like an OpenGL macro (GL, GLU, GLX alone or before",
        "'_'), and a name with no letter or digit becomes M.",
        *[f"  {name} -> CALIB_{n}, {n}_*" for name, n in names.items()],
    ]
    lines = ["/*", *(_comment(f" * {a}" if a else " *") for a in about), " */",
             f"#ifndef {guard}", f"#define {guard}", "", "#include <GL/gl.h>", "",
             "#ifdef __GNUC__", "#define CALIB_MAYBE_UNUSED __attribute__((unused))", "#else",
             "#define CALIB_MAYBE_UNUSED", "#endif", "", *decls, "",
             "enum calib_material {", *_block([e + "," for e in enum[:-1]] + enum[-1:]), "};",
             "", "static CALIB_MAYBE_UNUSED void calib_apply_material(GLenum face, "
             "enum calib_material m)", "{", _IN + "switch (m) {", *_block(cases), _IN + "}", "}",
             "", "static CALIB_MAYBE_UNUSED void calib_apply_lights(void)", "{",
             *_block(local + body), "}", "", f"#endif /* {guard} */"]
    return "\n".join(lines) + "\n"
