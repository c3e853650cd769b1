"""Mesh arrays as the renderer draws them.

A `Mesh` is indexed triangles whose vertices each carry a position, a normal and a material:
a vertex shared by faces of two materials (or two OBJ normals) is stored once per combination.
A GL polygon of n > 3 vertices is stored as the fan (v0, v_i, v_i+1) that GL draws, with
`provoking` = 0 (its first vertex gives the flat color); a GL triangle has `provoking` = 2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class MeshError(ValueError):
    """A malformed mesh or mesh file; the message names the file and line."""


@dataclass(frozen=True, eq=False)
class Mesh:
    """Shapes: positions, normals (V, 3) float64 object coordinates; material (V,) int32 index
    into `material_names`; triangles (T, 3) int32 counter-clockwise = front; provoking (T,) int8
    corner whose color a flat-shaded triangle takes; face (T,) int32 the source face (GL_POLYGON)
    each triangle belongs to, consecutive triangles of one face in fan order."""

    positions: np.ndarray
    normals: np.ndarray
    material: np.ndarray
    triangles: np.ndarray
    provoking: np.ndarray
    face: np.ndarray
    material_names: tuple[str, ...]

    @property
    def triangle_material(self) -> np.ndarray:
        """(T,) int32 material index of each triangle (all its vertices share it)."""
        return self.material[self.triangles[:, 0]]

    def with_materials(self, names: tuple[str, ...]) -> "Mesh":
        """The same mesh with material indices re-expressed in the ordered `names`."""
        missing = [n for n in self.material_names if n not in names]
        if missing:
            raise MeshError(f"material(s) {missing} used by the mesh are not defined; "
                            f"defined: {list(names)}")
        remap = np.array([names.index(n) for n in self.material_names], dtype=np.int32)
        return Mesh(self.positions, self.normals, remap[self.material] if len(remap) else
                    self.material, self.triangles, self.provoking, self.face, tuple(names))


def merge(meshes: list[Mesh], names: tuple[str, ...]) -> Mesh:
    """Concatenate meshes in draw order, material indices expressed in the ordered `names`."""
    meshes = [m.with_materials(names) for m in meshes]
    v0 = np.cumsum([0] + [len(m.positions) for m in meshes])
    f0 = np.cumsum([0] + [int(m.face.max()) + 1 if len(m.face) else 0 for m in meshes])
    return Mesh(
        np.concatenate([m.positions for m in meshes]).reshape(-1, 3).astype(np.float64),
        np.concatenate([m.normals for m in meshes]).reshape(-1, 3).astype(np.float64),
        np.concatenate([m.material for m in meshes]).astype(np.int32),
        np.concatenate([m.triangles + v0[i] for i, m in enumerate(meshes)]).reshape(-1, 3)
        .astype(np.int32),
        np.concatenate([m.provoking for m in meshes]).astype(np.int8),
        np.concatenate([m.face + f0[i] for i, m in enumerate(meshes)]).astype(np.int32),
        tuple(names))
