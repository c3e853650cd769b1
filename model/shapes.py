"""The thesis' structures, procedurally (seed Figures 3.1-3.13), as `Mesh`es.

Units are meters, y is up, x and z are centered on the origin; the structures stand on y = 0
(their footings reach a little below), `box` and `sphere` are centered on the origin. Every face
is counter-clockwise seen from outside. Structures are unions of closed hexahedra (box members,
mitered where a member bends) with their own vertices, so the 30° crease keeps every edge sharp.
Faces 6k..6k+5 of those meshes are hexahedron k. Members that meet penetrate or abut; no two faces facing the same way share a plane where they
overlap, so a depth-buffered rendering has no z-fighting to compare against OpenGL.

Materials are the thesis' five presets: "masonry", "concrete", "aluminum", "wood", "steel".
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from itertools import pairwise

import numpy as np

from .mesh import Mesh, build_mesh, check_size

# corner k of a hexahedron is (ix, iy, iz) = (k & 1, k >> 1 & 1, k >> 2) along its right-handed
# local axes (x, y, z); the six faces, counter-clockwise seen from outside: -x +x -y +y -z +z
HEX_FACES = np.array([[0, 4, 6, 2], [1, 3, 7, 5], [0, 1, 5, 4],
                      [2, 6, 7, 3], [0, 2, 3, 1], [4, 5, 7, 6]])
_BITS = np.array([[k & 1, k >> 1 & 1, k >> 2] for k in range(8)])


def boxes(lo, hi) -> np.ndarray:
    """(S, 8, 3) corners of axis-aligned boxes with opposite corners lo, hi (S, 3) or (3,)."""
    lo, hi = np.broadcast_arrays(np.asarray(lo, float), np.asarray(hi, float))
    lo, hi = lo.reshape(-1, 3), hi.reshape(-1, 3)
    return np.where(_BITS[None] == 1, hi[:, None], lo[:, None])


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def members(points, up, width: float, depth: float, closed: bool = False) -> np.ndarray:
    """(S, 8, 3) box members of cross-section width × depth along a polyline, mitered at its
    bends so consecutive members share their end faces (S = K - 1 open, K closed).

    points (K, 3) centerline; up (S, 3) or (3,): the depth direction of each member (made
    orthogonal to it; for a planar polyline, consistently to one side of its plane's curve, as
    the outward radial of an arc). Width runs along up × direction. Open ends are cut square."""
    p = np.asarray(points, float)
    a, b = (p, np.roll(p, -1, axis=0)) if closed else (p[:-1], p[1:])
    d = _unit(b - a)
    u = np.broadcast_to(np.asarray(up, float), d.shape)
    u = _unit(u - np.sum(u * d, axis=1, keepdims=True) * d)
    s = np.cross(u, d)
    bisect = _unit(d + np.roll(d, 1, axis=0))             # miter normal at the start of each
    m0, m1 = bisect.copy(), np.roll(bisect, -1, axis=0)
    if not closed:
        m0[0], m1[-1] = d[0], d[-1]
    ix, iy, iz = (_BITS[:, k][None, :, None] for k in range(3))
    offset = (ix - 0.5) * width * s[:, None] + (iy - 0.5) * depth * u[:, None]   # (S, 8, 3)
    node = np.where(iz == 1, b[:, None], a[:, None])
    m = np.where(iz == 1, m1[:, None], m0[:, None])
    t = np.sum((node - a[:, None] - offset) * m, axis=2, keepdims=True) / \
        np.sum(d[:, None] * m, axis=2, keepdims=True)
    return a[:, None] + offset + t * d[:, None]


class _Parts:
    """Closed hexahedra collected with their materials, then one `Mesh`."""

    def __init__(self) -> None:
        self.corners: list[np.ndarray] = []
        self.materials: list[str] = []

    def add(self, corners: np.ndarray, material: str) -> None:
        """corners (S, 8, 3) or (8, 3), laid out as `HEX_FACES` expects."""
        corners = np.asarray(corners, float).reshape(-1, 8, 3)
        check_size(12 * (sum(len(c) for c in self.corners) + len(corners)), "shape")
        self.corners.append(corners)
        self.materials += [material] * (6 * len(corners))

    def box(self, lo, hi, material: str) -> None:
        self.add(boxes(lo, hi), material)

    def mesh(self) -> Mesh:
        corners = np.concatenate(self.corners)
        faces = (np.arange(len(corners))[:, None, None] * 8 + HEX_FACES[None]).reshape(-1, 4)
        return build_mesh(corners.reshape(-1, 3), faces, self.materials)


MAX_COUNT = 10_000  # largest count parameter (segments, rings, bays, stories, ...)


def _check(**values) -> None:
    """Each keyword is (value, minimum, is_integer); raise ValueError naming the bad ones:
    not a number, not finite, below its minimum, not an integer, a count above MAX_COUNT."""
    for name, (value, minimum, integer) in values.items():
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise ValueError(f"params.{name} = {value!r}: expected a number")
        if integer and int(value) != value:
            raise ValueError(f"params.{name} must be an integer, got {value!r}")
        if not np.isfinite(value) or value < minimum:
            raise ValueError(f"params.{name} must be at least {minimum}, got {value!r}")
        if integer and value > MAX_COUNT:
            raise ValueError(f"params.{name} = {value!r}: at most {MAX_COUNT}")
        if not integer and abs(value) > 1e9:
            raise ValueError(f"params.{name} = {value!r}: too large; at most 1e9")


def _facade_boxes(face: tuple[int, float, float], centers, width: float, inner: float,
                  outer: float, y0: float, y1: float) -> np.ndarray:
    """(S, 8, 3) boxes on a facade running along axis face[0] (0 = x, 2 = z) in the plane
    (other axis) = face[1] with outward sign face[2]: centered at `centers` (S,) along it,
    `width` wide, from `inner` to `outer` meters in front of the plane, from y0 to y1."""
    axis, plane, sign = face
    centers = np.asarray(centers, float)
    lo, hi = np.zeros((len(centers), 3)), np.zeros((len(centers), 3))
    lo[:, axis], hi[:, axis] = centers - width / 2, centers + width / 2
    lo[:, 2 - axis], hi[:, 2 - axis] = sorted([plane + sign * inner, plane + sign * outer])
    lo[:, 1], hi[:, 1] = y0, y1
    return boxes(lo, hi)


def box(size: float = 1.0, material: str = "concrete") -> Mesh:
    """A cube of edge `size` centered on the origin: 6 faces, 12 triangles."""
    _check(size=(size, 1e-9, False))
    parts = _Parts()
    parts.box([-size / 2] * 3, [size / 2] * 3, material)
    return parts.mesh()


def sphere(radius: float = 1.0, segments: int = 32, rings: int = 16,
           material: str = "steel") -> Mesh:
    """A UV sphere centered on the origin, poles on the y axis, smooth averaged normals:
    `segments` around, `rings` from pole to pole; 2 · segments · (rings - 1) triangles."""
    _check(radius=(radius, 1e-9, False), segments=(segments, 3, True), rings=(rings, 2, True))
    check_size(2 * segments * (rings - 1), "sphere")
    theta = np.pi * np.arange(1, rings) / rings                       # polar angle of each ring
    phi = 2 * np.pi * np.arange(segments) / segments
    ring = np.stack([np.sin(theta)[:, None] * np.cos(phi), np.cos(theta)[:, None] +
                     0 * phi, np.sin(theta)[:, None] * np.sin(phi)], axis=-1).reshape(-1, 3)
    positions = radius * np.concatenate([[[0, 1, 0]], ring, [[0, -1, 0]]])
    south, j = len(positions) - 1, np.arange(segments)
    k = (j + 1) % segments

    def at(r, c):                                                    # ring r, column c
        return 1 + r * segments + c

    faces = [[0, at(0, k[i]), at(0, i)] for i in j]
    faces += [[at(r, i), at(r, k[i]), at(r + 1, k[i]), at(r + 1, i)]
              for r in range(rings - 2) for i in j]
    faces += [[south, at(rings - 2, i), at(rings - 2, k[i])] for i in j]
    return build_mesh(positions, faces, [material] * len(faces))


def cylinder(radius: float = 0.5, height: float = 1.0, segments: int = 32,
             material: str = "steel") -> Mesh:
    """A closed cylinder centered on the origin, axis on y: `segments` side quads with smooth
    radial normals (cos φ, 0, sin φ), and two flat caps at y = ±height/2, each one polygon of
    `segments` corners with normal ±y (a GL polygon fan); 2 · segments + 2 · (segments - 2)
    triangles."""
    _check(radius=(radius, 1e-9, False), height=(height, 1e-9, False),
           segments=(segments, 3, True))
    check_size(4 * segments - 4, "cylinder")
    phi = 2 * np.pi * np.arange(segments) / segments
    radial = np.stack([np.cos(phi), np.zeros_like(phi), np.sin(phi)], axis=1)   # (S, 3)
    lo = radius * radial + [0, -height / 2, 0]
    hi = radius * radial + [0, height / 2, 0]
    positions = np.concatenate([lo, hi])                       # bottom ring 0..S-1, top S..2S-1
    j = np.arange(segments)
    k = (j + 1) % segments
    # seen from outside (from +r), φ increasing runs from +x toward +z, i.e. to the left when
    # y is up: bottom j, top j, top k, bottom k is counter-clockwise
    faces = [[j[i], segments + j[i], segments + k[i], k[i]] for i in j]
    normals = [radial[[j[i], j[i], k[i], k[i]]] for i in j]
    faces += [list(segments + j[::-1]), list(j)]               # top seen from +y, bottom from -y
    normals += [np.tile([0.0, 1.0, 0.0], (segments, 1)), np.tile([0.0, -1.0, 0.0], (segments, 1))]
    return build_mesh(positions, faces, [material] * len(faces), normals=normals)


def building(bays_long: int = 20, bays_short: int = 7, stories: int = 4, bay: float = 2.4,
             story_height: float = 3.6, base_height: float = 1.2, penthouse: bool = True) -> Mesh:
    """A Cobleigh-Hall-like block (seed Figures 3.1-3.7): a concrete plinth, per story a masonry
    spandrel and lintel band with masonry piers between recessed aluminum windows (one aluminum
    mullion each) and a protruding concrete floor band, a flat concrete roof with a masonry
    parapet and a masonry penthouse. Plan bays_long · bay by bays_short · bay (x by z)."""
    _check(bays_long=(bays_long, 1, True), bays_short=(bays_short, 1, True),
           stories=(stories, 1, True), bay=(bay, 1.0, False),
           story_height=(story_height, 2.0, False), base_height=(base_height, 0.2, False))
    hx, hz = bays_long * bay / 2, bays_short * bay / 2       # wall plane half-extents
    recess, proud, slab, sill, lintel = 0.3, 0.06, 0.35, 0.9, 0.5
    parts = _Parts()
    parts.box([-hx - 0.4, 0, -hz - 0.4], [hx + 0.4, base_height, hz + 0.4], "concrete")
    top = base_height + stories * story_height
    parts.box([-hx + recess, base_height - 0.1, -hz + recess],          # glazing, behind all
              [hx - recess, top - slab + 0.15, hz - recess], "aluminum")
    for k in range(stories):
        y0 = base_height + k * story_height
        y1 = y0 + story_height - slab                          # under the floor band above
        wy0, wy1 = y0 + sill, y1 - lintel                      # window opening
        parts.box([-hx, y0 - 0.05, -hz], [hx, wy0, hz], "masonry")      # spandrel band
        parts.box([-hx, wy1, -hz], [hx, y1 + 0.05, hz], "masonry")      # lintel band
        if k < stories - 1:
            parts.box([-hx - 0.15, y1, -hz - 0.15], [hx + 0.15, y1 + slab, hz + 0.15],
                      "concrete")
        for half, n, axis in ((hx, bays_long, 0), (hz, bays_short, 2)):
            along = -half + bay * np.arange(n + 1)
            plane = hz if axis == 0 else hx
            for sign in (-1.0, 1.0):                           # the facades facing -/+
                face = (axis, sign * plane, sign)
                parts.add(_facade_boxes(face, along[1:-1], 0.4 * bay, -recess - 0.1, proud,
                                        wy0 - 0.03, wy1 + 0.03), "masonry")       # piers
                parts.add(_facade_boxes(face, along[:-1] + bay / 2, 0.08, -recess - 0.03,
                                        -recess + 0.08, wy0 - 0.02, wy1 + 0.02), "aluminum")
        for sx in (-1.0, 1.0):                                 # corner piers
            for sz in (-1.0, 1.0):
                c = np.array([sx * hx, 0, sz * hz])
                e = np.array([sx, 0, sz])
                a, b = c - e * (recess + 0.1), c + e * proud
                parts.box(np.minimum(a, b) + [0, wy0 - 0.03, 0],
                          np.maximum(a, b) + [0, wy1 + 0.03, 0], "masonry")
    roof = top - slab
    parts.box([-hx - 0.3, roof, -hz - 0.3], [hx + 0.3, roof + 0.45, hz + 0.3], "concrete")
    ry, px, pz, t = roof + 0.45, hx + 0.1, hz + 0.1, 0.25
    for s in (-1.0, 1.0):                                      # parapet: long sides run through
        parts.box([-px, ry - 0.05, min(s * pz, s * (pz - t))],
                  [px, ry + 0.9, max(s * pz, s * (pz - t))], "masonry")
        parts.box([min(s * px, s * (px - t)), ry - 0.05, -pz + t],
                  [max(s * px, s * (px - t)), ry + 0.9, pz - t], "masonry")
    if penthouse:
        parts.box([-hx / 3, ry - 0.05, -hz / 2.5], [hx / 3, ry + 3.0, hz / 2.5], "masonry")
    return parts.mesh()


def dome(radius: float = 10.0, meridians: int = 16, rings: int = 5, oculus: float = 75.0,
         member_width: float = 0.15, member_depth: float = 0.25, base: bool = True) -> Mesh:
    """The steel semi-sphere (seed Figure 3.8): `meridians` steel arcs from the springing line
    (y = 0) to a compression ring at latitude `oculus` degrees, and `rings` horizontal steel
    rings evenly up to it, all box members of member_width × member_depth, mitered at the nodes;
    with `base`, a concrete ring beam under the springing line replaces the lowest steel ring."""
    _check(radius=(radius, 1.0, False), meridians=(meridians, 3, True), rings=(rings, 1, True),
           member_width=(member_width, 1e-3, False), member_depth=(member_depth, 1e-3, False))
    if not 10.0 <= oculus <= 85.0:
        raise ValueError(f"oculus must be a latitude in [10, 85] degrees, got {oculus!r}")
    if max(member_width, member_depth) > radius * np.radians(oculus) / rings / 2:
        raise ValueError("members too thick for the ring spacing: lower member_width/depth or "
                         "rings")
    lat = np.radians(oculus) * np.arange(rings + 1) / rings
    phi = 2 * np.pi * np.arange(meridians) / meridians
    parts = _Parts()
    for f in phi:
        arc = radius * np.stack([np.cos(lat) * np.cos(f), np.sin(lat), np.cos(lat) * np.sin(f)], 1)
        parts.add(members(arc, (arc[1:] + arc[:-1]) / 2, member_width, member_depth), "steel")
    for la in lat[1 if base else 0:]:
        loop = radius * np.stack([np.cos(la) * np.cos(phi), np.full_like(phi, np.sin(la)),
                                  np.cos(la) * np.sin(phi)], 1)
        parts.add(members(loop, (loop + np.roll(loop, -1, axis=0)) / 2, member_width,
                          member_depth, closed=True), "steel")
    if base:
        phi2 = 2 * np.pi * np.arange(2 * meridians) / (2 * meridians)
        loop = np.stack([radius * np.cos(phi2), np.full_like(phi2, -0.2),
                         radius * np.sin(phi2)], 1)
        parts.add(members(loop, (0, 1, 0), 0.6, 0.7, closed=True), "concrete")
    return parts.mesh()


def frame(bays_x: int = 3, bays_z: int = 2, stories: int = 2, span_x: float = 6.0,
          span_z: float = 5.0, story_height: float = 3.5, slabs: bool = True,
          deck: bool = True, panels: bool = True, infill: bool = True) -> Mesh:
    """A structural frame (seed Figures 3.9-3.13): steel columns (0.3 × 0.3) on a grid of
    bays_x × bays_z bays on a concrete footing, steel beams at every level (0.45 deep along x,
    0.35 along z) with, if `slabs`, concrete floor slabs on them; if `deck`, a wood roof of
    joists and boards; if `panels`, aluminum cladding on the +z face of the top story; if
    `infill`, masonry walls between the ground-story columns of the -z, -x and +x faces."""
    _check(bays_x=(bays_x, 1, True), bays_z=(bays_z, 1, True), stories=(stories, 1, True),
           span_x=(span_x, 1.0, False), span_z=(span_z, 1.0, False),
           story_height=(story_height, 1.5, False))
    hx, hz = bays_x * span_x / 2, bays_z * span_z / 2
    xs, zs = -hx + span_x * np.arange(bays_x + 1), -hz + span_z * np.arange(bays_z + 1)
    top = stories * story_height
    parts = _Parts()
    parts.box([-hx - 0.5, -0.3, -hz - 0.5], [hx + 0.5, 0, hz + 0.5], "concrete")    # footing
    gx, gz = (a.reshape(-1) for a in np.meshgrid(xs, zs, indexing="ij"))
    col = np.stack([gx, np.zeros_like(gx), gz], 1)
    parts.add(boxes(col + [-0.15, -0.1, -0.15], col + [0.15, top - 0.02, 0.15]), "steel")
    for level in range(1, stories + 1):
        y = level * story_height
        bx = np.array([[x0 + 0.11, y - 0.45, z - 0.1, x1 - 0.11, y, z + 0.1]
                       for x0, x1 in pairwise(xs) for z in zs])
        bz = np.array([[x - 0.1, y - 0.35, z0 + 0.11, x + 0.1, y, z1 - 0.11]
                       for z0, z1 in pairwise(zs) for x in xs])
        beams = np.concatenate([bx, bz])
        parts.add(boxes(beams[:, :3], beams[:, 3:]), "steel")
        if level < stories and slabs:
            parts.box([-hx - 0.45, y - 0.05, -hz - 0.45], [hx + 0.45, y + 0.2, hz + 0.45],
                      "concrete")
    if deck:
        jx = np.arange(-hx - 0.3, hx + 0.3 + 1e-9, 0.6)
        parts.add(boxes(np.stack([jx - 0.03, np.full_like(jx, top), np.full_like(jx, -hz - 0.4)],
                                 1),
                        np.stack([jx + 0.03, np.full_like(jx, top + 0.25),
                                  np.full_like(jx, hz + 0.4)], 1)), "wood")           # joists
        n_board = int(np.floor((2 * hz + 0.8 + 0.01) / 0.15))
        bz0 = -hz - 0.4 + 0.15 * np.arange(n_board)
        parts.add(boxes(np.stack([np.full_like(bz0, -hx - 0.4), np.full_like(bz0, top + 0.25),
                                  bz0], 1),
                        np.stack([np.full_like(bz0, hx + 0.4), np.full_like(bz0, top + 0.28),
                                  bz0 + 0.14], 1)), "wood")                          # boards
    if panels:
        y0 = -0.15 if stories == 1 else (top - story_height + (0.1 if slabs else 0.0))
        lo = np.stack([xs[:-1] + 0.02, np.full(bays_x, y0), np.full(bays_x, hz + 0.12)], 1)
        hi = np.stack([xs[1:] - 0.02, np.full(bays_x, top - 0.05), np.full(bays_x, hz + 0.18)], 1)
        parts.add(boxes(lo, hi), "aluminum")
    if infill:
        y1 = story_height - 0.05
        walls = [[x0 + 0.13, -0.05, -hz - 0.12, x1 - 0.13, y1, -hz + 0.12]
                 for x0, x1 in pairwise(xs)]
        walls += [[s * hx - 0.12, -0.05, z0 + 0.13, s * hx + 0.12, y1, z1 - 0.13]
                  for s in (-1, 1) for z0, z1 in pairwise(zs)]
        walls = np.array(walls)
        parts.add(boxes(walls[:, :3], walls[:, 3:]), "masonry")
    return parts.mesh()


SHAPES: dict[str, Callable[..., Mesh]] = {
    "building": building, "dome": dome, "frame": frame, "box": box, "sphere": sphere,
    "cylinder": cylinder}


def make_shape(name: str, **params) -> Mesh:
    """The built-in shape `name` (a key of SHAPES) with keyword `params` (its defaults else)."""
    if name not in SHAPES:
        raise ValueError(f"unknown shape {name!r}; built-in shapes: {', '.join(sorted(SHAPES))}")
    allowed = inspect.signature(SHAPES[name]).parameters
    bad = sorted(set(params) - set(allowed))
    if bad:
        raise ValueError(f"shape {name!r} has no parameter(s) {', '.join(bad)}; its parameters: "
                         f"{', '.join(f'{p}={v.default!r}' for p, v in allowed.items())}")
    return SHAPES[name](**params)
