"""A scene file's `[[objects]]` entry -> Mesh: an OBJ file or a built-in shape, placed
(`scale`, then `rotate`, then `translate`) and optionally subdivided (`subdivide = k` splits
every triangle into k², `max_edge = L` picks the smallest k that makes every edge at most L
long).

Sizes are checked before anything is allocated: a mesh of more than model.mesh.MAX_TRIANGLES
triangles (an OBJ file, a shape, or after subdivision) is refused with the count and the
limit.

A placement is glRotate's and glTranslate's: `rotate = [angle, x, y, z]` turns by `angle`
degrees counter-clockwise about the axis (x, y, z) through the origin (looking from the axis'
tip toward the origin), `translate = [x, y, z]` moves; `placement(rotate, translate)` is the
(4, 4) matrix T·R, the same that `glTranslate` then `glRotate` leave on the modelview. A
`[[views]]` entry's per-view transform of an object (model.perview) uses the same two keys.
"""

from __future__ import annotations

import inspect
from dataclasses import replace
from pathlib import Path

import numpy as np

from . import mesh as meshes
from .mesh import Mesh, MeshError, check_size
from .subdivide import count_for, subdivide


class ObjectError(ValueError):
    """A bad `[[objects]]` key; the message starts with the key."""


PLACEMENT_KEYS = {"rotate": "xyzw", "translate": "xyz"}
OBJECT_KEYS = {"mesh": str, "material": str, "params": dict, "crease_angle": float,
               "scale": float, **PLACEMENT_KEYS, "subdivide": "count", "max_edge": float}


def rotation(angle: float, axis) -> np.ndarray:
    """glRotate's (3, 3) matrix: `angle` degrees about `axis` (3,), normalized; a zero axis
    raises ObjectError."""
    axis = np.asarray(axis, np.float64)
    length = float(np.linalg.norm(axis))
    if not length > 0:
        raise ObjectError(f"rotate = [{angle:g}, {', '.join(f'{a:g}' for a in axis)}]: the "
                          "axis (the last three numbers) must not be zero")
    x, y, z = axis / length
    c, s = np.cos(np.radians(angle)), np.sin(np.radians(angle))
    cross = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.outer([x, y, z], [x, y, z]) * (1 - c) + c * np.eye(3) + s * cross


def placement(rotate=None, translate=None) -> np.ndarray:
    """(4, 4) T·R of a `rotate` ([angle, x, y, z]) and a `translate` ([x, y, z]); either may
    be None (no turn, no move)."""
    m = np.eye(4)
    if rotate is not None:
        m[:3, :3] = rotation(rotate[0], rotate[1:])
    if translate is not None:
        m[:3, 3] = translate
    return m


def move(matrix: np.ndarray, positions: np.ndarray, normals: np.ndarray):
    """(positions, normals) (N, 3) with `matrix` (4, 4), a rotation and a translation, applied
    (to the normals its rotation alone)."""
    rot, offset = matrix[:3, :3], matrix[:3, 3]
    if np.array_equal(rot, np.eye(3)):          # a move only: the positions' bits as they were
        return positions + offset, normals
    return positions @ rot.T + offset, normals @ rot.T


def transformed(m: Mesh, matrix: np.ndarray) -> Mesh:
    """`m` moved by `matrix` (`move`)."""
    positions, normals = move(matrix, m.positions, m.normals)
    return replace(m, positions=positions, normals=normals)


def load_object(values: dict, base: Path) -> Mesh:
    """The Mesh of one checked `[[objects]]` table (model.scene.read_table); paths resolve
    against `base`. Raises ObjectError naming the key, or MeshError (an OBJ file's line) or
    ValueError (a shape's parameter)."""
    from . import shapes  # noqa: PLC0415  (procedural shapes are only needed here)

    if "mesh" not in values:
        raise ObjectError(f"mesh: missing; give an OBJ path or one of the built-in shapes "
                        f"{', '.join(shapes.SHAPES)}")
    ref, material = values["mesh"], values.get("material", "default")
    crease = values.get("crease_angle", 30.0)
    if not 0.0 <= crease <= 180.0:
        raise ObjectError(f"crease_angle = {crease}: must be in [0, 180] degrees")
    scale = values.get("scale", 1.0)
    if not scale > 0:
        raise ObjectError(f"scale = {scale}: must be > 0")
    if ref.lower().endswith(".obj"):
        if "params" in values:
            raise ObjectError("params: only built-in shapes take params")
        m = meshes.load_obj(base / ref, material, crease)
    else:
        if ref not in shapes.SHAPES:
            raise ObjectError(f"mesh = {ref!r}: not an .obj path and not a built-in shape; "
                            f"shapes: {', '.join(shapes.SHAPES)}")
        params = dict(values.get("params", {}))
        if "material" in values and "material" in params:
            raise ObjectError(f"material = {values['material']!r} and params.material = "
                              f"{params['material']!r}: give the shape's material once (material)")
        if "material" in values:
            if "material" not in inspect.signature(shapes.SHAPES[ref]).parameters:
                raise ObjectError(f"material: the built-in shape {ref!r} has its own materials; "
                                "define them under [materials] instead")
            params["material"] = material
        m = shapes.make_shape(ref, **params)
    matrix = placement(values.get("rotate"), values.get("translate"))
    m = transformed(replace(m, positions=m.positions * scale), matrix)
    return _subdivided(m, values)


def _subdivided(m: Mesh, values: dict) -> Mesh:
    if "subdivide" in values and "max_edge" in values:
        raise ObjectError("subdivide and max_edge: give one of them")
    k = values.get("subdivide", 1)
    what = f"subdivide = {k}"
    if "max_edge" in values:
        if not values["max_edge"] > 0:
            raise ObjectError(f"max_edge = {values['max_edge']}: must be > 0")
        k = count_for(m, values["max_edge"])
        what = f"max_edge = {values['max_edge']:g} (splits each edge into {k:,})"
    try:
        check_size(len(m.triangles) * k * k, what)
    except MeshError as e:
        raise ObjectError(str(e)) from None
    return subdivide(m, k)
