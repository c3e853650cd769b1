"""The procedural thesis structures: valid arrays, closed outward solids, no z-fighting."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from model.mesh import Mesh
from model.shapes import HEX_FACES, SHAPES, boxes, make_shape, members

FIVE = {"masonry", "concrete", "aluminum", "wood", "steel"}

VARIANTS = [("building", {}), ("building", dict(bays_long=5, bays_short=3, stories=2,
                                                penthouse=False)),
            ("dome", {}), ("dome", dict(meridians=7, rings=3, oculus=60.0, base=False)),
            ("frame", {}), ("frame", dict(bays_x=1, bays_z=1, stories=1)),
            ("frame", dict(stories=3, slabs=False, deck=False)),
            ("box", {}), ("box", dict(size=2.5, material="wood")),
            ("sphere", {}), ("sphere", dict(segments=3, rings=2))]
HEXAHEDRA = ("building", "dome", "frame", "box")          # shapes made of closed hexahedra


@pytest.fixture(scope="module")
def meshes() -> dict[tuple, Mesh]:
    return {(n, tuple(sorted(p.items()))): make_shape(n, **p) for n, p in VARIANTS}


def _all(meshes):
    return [(key[0], m) for key, m in meshes.items()]


def signed_volumes(positions: np.ndarray, triangles: np.ndarray, group: np.ndarray) -> np.ndarray:
    """(G,) signed volume Σ p0 · (p1 × p2) / 6 of the triangles of each group."""
    p = positions[triangles]
    v = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])) / 6
    return np.bincount(group, v)


def edges_balanced(triangles_welded: np.ndarray) -> bool:
    """True if every directed edge a->b occurs as often as b->a (closed, consistently oriented)."""
    t = triangles_welded.astype(np.int64)
    a = t.reshape(-1)
    b = np.roll(t, -1, axis=1).reshape(-1)
    n = int(t.max()) + 1
    return np.array_equal(np.sort(a * n + b), np.sort(b * n + a))


def weld(mesh: Mesh) -> np.ndarray:
    """(T, 3) triangles over positions merged to 1e-7 m (normals and materials ignored)."""
    _, pid = np.unique(np.round(mesh.positions, 7), axis=0, return_inverse=True)
    return pid.reshape(-1)[mesh.triangles]


def coplanar_overlaps(mesh: Mesh, tol: float = 1e-6) -> np.ndarray:
    """(K, 2) pairs of triangles of different faces that face the same way in the same plane and
    overlap with positive area: pixels where the depth test would z-fight."""
    p = mesh.positions[mesh.triangles]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    area2 = np.linalg.norm(n, axis=1)
    live = np.flatnonzero(area2 > 1e-12)
    n = n[live] / area2[live, None]
    d = np.sum(n * p[live, 0], axis=1)
    order = np.argsort(d)
    hi = np.searchsorted(d[order], d[order] + tol, "right")
    count = hi - np.arange(len(order)) - 1
    i = np.repeat(np.arange(len(order)), count)
    j = i + 1 + np.arange(len(i)) - np.repeat(np.cumsum(count) - count, count)
    i, j = order[i], order[j]
    same = (np.sum(n[i] * n[j], axis=1) > 1 - 1e-9) & \
        (mesh.face[live[i]] != mesh.face[live[j]])
    i, j = i[same], j[same]
    # separating axes in the common plane: the in-plane perpendiculars of all six edges
    e = np.concatenate([np.roll(p[live[i]], -1, 1) - p[live[i]],
                        np.roll(p[live[j]], -1, 1) - p[live[j]]], axis=1)        # (K, 6, 3)
    axes = np.cross(n[i][:, None], e)
    axes /= np.linalg.norm(axes, axis=2, keepdims=True)
    pa = np.einsum("kvc,kac->kva", p[live[i]], axes)                            # (K, 3, 6)
    pb = np.einsum("kvc,kac->kva", p[live[j]], axes)
    gap = np.minimum(pa.max(1), pb.max(1)) - np.maximum(pa.min(1), pb.min(1))
    hit = np.all(gap > tol, axis=1)
    return np.stack([live[i[hit]], live[j[hit]]], 1)


def test_every_shape_is_valid(meshes):
    for name, m in _all(meshes):
        v, t = len(m.positions), len(m.triangles)
        assert m.positions.shape == m.normals.shape == (v, 3) and t > 0, name
        assert np.all(np.isfinite(m.positions)) and np.all(np.isfinite(m.normals)), name
        length = np.linalg.norm(m.normals, axis=1)
        assert np.all((np.abs(length - 1) < 1e-9) | (length == 0)), name
        assert m.triangles.dtype == np.int32 and m.triangles.min() >= 0
        assert m.triangles.max() < v, name
        assert set(np.unique(m.provoking)) <= {0, 2} and np.all(np.diff(m.face) >= 0), name
        assert set(m.material_names) <= FIVE | {"wood"}, name
        assert np.array_equal(m.material[m.triangles[:, 1]], m.triangle_material)
        # the normals agree with their triangle's winding: fronts are counter-clockwise
        p = m.positions[m.triangles]
        fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        assert np.all(np.einsum("tc,tvc->tv", fn, m.normals[m.triangles]) > 0), name


def test_closed_and_outward(meshes):
    for name, m in _all(meshes):
        assert edges_balanced(weld(m)), name
        if name in HEXAHEDRA:                    # faces 6k..6k+5 are hexahedron k
            vol = signed_volumes(m.positions, m.triangles, m.face // 6)
            assert len(vol) == (m.face.max() + 1) // 6 and np.all(vol > 0), name
            for k in range(0, 6 * len(vol), 6 * max(1, len(vol) // 50)):     # sampled parts
                assert edges_balanced(weld(m)[(m.face >= k) & (m.face < k + 6)]), (name, k)
        else:
            assert signed_volumes(m.positions, m.triangles, 0 * m.face)[0] > 0, name


def test_no_z_fighting(meshes):
    for name, m in _all(meshes):
        pairs = coplanar_overlaps(m)
        assert len(pairs) == 0, (name, m.positions[m.triangles[pairs[:3].reshape(-1)]])


@settings(max_examples=30, deadline=None)
@given(st.one_of(
    st.fixed_dictionaries(dict(
        bays_long=st.integers(1, 6), bays_short=st.integers(1, 4), stories=st.integers(1, 3),
        bay=st.floats(1.0, 4.0), story_height=st.floats(2.0, 5.0),
        base_height=st.floats(0.2, 2.0), penthouse=st.booleans())).map(lambda p: ("building", p)),
    st.fixed_dictionaries(dict(
        radius=st.floats(5.0, 20.0), meridians=st.integers(3, 24), rings=st.integers(1, 5),
        oculus=st.floats(30.0, 85.0), base=st.booleans())).map(lambda p: ("dome", p)),
    st.fixed_dictionaries(dict(
        bays_x=st.integers(1, 4), bays_z=st.integers(1, 3), stories=st.integers(1, 3),
        span_x=st.floats(1.0, 8.0), span_z=st.floats(1.0, 8.0),
        story_height=st.floats(1.5, 5.0), slabs=st.booleans(), deck=st.booleans(),
        panels=st.booleans(), infill=st.booleans())).map(lambda p: ("frame", p))))
def test_shape_parameters_keep_solids_closed_outward_and_without_z_fighting(case):
    name, params = case
    m = make_shape(name, **params)
    assert np.all(np.isfinite(m.positions)) and m.triangles.max() < len(m.positions)
    assert edges_balanced(weld(m))
    assert np.all(signed_volumes(m.positions, m.triangles, m.face // 6) > 0)
    assert len(coplanar_overlaps(m)) == 0


def test_the_overlap_detector_sees_z_fighting():
    from model.shapes import _Parts
    parts = _Parts()
    parts.box([0, 0, 0], [1, 1, 1], "steel")
    parts.box([0.5, 0.2, 0.2], [2, 1, 0.8], "concrete")        # top faces share y = 1
    parts.box([3, 0, 0], [4, 1, 1], "steel")
    parts.box([4, 0, 0], [5, 1, 1], "steel")                    # abutting: opposite faces only
    pairs = coplanar_overlaps(parts.mesh())
    assert len(pairs) and np.all(pairs < 24)


def test_triangle_counts_and_extents(meshes):
    counts = {n: len(make_shape(n).triangles) for n in ("building", "dome", "frame")}
    assert all(1000 <= c <= 20000 for c in counts.values()), counts
    b = make_shape("building")
    lo, hi = b.positions.min(0), b.positions.max(0)
    assert np.allclose(lo[[0, 2]], -hi[[0, 2]]) and lo[1] == 0 and 10 < hi[1] < 30
    d = make_shape("dome", base=False)
    r = np.linalg.norm(d.positions, axis=1)
    assert 9.8 < r.min() and r.max() < 10.2 and d.positions[:, 1].min() > -0.2
    assert np.allclose(make_shape("box").positions.max(0), 0.5)


def test_materials(meshes):
    assert set(make_shape("frame").material_names) == FIVE
    assert set(make_shape("building").material_names) == {"masonry", "concrete", "aluminum"}
    assert make_shape("dome").material_names == ("steel", "concrete")
    assert make_shape("dome", base=False).material_names == ("steel",)
    bare = make_shape("frame", slabs=False, deck=False, panels=False, infill=False)
    assert set(bare.material_names) == {"steel", "concrete"}          # members and footing
    assert make_shape("box", material="wood").material_names == ("wood",)


def test_box_and_sphere_normals():
    b = make_shape("box")
    assert len(b.triangles) == 12 and len(b.positions) == 24
    assert np.all(np.sort(np.abs(b.normals), axis=1) == [0, 0, 1])
    s = make_shape("sphere", radius=2.0)
    unit = s.positions / 2.0
    assert np.allclose(np.linalg.norm(unit, axis=1), 1)
    assert np.min(np.sum(unit * s.normals, axis=1)) > 0.995
    assert len(s.positions) == 32 * 15 + 2                             # smooth: shared vertices
    assert len(s.triangles) == 2 * 32 * 15


def _rotation(a: float, b: float, c: float) -> np.ndarray:
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    return (np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]]) @
            np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]]) @
            np.array([[1, 0, 0], [0, cc, -sc], [0, sc, cc]]))


def _check_hexahedra(c: np.ndarray) -> None:
    """Outward (positive volume) hexahedra with planar faces."""
    faces = HEX_FACES[None] + 8 * np.arange(len(c))[:, None, None]
    tris = np.concatenate([faces[..., [0, 1, 2]], faces[..., [0, 2, 3]]], 1)   # (S, 12, 3)
    vol = signed_volumes(c.reshape(-1, 3), tris.reshape(-1, 3), np.repeat(np.arange(len(c)), 12))
    assert np.all(vol > 0)
    q = c.reshape(-1, 3)[faces]
    n = np.cross(q[..., 1, :] - q[..., 0, :], q[..., 2, :] - q[..., 0, :])
    assert np.allclose(np.einsum("sfc,sfc->sf", n, q[..., 3, :] - q[..., 0, :]), 0, atol=1e-9)


angles = st.floats(-np.pi, np.pi)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(st.floats(1, 5), st.floats(-1, 1)), min_size=1, max_size=6),
       st.tuples(angles, angles, angles), st.floats(0.01, 0.5), st.floats(0.01, 0.5))
def test_members_along_a_planar_polyline(steps, rotation, width, depth):
    heading = np.cumsum([turn for _, turn in steps])
    step = np.array([[ln * np.cos(h), ln * np.sin(h), 0] for (ln, _), h in zip(steps, heading)])
    r = _rotation(*rotation)
    points = np.concatenate([[[0, 0, 0]], np.cumsum(step, axis=0)]) @ r.T + [1, 2, 3]
    left = np.stack([-np.sin(heading), np.cos(heading), 0 * heading], 1) @ r.T
    c = members(points, left, width, depth)
    assert c.shape == (len(steps), 8, 3)
    _check_hexahedra(c)
    assert np.allclose(c[1:, :4], c[:-1, 4:], atol=1e-9)     # mitered: end = next start
    assert np.allclose(c[0, :4].mean(0), points[0]) and np.allclose(c[-1, 4:].mean(0), points[-1])


@settings(max_examples=30, deadline=None)
@given(st.integers(3, 40), st.floats(1, 20), st.tuples(angles, angles, angles),
       st.floats(0.01, 0.5), st.floats(0.01, 0.5))
def test_members_around_a_closed_ring(n, radius, rotation, width, depth):
    t = 2 * np.pi * np.arange(n) / n
    loop = radius * np.stack([np.cos(t), np.sin(t), 0 * t], 1) @ _rotation(*rotation).T
    c = members(loop, (loop + np.roll(loop, -1, axis=0)) / 2, width, depth, closed=True)
    _check_hexahedra(c)
    assert np.allclose(np.roll(c, -1, axis=0)[:, :4], c[:, 4:], atol=1e-9)


def test_boxes_layout():
    c = boxes([0, 0, 0], [1, 2, 3])
    assert c.shape == (1, 8, 3) and np.array_equal(c[0, 7], [1, 2, 3])
    assert np.array_equal(c[0, 1], [1, 0, 0]) and np.array_equal(c[0, 2], [0, 2, 0])


def test_registry_and_errors():
    assert set(SHAPES) >= {"building", "dome", "frame", "box", "sphere"}
    with pytest.raises(ValueError, match="building.*dome.*frame"):
        make_shape("cathedral")
    with pytest.raises(ValueError, match="no parameter.*floors.*stories"):
        make_shape("building", floors=3)
    for name, bad in [("dome", dict(meridians=2)), ("sphere", dict(segments=4.5)),
                      ("frame", dict(span_x=-1.0)), ("box", dict(size=0.0)),
                      ("dome", dict(oculus=90.0)), ("building", dict(stories=True))]:
        with pytest.raises(ValueError):
            make_shape(name, **bad)
