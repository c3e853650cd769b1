"""The one table of OpenGL values: every glMaterial, glLight and glLightModel parameter, the
thesis rig's and a view's, with its components, GL name, default, valid range and fit bound.

Everything else derives from `FIELDS`: the model objects' defaults and validation
(model.state), the scene file's keys and types (model.scene), the parameter paths a fit can
free and how it keeps their bounds (calib.problem), the preset and export tables
(calib.tables). Adding a GL value is one row here (and its leaf on the model object).

    field("material", "shininess").gl     -> "GL_SHININESS"
    field("light", "spot_cutoff").valid(180.0) -> True

`components`: "rgba", "xyzw", "xyz" (vectors), "" (a float scalar), "bool" or "str".
`bound` is how a fit keeps a free value valid (calib.problem.params): ("interval", lo, hi),
("log1p", lo, hi) for exponents, ("lower", lo), ("positive",), or None (unbounded).
`key`: the part of the lighting key (model.lighting) a free value must keep general.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

MAX_LIGHTS = 8     # GL_LIGHT0..GL_LIGHT7
COLOR = ("interval", 0.0, 1.0)     # a material's reflectance
INTENSITY = ("lower", 0.0)         # a light's color: GL bounds neither, a light may be brighter than 1
EXPONENT = ("log1p", 0.0, 128.0)


@dataclass(frozen=True)
class Field:
    """One value. `default` is OpenGL's (`default0` for GL_LIGHT0 where it differs: diffuse
    and specular are white for light 0 only); `lo`, `hi` the valid range (inclusive),
    `special` a discrete value valid outside it (spot cutoff 180: no spot); `choices` the valid
    strings of a "str" field."""

    name: str
    components: str
    gl: str | None = None
    default: object = None
    lo: float = -math.inf
    hi: float = math.inf
    special: float | None = None
    bound: tuple | None = None
    key: str | None = None
    choices: tuple = ()
    default0: object = None

    @property
    def numeric(self) -> bool:
        return self.components not in ("bool", "str")

    @property
    def size(self) -> int:
        """Number of floats (1 for a scalar, 0 for bool/str)."""
        return len(self.components) or int(self.numeric)

    @property
    def fitted(self) -> int:
        """Components a fit changes: RGB of a color (alpha is not drawn), xyz of a position
        (w decides directional or not), all of a direction, a scalar whole; 0 for switches."""
        return min(self.size, 3)

    @property
    def is_color(self) -> bool:
        return self.components == "rgba"

    def component_names(self) -> str:
        """One letter per fitted component: "rgb" for colors, "xyz" for vectors."""
        return ("rgb" if self.is_color else "xyz")[:self.fitted] if self.fitted > 1 else ""

    def columns(self) -> list[str]:
        """Flat column names: `diffuse_r` .. `diffuse_a`, or the name for a scalar."""
        if len(self.components) > 1 and self.numeric:
            return [f"{self.name}_{c}" for c in self.components]
        return [self.name]

    def valid(self, value: float) -> bool:
        """Whether every component of `value` is finite and inside [lo, hi] (or `special`)."""
        import numpy as np

        v = np.asarray(value, np.float64).reshape(-1)
        above = v > self.lo if self.positive else v >= self.lo
        ok = np.isfinite(v) & above & (v <= self.hi)
        if self.special is not None:
            ok |= v == self.special
        return bool(ok.all())

    def range_text(self) -> str:
        """The valid range as an error message states it."""
        if self.lo == -math.inf and self.hi == math.inf:
            return "any finite value"
        text = (f"{'(' if self.positive else '['}{self.lo:g}, "
                f"{'inf)' if self.hi == math.inf else f'{self.hi:g}]'}")
        return text + (f" or {self.special:g}" if self.special is not None else "")

    @property
    def positive(self) -> bool:
        """Valid only above `lo` (a scale: view scale, exposure)."""
        return self.bound == ("positive",)

    def default_for(self, index: int = 0):
        return self.default0 if index == 0 and self.default0 is not None else self.default


def _color(name: str, default, default0=None, key=None, bound=COLOR) -> Field:
    return Field(name, "rgba", f"GL_{name.upper()}", default, bound=bound, key=key,
                 default0=default0)


_BLACK, _WHITE = (0.0, 0.0, 0.0, 1.0), (1.0, 1.0, 1.0, 1.0)
_ATTENUATION = dict(lo=0.0, bound=("lower", 0.0), key="attenuated")

FIELDS: dict[str, tuple[Field, ...]] = {
    "material": (
        _color("ambient", (0.2, 0.2, 0.2, 1.0)),
        _color("diffuse", (0.8, 0.8, 0.8, 1.0)),
        _color("specular", _BLACK, key="specular"),
        _color("emission", _BLACK),
        Field("shininess", "", "GL_SHININESS", 0.0, 0.0, 128.0, bound=EXPONENT,
              key="specular")),
    "light": (
        Field("enabled", "bool", None, True),
        Field("frame", "str", None, "world", choices=("world", "eye")),
        _color("ambient", _BLACK, bound=INTENSITY),
        _color("diffuse", _BLACK, _WHITE, bound=INTENSITY),
        _color("specular", _BLACK, _WHITE, key="specular", bound=INTENSITY),
        Field("position", "xyzw", "GL_POSITION", (0.0, 0.0, 1.0, 0.0)),
        Field("spot_direction", "xyz", "GL_SPOT_DIRECTION", (0.0, 0.0, -1.0)),
        Field("spot_exponent", "", "GL_SPOT_EXPONENT", 0.0, 0.0, 128.0, bound=EXPONENT,
              key="spot"),
        Field("spot_cutoff", "", "GL_SPOT_CUTOFF", 180.0, 0.0, 90.0, special=180.0,
              bound=("interval", 0.0, 90.0), key="spot"),
        Field("constant_attenuation", "", "GL_CONSTANT_ATTENUATION", 1.0, **_ATTENUATION),
        Field("linear_attenuation", "", "GL_LINEAR_ATTENUATION", 0.0, **_ATTENUATION),
        Field("quadratic_attenuation", "", "GL_QUADRATIC_ATTENUATION", 0.0, **_ATTENUATION)),
    "light_model": (
        Field("ambient", "rgba", "GL_LIGHT_MODEL_AMBIENT", (0.2, 0.2, 0.2, 1.0), bound=INTENSITY),
        Field("local_viewer", "bool", "GL_LIGHT_MODEL_LOCAL_VIEWER", False),
        Field("two_side", "bool", "GL_LIGHT_MODEL_TWO_SIDE", False)),
    # the thesis' five lights (model.rig): shared colors, placement, and attenuation rule
    "rig": (
        _color("ambient", (0.5, 0.5, 0.5, 1.0), bound=INTENSITY),
        _color("diffuse", (0.8, 0.8, 0.8, 1.0), bound=INTENSITY),
        _color("specular", (0.3, 0.3, 0.3, 1.0), key="specular", bound=INTENSITY),
        Field("factors", "xyz", None, (1.05, 1.05, 0.85)),
        Field("view_scale", "", None, 1.0, 0.0, math.inf, bound=("positive",), key="attenuated"),
        Field("attenuation", "", None, None, **_ATTENUATION),
        Field("falloff", "str", None, "thesis", choices=("thesis", "inverse_square"))),
    # a fitted view: the gain between a linear target and the display (calib.problem.targets)
    "view": (
        Field("exposure", "", None, 1.0, 0.0, math.inf, bound=("positive",)),),
}


def field(kind: str, name: str) -> Field:
    """The Field `name` of `kind` ("material", "light", "light_model", "rig", "view")."""
    for f in FIELDS[kind]:
        if f.name == name:
            return f
    raise KeyError(f"{kind} has no field {name!r}; its fields: "
                   f"{', '.join(f.name for f in FIELDS[kind])}")


def names(kind: str, numeric: bool | None = None) -> tuple[str, ...]:
    """The field names of `kind` in GL's order (only numeric ones, or only switches)."""
    return tuple(f.name for f in FIELDS[kind] if numeric is None or f.numeric == numeric)
