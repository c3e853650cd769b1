"""The C header of a parameter table: the constants as `static const GLfloat` arrays,
`enum calib_material`, `calib_apply_material(face, m)` (the thesis' switch, seed 3.3.3) and
`calib_apply_lights()`, C89 and C++. For a scene with `framebuffer_srgb`, calib_apply_lights()
also enables GL_FRAMEBUFFER_SRGB (the token defined where <GL/gl.h> predates GL 3.0), and the
opening comment says what the framebuffer must be for that to encode anything.

C names: a material name becomes NAME by replacing each run of characters that are not ASCII
letters or digits with one '_', dropping '_' at either end and upper-casing ("steel-beam" ->
STEEL_BEAM), so no identifier has a reserved leading '_' or "__". "M_" is prefixed when NAME
starts with a digit ("2x4" -> M_2X4) or like an OpenGL macro (GL, GLU or GLX alone or followed
by '_': "gl" -> M_GL); a name with no letter or digit becomes "M". Two materials that map to
one NAME ("a-b" and "a_b"), or any generated identifier used twice ("steel" with a back
material and "steel_back"), is an ExportError naming both.
"""

from __future__ import annotations

import re
import textwrap

from model.fields import FIELDS, MAX_LIGHTS

from .export import ExportError, cell_texts
from .identified import MEANING, marks, unidentified_values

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


def _not_identified(cols: list[str], f) -> str:
    """The comment that ends the declaration of a value the images cannot fix."""
    which = ", ".join(c[len(f.name) + 1:] for c in cols) if f.components else ""
    return (f" /* NOT IDENTIFIED{f' ({which})' if which else ''}: the images cannot fix "
            "this; prefer your preset's value */")


def _c_decls(prefix: str, vals: dict, fields, owner: str, idents: dict,
             marked: dict | None = None) -> list[str]:
    """`static const GLfloat PREFIX_FIELD[n] = {...};` for each numeric GL field of `vals`,
    the line ending in a NOT IDENTIFIED comment for a field in `marked` (calib.tables.
    identified.marks)."""
    out = []
    for f in fields:
        if f.gl is None or not f.numeric or f.name not in vals:
            continue
        ident = _claim(idents, f"{prefix}_{f.name.upper()}", owner)
        lits = [c + "f" for c in cell_texts(vals[f.name], f)]
        out.append((f"static const GLfloat {ident}[{f.size}] = {{ {', '.join(lits)} }};"
                    if f.components else f"static const GLfloat {ident} = {lits[0]};")
                   + (_not_identified(marked[f.name], f) if marked and f.name in marked else ""))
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


GL_FRAMEBUFFER_SRGB = "0x8DB9"     # GL 3.0 and ARB_framebuffer_sRGB: the same value
_SRGB_ABOUT = [
    "Linear light (framebuffer_srgb): calib_apply_lights() enables GL_FRAMEBUFFER_SRGB, so",
    "each fragment's color, and the clear color of a glClear after it, is taken as linear",
    "and sRGB-encoded as it is written. That needs GL 3.0 or ARB_framebuffer_sRGB, and an",
    "sRGB-capable color buffer: a default framebuffer asked for as such",
    "(GLX_FRAMEBUFFER_SRGB_CAPABLE_ARB, WGL_FRAMEBUFFER_SRGB_CAPABLE_ARB, or",
    "EGL_GL_COLORSPACE_KHR = EGL_GL_COLORSPACE_SRGB_KHR) or a framebuffer object with a",
    "GL_SRGB8_ALPHA8 color attachment. Where the buffer is not sRGB-capable the enable",
    "changes nothing, and the frames are darker than the fit: the constants were fitted",
    "to encoded frames. Call it before glClear, so that the background is encoded too.",
]


def to_c(table: dict, guard: str = "CALIB_PARAMETERS_H") -> str:
    """A C89 / C++ header: the constants as `static const GLfloat` arrays, `enum calib_material`,
    `calib_apply_material(face, m)` (the thesis' switch, seed 3.3.3) and `calib_apply_lights()`."""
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
        decls += _c_decls(n, m, mfields, owner, idents,
                          marks(table, "material", f"materials.{name}", m))
        if "back" not in m:
            body = _c_calls("glMaterial", "face", n, m, mfields)
        else:
            decls += _c_decls(f"{n}_BACK", m["back"], mfields, owner, idents,
                              marks(table, "back_material", f"materials.{name}.back", m["back"]))
            body = ["if (face != GL_BACK) {", *_block(_c_calls("glMaterial", "GL_FRONT", n, m,
                                                               mfields)),
                    "}", "if (face != GL_FRONT) {",
                    *_block(_c_calls("glMaterial", "GL_BACK", f"{n}_BACK", m["back"], mfields)),
                    "}"]
        cases += [f"case CALIB_{n}:", *_block(body + ["break;"])]

    lm = table["light_model"]
    decls += ["", "/* Light model and lights. */"]
    decls += _c_decls("CALIB_LIGHT_MODEL", lm, FIELDS["light_model"], "the light model", idents,
                      marks(table, "light_model", "light_model", lm))
    srgb = bool(table["source"].get("framebuffer_srgb", False))
    body = ["glEnable(GL_LIGHTING);",
            *(["/* Linear light: fragments are sRGB-encoded as they are written (see the top). */",
               "glEnable(GL_FRAMEBUFFER_SRGB);"] if srgb else []),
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
        decls += _c_decls(prefix, light, FIELDS["light"], gl, idents,
                          marks(table, "light", light["path"], light))
        own = f" ({light['view_light']}: {', '.join(light['view_keys'])})" \
            if "view_keys" in light else ""
        body += [f"/* {gl}: {_comment(light['path'] + own)}, {light['frame']} frame */",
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
    found = unidentified_values(table)
    if found:
        about += ["", "NOT IDENTIFIED (each such declaration ends in a comment saying so):",
                  *[f"  {v}" for v in found], *textwrap.wrap(MEANING[0].upper() + MEANING[1:]
                                                             + ".", 86)]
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
        *([""] + _SRGB_ABOUT if srgb else []),
        "",
        "C names: each run of characters of a material name that are not ASCII letters or",
        "digits becomes one '_' (none at either end), then upper case; M_ is prefixed to a",
        "name that starts with a digit or like an OpenGL macro (GL, GLU, GLX alone or before",
        "'_'), and a name with no letter or digit becomes M.",
        *[f"  {name} -> CALIB_{n}, {n}_*" for name, n in names.items()],
    ]
    lines = ["/*", *(_comment(f" * {a}" if a else " *") for a in about), " */",
             f"#ifndef {guard}", f"#define {guard}", "", "#include <GL/gl.h>", "",
             *(["#ifndef GL_FRAMEBUFFER_SRGB",
                f"#define GL_FRAMEBUFFER_SRGB {GL_FRAMEBUFFER_SRGB}", "#endif", ""]
               if srgb else []),
             "#ifdef __GNUC__", "#define CALIB_MAYBE_UNUSED __attribute__((unused))", "#else",
             "#define CALIB_MAYBE_UNUSED", "#endif", "", *decls, "",
             "enum calib_material {", *_block([e + "," for e in enum[:-1]] + enum[-1:]), "};",
             "", "static CALIB_MAYBE_UNUSED void calib_apply_material(GLenum face, "
             "enum calib_material m)", "{", _IN + "switch (m) {", *_block(cases), _IN + "}", "}",
             "", "static CALIB_MAYBE_UNUSED void calib_apply_lights(void)", "{",
             *_block(local + body), "}", "", f"#endif /* {guard} */"]
    return "\n".join(lines) + "\n"
