"""Mesh arrays as the renderer draws them.

A `Mesh` is indexed triangles whose vertices each carry a position, a normal and a material:
a vertex shared by faces of two materials (or two OBJ normals) is stored once per combination.
A GL polygon of n > 3 vertices is stored as the fan (v0, v_i, v_i+1) that GL draws, with
`provoking` = 0 (its first vertex gives the flat color); a GL triangle has `provoking` = 2.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


class MeshError(ValueError):
    """A malformed mesh or mesh file; the message names the file and line."""


MAX_TRIANGLES = 4_000_000   # about 1.1 KB per triangle while a view is prepared: ~4.4 GB
MAX_OBJ_BYTES = 400 << 20   # an OBJ file of more text than this holds more triangles than that


def check_size(triangles: int, what: str) -> None:
    """MeshError when a mesh of `triangles` triangles would exceed MAX_TRIANGLES (checked
    before it is built)."""
    if triangles > MAX_TRIANGLES:
        raise MeshError(f"{what}: {triangles:,} triangles; at most {MAX_TRIANGLES:,} (about "
                        "1.1 KB each while a view is prepared)")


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


# ---------------------------------------------------------------------------------------------
# Vertex normals (seed section 2.4.2, Figure 2.2), building meshes from polygons, OBJ files.

_PAIR_CHUNK = 1 << 20       # pairs of face-normal groups compared at once by _crease_sums
_DENSE = 512               # groups at one vertex above which _crease_sums uses matrix products


def _flatten(faces) -> tuple[np.ndarray, np.ndarray]:
    """Polygons as flat arrays: corners (C,) int64 position indices and offsets (F+1,) int64,
    face f being corners[offsets[f]:offsets[f+1]]. A face with fewer than 3 corners raises."""
    parts = [np.asarray(f, dtype=np.int64).reshape(-1) for f in faces]
    sizes = np.array([len(p) for p in parts], dtype=np.int64)
    bad = np.flatnonzero(sizes < 3)
    if len(bad):
        raise MeshError(f"face {int(bad[0])} has {int(sizes[bad[0]])} vertices; "
                        "a face needs at least 3")
    offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    corners = np.concatenate(parts) if parts else np.zeros(0, np.int64)
    return corners, offsets


def face_normals(positions: np.ndarray, corners: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(F, 3) unit face normals of the polygons corners (C,) / offsets (F+1,) over positions
    (P, 3), by Newell's method: N = Σ_i q_i × q_{i+1}, q the corners relative to the face's first
    one (2 × area × normal for a planar polygon, the projected-area vector for a warped one).
    Zero-area faces (|N| ≤ 1e-10 Σ|edge|²) get the zero vector."""
    sizes = np.diff(offsets)
    if len(sizes) == 0:
        return np.zeros((0, 3))
    first = offsets[:-1]
    face_of = np.repeat(np.arange(len(sizes)), sizes)
    nxt = np.arange(1, len(corners) + 1)
    nxt[offsets[1:] - 1] = first
    q = positions[corners] - positions[corners[first]][face_of]
    n = np.add.reduceat(np.cross(q, q[nxt]), first, axis=0)
    edge2 = np.add.reduceat(np.sum((q[nxt] - q) ** 2, axis=1), first)
    length = np.linalg.norm(n, axis=1)
    ok = (length > 1e-10 * edge2) & (edge2 > 0)
    return np.where(ok[:, None], n / np.where(ok, length, 1.0)[:, None], 0.0)


def _crease_sums(vertex: np.ndarray, direction: np.ndarray, total: np.ndarray,
                 cos_crease: float) -> np.ndarray:
    """(G, 3) for each group g (groups sorted by `vertex` (G,), unit `direction` (G, 3), normal
    sum `total` (G, 3)): the sum of `total` over the groups h of its vertex with
    direction_g · direction_h ≥ cos_crease. Pairs of groups are formed in chunks of about
    _PAIR_CHUNK; a vertex of more than _DENSE groups is done alone by blocked matrix products."""
    out = np.zeros_like(total)
    start = np.searchsorted(vertex, vertex, "left")
    count = np.searchsorted(vertex, vertex, "right") - start
    dense = count > _DENSE
    for v in np.unique(vertex[dense]):                     # few: each has > _DENSE groups
        lo, hi = np.searchsorted(vertex, [v, v + 1])
        rows = max(1, 4 * _PAIR_CHUNK // (hi - lo))
        for r in range(lo, hi, rows):
            take = direction[r:r + rows] @ direction[lo:hi].T >= cos_crease
            out[r:r + rows] = take.astype(np.float64) @ total[lo:hi]
    count = np.where(dense, 0, count)
    ends = np.cumsum(count)
    g0 = 0
    while g0 < len(vertex):
        g1 = max(int(np.searchsorted(ends, ends[g0] - count[g0] + _PAIR_CHUNK, "right")), g0 + 1)
        cnt = count[g0:g1]
        local = np.repeat(np.arange(g1 - g0), cnt)
        h = start[g0:g1][local] + np.arange(len(local)) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        take = np.sum(direction[g0:g1][local] * direction[h], axis=1) >= cos_crease
        for k in range(3):
            out[g0:g1, k] += np.bincount(local, total[h, k] * take, g1 - g0)
        g0 = g1
    return out


def _corner_normals(positions: np.ndarray, corners: np.ndarray, offsets: np.ndarray,
                    crease_angle_deg: float) -> np.ndarray:
    """(C, 3) normal of each corner: the normalized sum of the unit normals of the faces around
    its vertex that are within `crease_angle_deg` of its own face (every non-degenerate face
    around it for a corner of a zero-area face); zero where no face contributes.

    Faces around a vertex with equal normals (a flat fan, a planar region) form one group, so
    the work is Σ_v u_v² over the u_v distinct face normals at each vertex v."""
    if not 0.0 <= crease_angle_deg <= 180.0:
        raise ValueError(f"crease_angle_deg must be in [0, 180], got {crease_angle_deg}")
    n_face = len(offsets) - 1
    if n_face == 0:
        return np.zeros((len(corners), 3))
    fn = face_normals(positions, corners, offsets)
    face_of = np.repeat(np.arange(n_face), np.diff(offsets))
    # incidences (vertex, face): each face counts once around a vertex
    key, corner_inc = np.unique(corners * n_face + face_of, return_inverse=True)
    inc_v, inc_f = key // n_face, key % n_face
    quant = np.round(fn[inc_f] * 1e9).astype(np.int64)
    groups, inc_group = np.unique(np.column_stack([inc_v, quant]), axis=0, return_inverse=True)
    inc_group = inc_group.reshape(-1)
    total = np.stack([np.bincount(inc_group, fn[inc_f][:, k], len(groups)) for k in range(3)], 1)
    live = np.any(total != 0.0, axis=1)                    # the zero group: degenerate faces
    direction = total / np.where(live, np.linalg.norm(total, axis=1), 1.0)[:, None]
    sums = _crease_sums(groups[:, 0], direction, total,
                        np.cos(np.radians(crease_angle_deg)) - 1e-9)
    around = np.stack([np.bincount(groups[:, 0], total[:, k], len(positions))
                       for k in range(3)], 1)              # all faces of a vertex
    sums = np.where(live[:, None], sums, around[groups[:, 0]])
    out = sums[inc_group[corner_inc.reshape(-1)]]
    length = np.linalg.norm(out, axis=1, keepdims=True)
    return np.where(length > 1e-12, out / np.where(length > 1e-12, length, 1.0), 0.0)


def vertex_normals(positions, faces, crease_angle_deg: float = 30.0) -> list[np.ndarray]:
    """Averaged vertex normals with a crease angle (seed Figure 2.2): the normal of corner k of
    face f is the normalized mean of the unit Newell normals of the faces sharing its vertex
    whose normal is within `crease_angle_deg` of face f's, so a box keeps its edges and a sphere
    is smooth. Zero-area faces contribute nothing; a vertex with only such faces gets (0, 0, 0).

    positions (V, 3); faces: F index sequences, counter-clockwise = front.
    Returns F arrays (n_f, 3), one unit-or-zero normal per corner."""
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    corners, offsets = _flatten(faces)
    if len(corners) and (corners.min() < 0 or corners.max() >= len(positions)):
        raise MeshError(f"face vertex index out of range [0, {len(positions)})")
    normals = _corner_normals(positions, corners, offsets, crease_angle_deg)
    return np.split(normals, offsets[1:-1])


def _assemble(positions: np.ndarray, corners: np.ndarray, offsets: np.ndarray,
              face_material: np.ndarray, names: tuple[str, ...], normals: np.ndarray) -> Mesh:
    """The Mesh of validated flat polygons: corners (C,), offsets (F+1,), face_material (F,)
    index into `names`, normals (C, 3) per corner."""
    sizes = np.diff(offsets)
    corner_material = np.repeat(face_material, sizes).astype(np.int64)
    normals = np.asarray(normals, dtype=np.float64) + 0.0            # -0.0 -> 0.0 for the key
    key = np.column_stack([corners, np.ascontiguousarray(normals).view(np.int64), corner_material])
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)                                      # vertices in first-use order
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    vertex = rank[inv.reshape(-1)]
    keep = first[order]
    n_tri = sizes - 2
    tri_face = np.repeat(np.arange(len(sizes)), n_tri)
    i = np.arange(int(n_tri.sum())) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri) + 1
    start = offsets[:-1][tri_face]
    tri = vertex[np.stack([start, start + i, start + i + 1], axis=1)]
    return Mesh(positions[corners[keep]].reshape(-1, 3), normals[keep].reshape(-1, 3),
                corner_material[keep].astype(np.int32), tri.reshape(-1, 3).astype(np.int32),
                np.where(sizes[tri_face] == 3, 2, 0).astype(np.int8),
                tri_face.astype(np.int32), names)


def build_mesh(positions, faces, material_names_per_face, normals=None,
               crease_angle_deg: float = 30.0) -> Mesh:
    """A Mesh from polygons. positions (P, 3); faces: F index sequences into positions (CCW =
    front); material_names_per_face: F names; normals: F arrays (n_f, 3) per corner, or None for
    `vertex_normals(positions, faces, crease_angle_deg)`.

    Vertices are deduplicated by (position index, normal, material), in first-use order. A face
    of 3 vertices becomes one GL triangle (provoking 2), a face of n > 3 the GL_POLYGON fan
    (v0, v_i, v_i+1), i = 1..n-2 (provoking 0); `face` is the face's index in `faces`;
    `material_names` are the names in first-use order."""
    positions = np.asarray(positions, dtype=np.float64)
    if positions.ndim != 2 or positions.shape[1] != 3:
        raise MeshError(f"positions must have shape (P, 3), got {positions.shape}")
    if not np.all(np.isfinite(positions)):
        raise MeshError(f"position {int(np.flatnonzero(~np.isfinite(positions).all(1))[0])} "
                        "is not finite")
    corners, offsets = _flatten(faces)
    n_face = len(offsets) - 1
    if len(material_names_per_face) != n_face:
        raise MeshError(f"{len(material_names_per_face)} material names for {n_face} faces")
    bad = np.flatnonzero((corners < 0) | (corners >= len(positions)))
    if len(bad):
        f = int(np.searchsorted(offsets, bad[0], "right") - 1)
        raise MeshError(f"face {f} has vertex index {int(corners[bad[0]])}, out of range "
                        f"[0, {len(positions)})")
    names = tuple(dict.fromkeys(material_names_per_face))
    lookup = {n: i for i, n in enumerate(names)}
    face_material = np.array([lookup[n] for n in material_names_per_face], dtype=np.int64)
    if normals is None:
        flat_normals = _corner_normals(positions, corners, offsets, crease_angle_deg)
    else:
        if len(normals) != n_face:
            raise MeshError(f"{len(normals)} normal arrays for {n_face} faces")
        parts = [np.asarray(n, dtype=np.float64).reshape(-1, 3) for n in normals]
        for f, part in enumerate(parts):
            if len(part) != offsets[f + 1] - offsets[f] or not np.all(np.isfinite(part)):
                raise MeshError(f"face {f}: normals must be finite, one (3,) per corner")
        flat_normals = np.concatenate(parts) if parts else np.zeros((0, 3))
    return _assemble(positions, corners, offsets, face_material, names, flat_normals)


def _obj_numbers(path, lineno: int, words: list[str], counts: tuple[int, ...]) -> list[float]:
    """The first three of `words` as finite floats; their number must be one of `counts`."""
    if len(words) not in counts:
        raise MeshError(f"{path}:{lineno}: expected {' or '.join(map(str, counts))} numbers, "
                        f"got {len(words)}")
    try:
        values = [float(w) for w in words]
    except ValueError:
        bad = next(w for w in words if not _is_float(w))
        raise MeshError(f"{path}:{lineno}: {bad!r} is not a number") from None
    if not all(np.isfinite(values)):
        raise MeshError(f"{path}:{lineno}: coordinate {words} is not finite")
    return values[:3]


def _is_float(word: str) -> bool:
    try:
        float(word)
    except ValueError:
        return False
    return True


def _obj_index(path, lineno: int, word: str, count: int, what: str) -> int:
    """A 1-based (or negative, relative to the `count` defined so far) OBJ index, 0-based."""
    try:
        i = int(word)
    except ValueError:
        raise MeshError(f"{path}:{lineno}: {what} index {word!r} is not an integer") from None
    if i == 0:
        raise MeshError(f"{path}:{lineno}: {what} index 0 is invalid (OBJ indices start at 1)")
    if i < 0 and count + i < 0:
        raise MeshError(f"{path}:{lineno}: relative {what} index {i} is out of range: "
                        f"{count} {what}(s) defined before this line")
    return i - 1 if i > 0 else count + i


def load_obj(path, default_material: str, crease_angle_deg: float = 30.0) -> Mesh:
    """A Mesh from a Wavefront OBJ file: `v x y z [w]` (w, or trailing vertex colors r g b,
    ignored), `vn`, `usemtl NAME`, and `f` with corners `i`, `i/t`, `i//n`, `i/t/n` (1-based,
    or negative = relative to the last one defined). Faces before any `usemtl` take `default_material`. A face whose corners all have a
    `vn` uses those normals (as given, not normalized); other faces get `vertex_normals` with
    `crease_angle_deg`. `vt`, `o`, `g`, `s`, `mtllib`, other statements and comments are
    ignored. Every problem raises MeshError naming the file, the line and what is wrong."""
    try:
        size = Path(path).stat().st_size
        if size > MAX_OBJ_BYTES:
            raise MeshError(f"{path}: {size:,} bytes of OBJ text; at most {MAX_OBJ_BYTES:,} "
                            f"(about {MAX_TRIANGLES:,} triangles)")
        with open(path, "rb") as file:
            data = file.read()
    except FileNotFoundError:
        raise MeshError(f"{path}: no such OBJ file") from None
    except OSError as e:
        raise MeshError(f"{path}: cannot read OBJ file: {e.strerror or e}") from None
    positions: list[list[float]] = []
    vns: list[list[float]] = []
    faces: list[tuple[int, list[int], list[int] | None, str]] = []   # line, v, vn, material
    material = default_material
    pending, pending_line = "", 0
    for lineno, raw in enumerate(data.splitlines(), 1):
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise MeshError(f"{path}:{lineno}: not UTF-8 text") from None
        if pending:
            text, lineno = pending + " " + text, pending_line
        text = text.split("#", 1)[0].rstrip()
        if text.endswith("\\"):                                  # OBJ line continuation
            pending, pending_line = text[:-1], lineno
            continue
        pending = ""
        words = text.split()
        if not words:
            continue
        keyword, args = words[0], words[1:]
        if keyword == "v":
            positions.append(_obj_numbers(path, lineno, args, (3, 4, 6, 7)))
        elif keyword == "vn":
            vns.append(_obj_numbers(path, lineno, args, (3,)))
        elif keyword == "usemtl":
            if not args:
                raise MeshError(f"{path}:{lineno}: usemtl needs a material name")
            material = text.split(None, 1)[1].strip()
        elif keyword == "f":
            if len(args) < 3:
                raise MeshError(f"{path}:{lineno}: a face needs at least 3 vertices, "
                                f"got {len(args)}")
            v_idx, n_idx = [], []
            for corner in args:
                parts = corner.split("/")
                if len(parts) > 3 or not parts[0]:
                    raise MeshError(f"{path}:{lineno}: bad face corner {corner!r} "
                                    "(expected i, i/t, i//n or i/t/n)")
                v_idx.append(_obj_index(path, lineno, parts[0], len(positions), "vertex"))
                if len(parts) > 1 and parts[1]:
                    _obj_index(path, lineno, parts[1], 1 << 62, "texture")  # syntax only
                if len(parts) == 3 and parts[2]:
                    n_idx.append(_obj_index(path, lineno, parts[2], len(vns), "normal"))
            faces.append((lineno, v_idx, n_idx if len(n_idx) == len(v_idx) else None,
                          material))
    if pending:
        raise MeshError(f"{path}:{pending_line}: line continuation '\\' at the end of the file")
    if not faces:
        raise MeshError(f"{path}: no faces (an OBJ mesh needs at least one 'f' statement)")
    check_size(sum(len(f[1]) - 2 for f in faces), str(path))
    for lineno, v_idx, n_idx, _ in faces:
        for idx, count, what in ((v_idx, len(positions), "vertex"), (n_idx or [], len(vns),
                                                                     "normal")):
            bad = [i for i in idx if i >= count]
            if bad:
                raise MeshError(f"{path}:{lineno}: {what} index {bad[0] + 1} is out of range: "
                                f"the file defines {count} {what}(s)")
    pos = np.array(positions, dtype=np.float64).reshape(-1, 3)
    corners, offsets = _flatten([f[1] for f in faces])
    if all(f[2] is not None for f in faces):
        normals = np.zeros((len(corners), 3))
    else:
        normals = _corner_normals(pos, corners, offsets, crease_angle_deg)
    vn = np.array(vns, dtype=np.float64).reshape(-1, 3)
    for k, (_, _, n_idx, _) in enumerate(faces):
        if n_idx is not None:
            normals[offsets[k]:offsets[k + 1]] = vn[n_idx]
    names = tuple(dict.fromkeys(f[3] for f in faces))
    lookup = {n: i for i, n in enumerate(names)}
    face_material = np.array([lookup[f[3]] for f in faces], dtype=np.int64)
    return _assemble(pos, corners, offsets, face_material, names, normals)
