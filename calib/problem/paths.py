"""Parameter paths: the names of the values a fit can change, and patterns over them.

    materials.NAME.FIELD     materials.NAME.back.FIELD     (glMaterial, front or back face)
    lights[N].FIELD          (glLight; N is the GL light index, GL_LIGHTN)
    light_model.FIELD        (glLightModel)
    rig.FIELD                (the thesis' five-light rig)
    views[N].FIELD           (a view of the scene file; its target's `exposure`)
    views[N].lights[K].FIELD (view N's own value of the scene's K-th [[lights]] entry: K
                              counts [[lights]] entries, GL_LIGHT<first + K> with a rig)

FIELD is a numeric field of model.fields. A view that does not set a light's FIELD shows the
scene's value (`lights[N].FIELD` moves it there); freeing `views[N].lights[K].FIELD` gives
the view a value of its own, starting from the one it shows.

A pattern is a path in which `*` stands for one or more characters of one name or index,
never a '.', '[' or ']' (`materials.*.diffuse`,
`lights[*].specular`, `materials.st*.shininess`); a run of stars is one star, so `**` means
the same as `*`. A whole name or index may be a list of alternatives in braces, each a name
or a star pattern: `materials.wood.{ambient,diffuse}`, `lights[{5,7}].diffuse`. A name or
index in parentheses, `materials.(*).{ambient,diffuse}`, matches as it would without them;
in a tie it splits the matches by the name it takes (calib.problem.params.select: one shared
value per material). Matching is segment by segment, without backtracking, in time linear in
the pattern's length.

    p = ParamPath.parse("materials.steel.back.shininess")
    str(p) -> "materials.steel.back.shininess";  p.field -> model.fields Field
    Pattern("materials.*.diffuse").matches(p) -> False
    p.get(state); p.where  (for eqx.tree_at)
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cached_property

from model.fields import FIELDS, Field, field

KINDS = {"materials": "material", "lights": "light", "light_model": "light_model",
         "rig": "rig", "views": "view"}
FIELD_KIND = {"view_light": "light"}  # a kind whose fields are another kind's
_SEPARATORS = re.compile(r"([.\[\]])")


class PathError(ValueError):
    """A malformed parameter path or pattern; the message shows the valid forms."""


FORMS = ("materials.NAME.FIELD", "materials.NAME.back.FIELD", "lights[N].FIELD",
         "light_model.FIELD", "rig.FIELD", "views[N].FIELD", "views[N].lights[K].FIELD")


@dataclass(frozen=True)
class ParamPath:
    """One value: `kind` ("material", "light", "light_model", "rig", "view", "view_light"),
    `owner` (the material name, or the GL light index or view index, or (view index, [[lights]]
    entry) of a view's own light value; None for the light model and rig), `back` (a
    material's back face) and the field `name`."""

    kind: str
    owner: str | int | tuple[int, int] | None
    name: str
    back: bool = False

    def __post_init__(self) -> None:
        kind = FIELD_KIND.get(self.kind, self.kind)
        f = field(kind, self.name) if self.name in (g.name for g in FIELDS[kind]) else None
        if f is None or not f.numeric:
            valid = ", ".join(g.name for g in FIELDS[kind] if g.numeric)
            raise PathError(f"{kind} has no numeric field {self.name!r}; valid: {valid}")

    @staticmethod
    def parse(text: str) -> "ParamPath":
        """The path of `text`, e.g. "lights[5].position"; PathError names the valid forms."""
        own = re.fullmatch(r"views\[(\d+)\]\.lights\[(\d+)\]\.(\w+)", text)
        if own is not None:
            return ParamPath("view_light", (int(own[1]), int(own[2])), own[3])
        m = (re.fullmatch(r"materials\.([^.\[\]*]+)(\.back)?\.(\w+)", text)
             or re.fullmatch(r"(lights|views)\[(\d+)\]\.(\w+)", text)
             or re.fullmatch(r"(light_model|rig)\.(\w+)", text))
        if m is None:
            raise PathError(f"{text!r} is not a parameter path; forms: {', '.join(FORMS)}")
        g = m.groups()
        if text.startswith("materials."):
            return ParamPath("material", g[0], g[2], back=g[1] is not None)
        if len(g) == 3:
            return ParamPath(KINDS[g[0]], int(g[1]), g[2])
        return ParamPath(KINDS[g[0]], None, g[1])

    def __str__(self) -> str:
        return self.text

    @cached_property
    def text(self) -> str:
        if self.kind == "material":
            return f"materials.{self.owner}{'.back' if self.back else ''}.{self.name}"
        if self.kind in ("light", "view"):
            return f"{self.kind}s[{self.owner}].{self.name}"
        if self.kind == "view_light":
            return f"views[{self.owner[0]}].lights[{self.owner[1]}].{self.name}"
        return f"{self.kind}.{self.name}"

    @property
    def field(self) -> Field:
        return field(FIELD_KIND.get(self.kind, self.kind), self.name)

    def gl_light(self, first_light: int) -> int | None:
        """The GL index of the light this value belongs to (None: not a light's)."""
        if self.kind == "light":
            return self.owner
        return first_light + self.owner[1] if self.kind == "view_light" else None

    @property
    def face(self) -> str | None:
        """"NAME" or "NAME.back" for a material value (the face whose pixels it moves)."""
        return f"{self.owner}{'.back' if self.back else ''}" if self.kind == "material" else None

    def owner_of(self, state):
        """The model object (Material, Light, LightModel, Rig, ViewState) holding the value;
        for a view's own light value, the dict of that light's values the view sets."""
        if self.kind == "material":
            m = state.lighting.materials[self.owner]
            return m.back if self.back else m
        if self.kind == "light":
            return state.lighting.lights[self.owner - state.first_light]
        if self.kind == "light_model":
            return state.lighting.light_model
        if self.kind == "rig":
            return state.rig
        if self.kind == "view_light":
            return state.views[self.owner[0]].lights[self.owner[1]]
        return state.views[self.owner]

    def get(self, state):
        """The leaf of `state` (calib.problem.params.State) this path names; for a view's own
        light value the view does not set, the scene's value that the view shows."""
        if self.kind == "view_light":
            own = self.owner_of(state)
            return own[self.name] if self.name in own else \
                getattr(state.lighting.lights[self.owner[1]], self.name)
        return getattr(self.owner_of(state), self.name)

    def where(self, state):
        """The leaf for eqx.tree_at (a view's own light value must be in the State's view:
        calib.problem.params.Params.state puts it there)."""
        if self.kind == "view_light":
            return self.owner_of(state)[self.name]
        return self.get(state)


def segments(text: str) -> list[str]:
    """`text` split at '.', '[' and ']', the separators kept as segments of their own."""
    return [s for s in _SEPARATORS.split(text) if s != ""]


def _glob(pattern: str, name: str) -> bool:
    """Whether `name` (no separators) matches `pattern`, in which `*` stands for one or more
    characters: leftmost greedy placement of the literal pieces, each star taking at least one
    character (linear in the pattern's length, no backtracking)."""
    pieces = pattern.split("*")
    if len(pieces) == 1:
        return name == pattern
    head, *middle, tail = pieces
    if not name.startswith(head):
        return False
    at = len(head)
    for piece in middle:
        found = name.find(piece, at + 1)           # the star before it takes >= 1 character
        if found < 0:
            return False
        at = found + len(piece)
    return len(name) - len(tail) >= at + 1 and name.endswith(tail)


_SPECIAL = set("{},()")


def _alternatives(text: str, seg: str) -> tuple[tuple[str, ...], bool]:
    """One name or index segment `seg` of pattern `text`: (its globs, captured), a segment
    `(PAT)` captured, `{a,b,...}` one glob per alternative; PathError for any other use of
    braces, commas or parentheses."""
    captured = seg.startswith("(") and seg.endswith(")") and len(seg) > 2
    inner = seg[1:-1] if captured else seg
    listed = inner.startswith("{") and inner.endswith("}")
    alts = tuple(inner[1:-1].split(",")) if listed else (inner,)
    if any(a == "" or _SPECIAL & set(a) for a in alts):
        raise PathError(f"parameter pattern {text!r}: {seg!r} is not a name, index or glob; "
                        "braces list whole names or indices ('materials.wood.{ambient,"
                        "diffuse}', no '.', '[', ']' or nesting inside), parentheses wrap one "
                        "('materials.(*).diffuse')")
    return alts, captured


class Pattern:
    """A parameter pattern (`*` = one or more characters of one name or index; `{a,b}` = one
    of the listed names or indices; `(...)`: a name or index a tie is split by)."""

    def __init__(self, text: str) -> None:
        if not isinstance(text, str) or not text:
            raise PathError(f"empty parameter pattern; forms: {', '.join(FORMS)}")
        self.text = text
        self._segments = segments(re.sub(r"\*+", "*", text))
        self._alts = [None if s in ".[]" else _alternatives(text, s) for s in self._segments]
        self.captures = tuple(i for i, a in enumerate(self._alts) if a is not None and a[1])

    def matches(self, path: ParamPath | str) -> bool:
        parts = segments(str(path))
        if len(parts) != len(self._segments):
            return False
        for p, alts, s in zip(self._segments, self._alts, parts):
            if alts is None or s in ".[]":
                if p != s:
                    return False
            elif not any(_glob(a, s) for a in alts[0]):
                return False
        return True

    def key(self, path: ParamPath | str) -> tuple[str, ...]:
        """The names or indices `path` (a match) has at the parenthesised segments: the tie
        it belongs to (() without parentheses)."""
        parts = segments(str(path))
        return tuple(parts[i] for i in self.captures)

    def __repr__(self) -> str:
        return f"Pattern({self.text!r})"
