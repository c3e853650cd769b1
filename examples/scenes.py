"""Scenes shared by the tests, the experiments and the notebooks (examples/scenes/*.toml).

    doc("spot")                          -> the scene-file document, a dict to change
    scene("spot", width=64, height=48)   -> the Scene, at another viewport if asked
    at_defaults(scene)                   -> its materials at OpenGL's defaults: where a fit starts
"""

from __future__ import annotations

import copy
import dataclasses
import tomllib
from pathlib import Path

import tomli_w

from model import Material, loads_scene

HERE = Path(__file__).parent
M5 = ("masonry", "concrete", "aluminum", "wood", "steel")   # the thesis' materials
MATERIAL_FIELDS = ("ambient", "diffuse", "specular", "emission", "shininess")


def doc(name: str) -> dict:
    """A fresh copy of examples/scenes/NAME.toml as a dict."""
    with open(HERE / "scenes" / f"{name}.toml", "rb") as f:
        return copy.deepcopy(tomllib.load(f))


def scene(source: str | dict, base: Path = HERE, **viewport):
    """The Scene of a named example or of a document, with `viewport` keys (width, height)
    replaced where given."""
    d = doc(source) if isinstance(source, str) else copy.deepcopy(source)
    if viewport:
        d["viewport"] = {**d.get("viewport", {}), **viewport}
    return loads_scene(tomli_w.dumps(d), base)


def at_defaults(scene, fields=MATERIAL_FIELDS):
    """The scene with the materials' `fields` at OpenGL's defaults: where a fit starts."""
    gl = Material.make()
    return scene.with_materials({k: dataclasses.replace(m, **{f: getattr(gl, f) for f in fields})
                                 for k, m in scene.lighting.materials.items()})
