"""Parameter paths: the names of the values a fit can change, and patterns over them.

    materials.NAME.FIELD     materials.NAME.back.FIELD     (glMaterial, front or back face)
    lights[N].FIELD          (glLight; N is the GL light index, GL_LIGHTN)
    light_model.FIELD        (glLightModel)
    rig.FIELD                (the thesis' five-light rig)
    views[N].FIELD           (a view of the scene file; its target's `exposure`)

FIELD is a numeric field of model.fields. A pattern is a path in which `*` stands for one or
more characters of one name or index, never a '.', '[' or ']' (`materials.*.diffuse`,
`lights[*].specular`, `materials.st*.shininess`); a run of stars is one star, so `**` means
the same as `*`. Matching is segment by segment, without backtracking, in time linear in the
pattern's length.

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
_SEPARATORS = re.compile(r"([.\[\]])")


class PathError(ValueError):
    """A malformed parameter path or pattern; the message shows the valid forms."""


FORMS = ("materials.NAME.FIELD", "materials.NAME.back.FIELD", "lights[N].FIELD",
         "light_model.FIELD", "rig.FIELD", "views[N].FIELD")


@dataclass(frozen=True)
class ParamPath:
    """One value: `kind` ("material", "light", "light_model", "rig", "view"), `owner` (the
    material name, or the GL light index or view index; None for the light model and rig),
    `back` (a material's back face) and the field `name`."""

    kind: str
    owner: str | int | None
    name: str
    back: bool = False

    def __post_init__(self) -> None:
        f = field(self.kind, self.name) if self.name in (g.name for g in FIELDS[self.kind]) \
            else None
        if f is None or not f.numeric:
            valid = ", ".join(g.name for g in FIELDS[self.kind] if g.numeric)
            raise PathError(f"{self.kind} has no numeric field {self.name!r}; valid: {valid}")

    @staticmethod
    def parse(text: str) -> "ParamPath":
        """The path of `text`, e.g. "lights[5].position"; PathError names the valid forms."""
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
        return f"{self.kind}.{self.name}"

    @property
    def field(self) -> Field:
        return field(self.kind, self.name)

    @property
    def face(self) -> str | None:
        """"NAME" or "NAME.back" for a material value (the face whose pixels it moves)."""
        return f"{self.owner}{'.back' if self.back else ''}" if self.kind == "material" else None

    def owner_of(self, state):
        """The model object (Material, Light, LightModel, Rig, ViewState) holding the value."""
        if self.kind == "material":
            m = state.lighting.materials[self.owner]
            return m.back if self.back else m
        if self.kind == "light":
            return state.lighting.lights[self.owner - state.first_light]
        if self.kind == "light_model":
            return state.lighting.light_model
        if self.kind == "rig":
            return state.rig
        return state.views[self.owner]

    def get(self, state):
        """The leaf of `state` (calib.problem.params.State) this path names."""
        return getattr(self.owner_of(state), self.name)

    @property
    def where(self):
        """The function eqx.tree_at needs to reach the leaf in a State."""
        return self.get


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


class Pattern:
    """A parameter pattern (`*` = one or more characters of one name or index)."""

    def __init__(self, text: str) -> None:
        if not isinstance(text, str) or not text:
            raise PathError(f"empty parameter pattern; forms: {', '.join(FORMS)}")
        self.text = text
        self._segments = segments(re.sub(r"\*+", "*", text))

    def matches(self, path: ParamPath | str) -> bool:
        parts = segments(str(path))
        if len(parts) != len(self._segments):
            return False
        for p, s in zip(self._segments, parts):
            if p in ".[]" or s in ".[]":
                if p != s:
                    return False
            elif not _glob(p, s):
                return False
        return True

    def __repr__(self) -> str:
        return f"Pattern({self.text!r})"
