"""Uniform subdivision of a mesh's triangles, for Gouraud shading with more lighting samples.

Gouraud shading lights only vertices: a highlight that falls between them is not drawn at all.
`subdivide(mesh, k)` splits every triangle into k² by the lattice of points
v0 + (i/k)(v1 − v0) + (j/k)(v2 − v0), i, j >= 0, i + j <= k. New vertices take the same
barycentric mix of the corners' positions and normals (the lighting normalizes normals), and
the triangle's material. Points on an edge are shared by the triangles that share the edge's
two vertices, so the subdivided mesh has no T-junctions and rasterizes without cracks; its
silhouette and every pixel's triangle plane are those of the original mesh. Every new triangle
is a GL triangle (provoking vertex 2), its own face.
"""

from __future__ import annotations

import numpy as np

from .mesh import Mesh


def lattice(k: int) -> tuple[np.ndarray, np.ndarray]:
    """(points (L, 2) int (i, j), triangles (k², 3) indices into points), counter-clockwise
    in (i, j) as the corners (0, 0), (k, 0), (0, k)."""
    pts = np.array([(i, j) for j in range(k + 1) for i in range(k + 1 - j)])
    index = {tuple(p): n for n, p in enumerate(pts)}
    tris = []
    for j in range(k):
        for i in range(k - j):
            tris.append((index[i, j], index[i + 1, j], index[i, j + 1]))
            if i + j + 1 < k:
                tris.append((index[i + 1, j], index[i + 1, j + 1], index[i, j + 1]))
    return pts, np.array(tris)


def subdivide(mesh: Mesh, k: int) -> Mesh:
    """`mesh` with each triangle split into k² (k >= 1; k = 1 returns the mesh itself)."""
    if k == 1:
        return mesh
    pts, small = lattice(k)
    tri = mesh.triangles.astype(np.int64)                         # (T, 3)
    T, L = len(tri), len(pts)
    i, j = pts[:, 0], pts[:, 1]
    w = np.stack([k - i - j, i, j], axis=1)                        # (L, 3) lattice weights
    # a key per (triangle, lattice point) that names the same vertex wherever it is shared:
    # a corner: (id, -1, 0); on the edge of ids a < b: (a, b, steps from a); inside: (-1-t, i, j)
    key = np.empty((T, L, 3), np.int64)
    key[..., 0], key[..., 1], key[..., 2] = -1 - np.arange(T)[:, None], i, j
    zero = w == 0
    for c in range(3):                                             # corners
        at = (w[:, c] == k)
        key[:, at] = np.stack([tri[:, c], np.full(T, -1), np.zeros(T, np.int64)], 1)[:, None]
    for a, b in ((0, 1), (1, 2), (2, 0)):                          # edges, corners excluded
        other = 3 - a - b
        on = zero[:, other] & ~zero[:, a] & ~zero[:, b]
        ida, idb = tri[:, a][:, None], tri[:, b][:, None]
        lo, hi = np.minimum(ida, idb), np.maximum(ida, idb)
        step = np.where(ida == lo, w[on, b][None], w[on, a][None])  # steps from the lower id
        key[:, on] = np.stack(np.broadcast_arrays(lo, hi, step), axis=-1)
    keys, first, inverse = np.unique(key.reshape(-1, 3), axis=0, return_index=True,
                                     return_inverse=True)
    order = np.argsort(first)                                      # vertices in first-use order
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    vertex = rank[inverse.reshape(-1)].reshape(T, L)
    mix = w / k                                                    # (L, 3)

    def blend(attribute: np.ndarray) -> np.ndarray:
        corners = attribute[tri]                                   # (T, 3, 3)
        values = np.einsum("lc,tcx->tlx", mix, corners).reshape(-1, 3)
        return values[first[order]]

    triangles = vertex[:, small].reshape(-1, 3).astype(np.int32)
    n_tri = len(triangles)
    return Mesh(blend(mesh.positions), blend(mesh.normals),
                np.repeat(mesh.material[tri[:, 0]], L)[first[order]].astype(np.int32),
                triangles, np.full(n_tri, 2, np.int8), np.arange(n_tri, dtype=np.int32),
                mesh.material_names)


def count_for(mesh: Mesh, max_edge: float) -> int:
    """The smallest k for which every edge of `mesh`, split into k, is at most `max_edge`."""
    p = mesh.positions[mesh.triangles]                             # (T, 3, 3)
    longest = float(np.linalg.norm(p - np.roll(p, 1, axis=1), axis=-1).max(initial=0.0))
    return max(1, int(np.ceil(longest / max_edge - 1e-9)))
