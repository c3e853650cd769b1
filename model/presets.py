"""The shipped presets, read once: the thesis' constants (`presets.toml`, seed section 3.3,
exactly as its C code sets them) and the library fitted to physically based references
(`presets_measured.toml`, written by experiments/preset_library.py: `pbr_<material>` for the
thesis' renderer, `pbr_linear_<material>` for `[render] framebuffer_srgb = true`, which their
provenance states as `framebuffer_srgb`), and the rigs fitted with those materials
(`presets_rig.toml`, experiments/joint_rig.py: rig `pbr_fitted` with its materials
`pbr_fitted_<material>`).

    preset("materials", "steel")   -> {"ambient": [...], ..., "shininess": 80.0}
    preset_names("materials")      -> ("masonry", "concrete", "aluminum", "wood", "steel", ...)

Kinds: "materials", "rigs", "light_models". A preset's values are scene-file values (lists of
numbers, booleans); a measured preset also carries `provenance` and per-value `stderr` and
intervals, which `preset` leaves out (`preset_entry` keeps them).
"""

from __future__ import annotations

import tomllib
from functools import cache
from pathlib import Path

HERE = Path(__file__).parent
PRESET_FILES = (HERE / "presets.toml", HERE / "presets_measured.toml", HERE / "presets_rig.toml")
KINDS = ("materials", "rigs", "light_models")
META = ("provenance", "uncertainty")  # what a measured preset holds beside its values


class PresetError(KeyError):
    """An unknown preset name or kind; the message lists the valid ones."""

    def __str__(self) -> str:
        return str(self.args[0])


@cache
def _table() -> dict:
    """Every preset file merged by kind; a name defined twice is an error."""
    out = {kind: {} for kind in KINDS}
    for path in PRESET_FILES:
        if not path.exists():
            continue
        with open(path, "rb") as f:
            doc = tomllib.load(f)
        for kind, table in doc.items():
            if kind not in KINDS:
                raise PresetError(f"{path}: unknown preset kind {kind!r}; kinds: {', '.join(KINDS)}")
            twice = set(table) & set(out[kind])
            if twice:
                raise PresetError(f"{path}: {kind} preset(s) {sorted(twice)} defined twice")
            out[kind].update({name: {**entry, "file": path.name} for name, entry in table.items()})
    return out


def reload() -> None:
    """Read the preset files again at the next lookup (after one was regenerated)."""
    _table.cache_clear()


def _kind(kind: str) -> dict:
    if kind not in KINDS:
        raise PresetError(f"unknown preset kind {kind!r}; valid kinds: {', '.join(KINDS)}")
    return _table()[kind]


def preset_names(kind: str = "materials") -> tuple[str, ...]:
    """Names of the shipped presets of `kind`, thesis presets first."""
    return tuple(_kind(kind))


def preset_entry(kind: str, name: str) -> dict:
    """The whole entry of preset `name`: its values, `file`, and for a measured preset its
    `provenance` and `uncertainty`."""
    table = _kind(kind)
    if name not in table:
        raise PresetError(f"unknown {kind[:-1].replace('_', ' ')} preset {name!r}; valid "
                          f"presets: {', '.join(table)}")
    return dict(table[name])


def preset(kind: str, name: str) -> dict:
    """The values of preset `name` of `kind`, as a scene file would give them."""
    return {k: v for k, v in preset_entry(kind, name).items() if k not in META + ("file",)}
