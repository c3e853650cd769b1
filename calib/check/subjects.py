"""What a check renders: a scene file's own scene, or, for a preset file (presets.toml's
layout: `[materials.NAME]` entries, as model/presets_measured.toml), each preset placed on the
reference scene its `provenance.reference` folder holds (`<folder>/scene.toml`), in place of
that scene's material, drawn in linear light (`[render] framebuffer_srgb = true`) where its
provenance says `framebuffer_srgb = true` (the library's pbr_linear_* presets).

    subjects(path) -> [Subject(label, scene), ...]
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

from .errors import CheckError, read_toml

PRESET_KINDS = ("materials", "rigs", "light_models")
VALUES = ("ambient", "diffuse", "specular", "emission", "shininess")


@dataclass(frozen=True)
class Subject:
    """A scene to render: `label` (the scene file's stem, or the preset's name) and `scene`."""

    label: str
    scene: object


def is_preset_file(doc: dict) -> bool:
    return bool(doc) and set(doc) <= set(PRESET_KINDS) and "materials" in doc


def _reference_folder(path: Path, name: str, entry: dict) -> Path:
    """The folder of preset `name`'s reference: relative to the working directory, else to
    the preset file's folder or one above it."""
    ref = (entry.get("provenance") or {}).get("reference")
    if not isinstance(ref, str):
        raise CheckError(f"{path}: [materials.{name}.provenance] has no 'reference' folder; "
                         "only presets fitted to a reference scene can be checked")
    for base in (Path.cwd(), path.parent, *path.resolve().parents):
        if (base / ref / "scene.toml").is_file():
            return base / ref
    raise CheckError(f"{path}: [materials.{name}.provenance] reference = {ref!r}: no "
                     f"{ref}/scene.toml beside the working directory or the preset file")


def preset_scene(path: Path, name: str, entry: dict):
    """The reference scene of preset `name` with its (single) material set to the preset."""
    import tomli_w

    from model.scene import loads_scene

    folder = _reference_folder(path, name, entry)
    doc = tomllib.loads((folder / "scene.toml").read_text())
    materials = doc.get("materials", {})
    bsdf = (entry.get("provenance") or {}).get("bsdf", {})
    target = bsdf.get("reference") if bsdf.get("reference") in materials else None
    if target is None and len(materials) == 1:
        target = next(iter(materials))
    if target is None:
        raise CheckError(f"{path}: preset {name}: {folder}/scene.toml has materials "
                         f"{sorted(materials)}; cannot tell which one the preset replaces")
    materials[target] = {k: entry[k] for k in VALUES if k in entry}
    if (entry.get("provenance") or {}).get("framebuffer_srgb") is True:
        doc.setdefault("render", {})["framebuffer_srgb"] = True   # fitted in linear light
    return loads_scene(tomli_w.dumps(doc), folder, f"{folder / 'scene.toml'} with preset {name}")


def subjects(path) -> list[Subject]:
    """The scenes `calib check PATH` renders: PATH itself, or each preset of a preset file."""
    from model import load_scene

    path = Path(path)
    doc = read_toml(path, "scene or preset file")
    if not is_preset_file(doc):
        return [Subject(path.stem, load_scene(path))]
    return [Subject(name, preset_scene(path, name, entry))
            for name, entry in doc["materials"].items()]
