"""What one `[[views]]` entry changes for its view alone: its lights and its objects' placement.

A light that moves between shots, a shot's own light intensity, a sample turned between shots
(a turntable): each view may carry

    lights  = [{ ... }, ...]   entry k: the keys of the scene's k-th [[lights]] entry that
                               differ in this view (any light key); missing keys, and lights
                               past the end of the list, are the scene's; `{}` skips a light
    objects = [{ ... }, ...]   entry k: `rotate` ([angle, x, y, z]) and `translate` ([x, y, z])
                               of the scene's k-th [[objects]] entry in this view, applied after
                               the object's own placement (a turn of the placed object about
                               the world's origin, then a move); `{}` leaves an object as it is

With a rig, entry k is still the k-th [[lights]] entry (GL_LIGHT5 + k): the rig's five lights
are placed for each view's camera already and take no per-view keys.

    lights = view_lights(scene_lights, own)        # the view's [[lights]], as GL sets them
    mesh   = view_mesh(mesh, offsets, transforms)  # the view's geometry

`own` is one dict per light (field name -> model leaf, or the switches `enabled` and `frame`),
as model.state.leaves(..., fill=False) makes them; the leaves may be traced (a fit's values).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .fields import names
from .mesh import Mesh
from .objects import move
from .state import Light

LIGHT_KEYS = names("light")  # every key of a [[lights]] entry may differ per view


def view_light(light: Light, own: dict) -> Light:
    """`light` with the fields of `own` (name -> value) in place of its own."""
    if not own:
        return light
    return Light(**{**{f: getattr(light, f) for f in LIGHT_KEYS}, **own})


def view_lights(lights: tuple[Light, ...], own: tuple[dict, ...]) -> tuple[Light, ...]:
    """The scene's `lights` as one view sets them: light k takes the keys of `own[k]` (a
    shorter `own` leaves the rest as they are)."""
    return tuple(view_light(light, own[k]) if k < len(own) else light
                 for k, light in enumerate(lights))


def view_mesh(mesh: Mesh, offsets: tuple[int, ...], transforms: tuple) -> Mesh:
    """`mesh` with object k's vertices (offsets[k]:offsets[k + 1]) moved by `transforms[k]`,
    a (4, 4) rotation and translation (model.objects.placement), or None (not moved). The
    same Mesh object when nothing moves."""
    if all(t is None for t in transforms):
        return mesh
    positions, normals = mesh.positions.copy(), mesh.normals.copy()
    for k, t in enumerate(transforms):
        if t is not None:
            part = slice(offsets[k], offsets[k + 1])
            positions[part], normals[part] = move(t, positions[part], normals[part])
    return replace(mesh, positions=positions, normals=normals)


def object_of_vertex(offsets: tuple[int, ...], vertex: np.ndarray) -> np.ndarray:
    """(N,) the object (index of its [[objects]] entry) that each of `vertex` (N,) belongs to."""
    return np.searchsorted(np.asarray(offsets), np.asarray(vertex), side="right") - 1
