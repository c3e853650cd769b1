"""Vertex normals, building meshes from polygons, and OBJ files (model/mesh.py)."""

from __future__ import annotations

import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from model.mesh import MeshError, build_mesh, face_normals, load_obj, vertex_normals

CUBE_V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                   [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
CUBE_F = [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [2, 3, 7, 6], [1, 2, 6, 5], [0, 4, 7, 3]]
CUBE_N = [(0, 0, -1), (0, 0, 1), (0, -1, 0), (0, 1, 0), (1, 0, 0), (-1, 0, 0)]


def uv_sphere(n_phi: int = 24, n_theta: int = 12):
    """An independent UV sphere (V, 3) with quads and pole triangles, CCW outward."""
    th = np.pi * np.arange(1, n_theta) / n_theta
    ph = 2 * np.pi * np.arange(n_phi) / n_phi
    ring = np.stack(np.broadcast_arrays(np.sin(th)[:, None] * np.cos(ph), np.cos(th)[:, None],
                                        np.sin(th)[:, None] * np.sin(ph)), -1).reshape(-1, 3)
    v = np.concatenate([[[0, 1, 0]], ring, [[0, -1, 0]]])

    def at(r, c):
        return 1 + r * n_phi + c % n_phi

    f = [[0, at(0, i + 1), at(0, i)] for i in range(n_phi)]
    f += [[at(r, i), at(r, i + 1), at(r + 1, i + 1), at(r + 1, i)]
          for r in range(n_theta - 2) for i in range(n_phi)]
    f += [[len(v) - 1, at(n_theta - 2, i), at(n_theta - 2, i + 1)] for i in range(n_phi)]
    return v, f


def write(tmp_path, text: str, name: str = "m.obj"):
    p = tmp_path / name
    p.write_text(text)
    return p


# ------------------------------------------------------------------------------ normals

def test_cube_normals_are_the_face_normals_with_a_30_degree_crease():
    normals = vertex_normals(CUBE_V, CUBE_F, 30.0)
    for corner_normals, expected in zip(normals, CUBE_N):
        assert np.allclose(corner_normals, expected)
    m = build_mesh(CUBE_V, CUBE_F, ["steel"] * 6)
    assert len(m.positions) == 24 and len(m.triangles) == 12


def test_cube_normals_average_without_a_crease():
    normals = vertex_normals(CUBE_V, CUBE_F, 180.0)
    for f, corner_normals in zip(CUBE_F, normals):
        assert np.allclose(corner_normals, (CUBE_V[f] - 0.5) / np.linalg.norm(CUBE_V[f] - 0.5,
                                                                                axis=1)[:, None])
    assert len(build_mesh(CUBE_V, CUBE_F, ["steel"] * 6, crease_angle_deg=180.0).positions) == 8


def test_sphere_normals_are_close_to_radial_and_shared():
    v, f = uv_sphere()
    normals = vertex_normals(v, f)
    for face, corner_normals in zip(f, normals):
        assert np.all(np.sum(v[face] * corner_normals, axis=1) > 0.995)
    m = build_mesh(v, f, ["steel"] * len(f))
    assert len(m.positions) == len(v)                      # smooth: one vertex per position


def test_unweighted_average_of_unit_face_normals():
    # a big and a small face meeting at 20 degrees: the average ignores their areas
    a = np.radians(20)
    v = np.array([[0, 0, 0], [0, 0, -1], [-100, 0, -1], [-100, 0, 0],
                  [np.cos(a), np.sin(a), 0], [np.cos(a), np.sin(a), -1]], float)
    faces = [[0, 1, 2, 3], [0, 4, 5, 1]]
    n = vertex_normals(v, faces)[0][0]
    assert np.allclose(n, [-np.sin(a / 2), np.cos(a / 2), 0])     # not area-weighted


def test_newell_normal_of_a_non_convex_polygon():
    v = np.array([[0, 0, 0], [2, 0, 0], [2, 2, 0], [1, 0.5, 0], [0, 2, 0]], float)
    assert np.allclose(face_normals(v, np.arange(5), np.array([0, 5])), [[0, 0, 1]])


def test_degenerate_faces_give_no_nan():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0], [5, 5, 5]], float)
    faces = [[0, 1, 2], [0, 1, 3], [4, 4, 4], [1, 3, 0, 3]]        # ok, collinear, point, sliver
    normals = vertex_normals(v, faces)
    assert all(np.all(np.isfinite(n)) for n in normals)
    assert np.allclose(normals[0], [0, 0, 1])
    assert np.allclose(normals[1][:2], [0, 0, 1]) and np.allclose(normals[1][2], 0)  # 3: only
    assert np.allclose(normals[2], 0)                                                 # degenerate
    m = build_mesh(v, faces, ["m"] * 4)
    assert np.all(np.isfinite(m.normals)) and len(m.triangles) == 1 + 1 + 1 + 2
    assert np.all(np.isfinite(face_normals(np.zeros((3, 3)), np.arange(3), np.array([0, 3]))))


def reference_normals(v, faces, crease):
    """The definition, one corner at a time (unit Newell normals, each face once per vertex)."""
    v = np.asarray(v, float)
    fn = face_normals(v, np.concatenate(faces), np.cumsum([0] + [len(f) for f in faces]))
    cos = np.cos(np.radians(crease)) - 1e-9
    out = []
    for f, face in enumerate(faces):
        rows = []
        for i in face:
            around = [g for g in range(len(faces)) if i in faces[g] and np.any(fn[g] != 0)]
            own = np.any(fn[f] != 0)
            n = sum((fn[g] for g in around if not own or fn[f] @ fn[g] >= cos), np.zeros(3))
            rows.append(n / np.linalg.norm(n) if np.linalg.norm(n) > 1e-12 else n)
        out.append(np.array(rows))
    return out


@settings(max_examples=80, deadline=None)
@given(st.integers(4, 9).flatmap(lambda nv: st.tuples(
    st.lists(st.tuples(*[st.integers(-3, 3)] * 3), min_size=nv, max_size=nv),
    st.lists(st.lists(st.integers(0, nv - 1), min_size=3, max_size=5), min_size=1, max_size=10),
    st.sampled_from([0.0, 10.0, 30.0, 45.0, 89.0, 120.0, 180.0]))))
def test_normals_match_the_definition(data):
    v, faces, crease = data
    v = np.array(v, float) + 0.01 * np.arange(len(v))[:, None] ** 1.5    # off the lattice
    for got, want in zip(vertex_normals(v, faces, crease), reference_normals(v, faces, crease)):
        assert np.allclose(got, want, atol=1e-9)


def test_many_distinct_normals_at_one_vertex():
    k = 3000                                             # a cone: 3000 normals at its apex
    a = 2 * np.pi * np.arange(k) / k
    v = np.concatenate([[[0, 0, 1]], np.stack([np.cos(a), np.sin(a), 0 * a], 1)])
    faces = np.stack([np.zeros(k, int), 1 + np.arange(k), 1 + (np.arange(k) + 1) % k], 1)
    fn = face_normals(v, faces.ravel(), 3 * np.arange(k + 1))
    for crease in (30.0, 180.0):
        apex = np.array([n[0] for n in vertex_normals(v, faces, crease)])
        want = (fn @ fn.T >= np.cos(np.radians(crease)) - 1e-9) @ fn
        assert np.allclose(apex, want / np.linalg.norm(want, axis=1, keepdims=True))
    assert np.allclose(apex, [0, 0, 1])


def test_crease_angle_is_validated():
    with pytest.raises(ValueError, match="crease"):
        vertex_normals(CUBE_V, CUBE_F, -1.0)


def test_normals_are_vectorized_for_large_meshes():
    n = 160                                                         # 51 200 triangles
    x, y = np.meshgrid(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1), indexing="ij")
    v = np.stack([x.ravel(), y.ravel(), 0.1 * np.sin(6 * x.ravel()) * np.cos(5 * y.ravel())], 1)
    i = (np.arange(n)[:, None] * (n + 1) + np.arange(n)[None]).ravel()
    tris = np.concatenate([np.stack([i, i + n + 1, i + n + 2], 1), np.stack([i, i + n + 2, i + 1],
                                                                           1)])
    fan = np.stack([np.zeros(20000, int), np.arange(1, 20001), np.arange(2, 20002)], 1)
    t = np.linspace(0, 2 * np.pi, 20001)
    disc = np.concatenate([[[0, 0, 0]], np.stack([np.cos(t), np.sin(t), 0 * t], 1)])
    start = time.perf_counter()
    m = build_mesh(v, tris, ["m"] * len(tris))
    d = build_mesh(disc, fan, ["m"] * len(fan))                     # one vertex in 20 000 faces
    assert time.perf_counter() - start < 20.0
    assert len(m.triangles) == 2 * n * n and np.all(m.normals[:, 2] > 0.4)
    assert np.allclose(d.normals, [0, 0, 1])


# ------------------------------------------------------------------------------ build_mesh

def test_fan_order_provoking_and_face_index():
    v = np.array([[np.cos(a), np.sin(a), 0] for a in np.linspace(0, 2 * np.pi, 6)[:-1]])
    v = np.concatenate([v, [[0, 0, 1]]])
    m = build_mesh(v, [[0, 1, 2, 3, 4], [0, 1, 5]], ["a", "b"])
    tri_pos = m.positions[m.triangles]
    assert np.allclose(tri_pos[:3], v[[[0, 1, 2], [0, 2, 3], [0, 3, 4]]])
    assert np.allclose(tri_pos[3], v[[0, 1, 5]])
    assert m.provoking.tolist() == [0, 0, 0, 2] and m.face.tolist() == [0, 0, 0, 1]
    assert m.material_names == ("a", "b") and m.triangle_material.tolist() == [0, 0, 0, 1]
    assert m.triangles.dtype == np.int32 and m.provoking.dtype == np.int8


def test_vertices_split_by_material_and_normal():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    m = build_mesh(v, [[0, 1, 2], [1, 3, 2]], ["wood", "steel"])    # coplanar: same normals
    assert len(m.positions) == 6 and m.material_names == ("wood", "steel")
    n = [np.tile([0, 0, 1.0], (3, 1)), np.tile([0, 0, 1.0], (3, 1))]
    assert len(build_mesh(v, [[0, 1, 2], [1, 3, 2]], ["w", "w"], normals=n).positions) == 4
    n[1] = np.tile([0, 0.6, 0.8], (3, 1))                          # given normals kept as is
    m = build_mesh(v, [[0, 1, 2], [1, 3, 2]], ["w", "w"], normals=n)
    assert len(m.positions) == 6 and np.allclose(m.normals[m.triangles[1]], [0, 0.6, 0.8])


def test_build_mesh_errors():
    with pytest.raises(MeshError, match="face 1 has 2 vertices"):
        build_mesh(CUBE_V, [[0, 1, 2], [0, 1]], ["m", "m"])
    with pytest.raises(MeshError, match="face 0 has vertex index 8"):
        build_mesh(CUBE_V, [[0, 1, 8]], ["m"])
    with pytest.raises(MeshError, match="material names"):
        build_mesh(CUBE_V, [[0, 1, 2]], [])
    with pytest.raises(MeshError, match="not finite"):
        build_mesh([[0, 0, np.nan], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], ["m"])
    with pytest.raises(MeshError, match="one .3,. per corner"):
        build_mesh(CUBE_V, [[0, 1, 2]], ["m"], normals=[np.zeros((2, 3))])


@settings(max_examples=60, deadline=None)
@given(st.integers(4, 12).flatmap(lambda nv: st.tuples(
    st.lists(st.tuples(*[st.floats(-10, 10, allow_subnormal=False)] * 3), min_size=nv,
             max_size=nv),
    st.lists(st.lists(st.integers(0, nv - 1), min_size=3, max_size=7), min_size=1, max_size=8),
    st.floats(0, 180))))
def test_polygon_soups(data):
    v, faces, crease = data
    m = build_mesh(np.array(v), faces, [f"m{len(f) % 2}" for f in faces], crease_angle_deg=crease)
    assert len(m.triangles) == sum(len(f) - 2 for f in faces)
    assert np.all(np.isfinite(m.normals))
    length = np.linalg.norm(m.normals, axis=1)
    assert np.all((np.abs(length - 1) < 1e-9) | (length == 0))
    expect = np.concatenate([np.array(v)[[[f[0], f[i], f[i + 1]] for i in range(1, len(f) - 1)]]
                             for f in faces])
    assert np.array_equal(m.positions[m.triangles], expect)        # fans, in order
    assert m.face.tolist() == [k for k, f in enumerate(faces) for _ in range(len(f) - 2)]


# ------------------------------------------------------------------------------ OBJ files

OBJ = """# all face forms
mtllib scene.mtl
o thing
g part
s 1
v 0 0 0
v 1 0 0 1.0
v 1 1 0
v 0 1 0
v 0 0 1
vt 0 0
vt 1 0
vt 1 1
vn 0 0 1
vn 0 0 -1

f 1 2 3
usemtl wood
f 1/1 2/2 3/3 4/1
f 1//1 2//1 3//1
usemtl  steel beam
f 1/1/2 3/3/2 2/2/2
f -5 -4 -1
f 5/1/1 1//2 2
"""


def test_obj_all_face_forms(tmp_path):
    m = load_obj(write(tmp_path, OBJ), "concrete")
    assert m.material_names == ("concrete", "wood", "steel beam")
    assert m.face.tolist() == [0, 1, 1, 2, 3, 4, 5]
    assert m.provoking.tolist() == [2, 0, 0, 2, 2, 2, 2]
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1]], float)
    expect = v[[[0, 1, 2], [0, 1, 2], [0, 2, 3], [0, 1, 2], [0, 2, 1], [0, 1, 4], [4, 0, 1]]]
    assert np.array_equal(m.positions[m.triangles], expect)
    tn = m.normals[m.triangles]
    assert np.allclose(tn[3], [0, 0, 1]) and np.allclose(tn[4], [0, 0, -1])     # from vn
    assert np.allclose(tn[0], [0, 0, 1]) and np.allclose(tn[1:3], [0, 0, 1])   # computed
    assert np.allclose(tn[5:], [0, -1, 0])           # mixed vn: computed; y=0 faces
    assert m.triangle_material.tolist() == [0, 1, 1, 1, 2, 2, 2]


def test_obj_without_normals_matches_build_mesh(tmp_path):
    v, f = uv_sphere(12, 6)
    text = "".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in v.tolist())
    text += "".join("f " + " ".join(str(i + 1) for i in face) + "\n" for face in f)
    a = load_obj(write(tmp_path, text), "steel", crease_angle_deg=40.0)
    b = build_mesh(v, f, ["steel"] * len(f), crease_angle_deg=40.0)
    for field in ("positions", "normals", "material", "triangles", "provoking", "face"):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field


def test_obj_line_continuation_and_comments(tmp_path):
    m = load_obj(write(tmp_path, "v 0 0 0 # origin\nv 1 0 0\nv 0 1 0\nf 1 \\\n 2 3\n"), "m")
    assert len(m.triangles) == 1


@pytest.mark.parametrize("text, line, what", [
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", 4, "vertex index 4 is out of range"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n", 4, "relative vertex index -4"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", 4, "index 0"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//2 3//1\n", 5, "normal index 2"),
    ("v 0 0 0\nv 1 zero 0\n", 2, "'zero' is not a number"),
    ("v 0 0 0\nv 1 0 inf\n", 2, "not finite"),
    ("v 0 0 0\nvn nan 0 1\n", 2, "not finite"),
    ("v 0 0\n", 1, "expected 3 or 4 or 6 or 7 numbers"),
    ("v 0 0 0\nv 1 0 0\n\nf 1 2\n", 4, "at least 3 vertices"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", 4, "'x' is not an integer"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/a 2 3\n", 4, "texture index 'a'"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/2/3/4 2 3\n", 4, "bad face corner"),
    ("v 0 0 0\nusemtl\n", 2, "usemtl needs a material name"),
])
def test_obj_errors_name_file_and_line(tmp_path, text, line, what):
    p = write(tmp_path, text)
    with pytest.raises(MeshError) as e:
        load_obj(p, "m")
    assert f"{p}:{line}:" in str(e.value) and what in str(e.value)


def test_obj_file_errors(tmp_path):
    missing = tmp_path / "nowhere.obj"
    with pytest.raises(MeshError, match="no such OBJ file") as e:
        load_obj(missing, "m")
    assert str(missing) in str(e.value)
    p = write(tmp_path, "# nothing\nv 0 0 0\nv 1 0 0\nv 0 1 0\no empty\n")
    with pytest.raises(MeshError, match="no faces") as e:
        load_obj(p, "m")
    assert str(p) in str(e.value)
    q = tmp_path / "bin.obj"
    q.write_bytes(b"v 0 0 0\n\xff\xfe\n")
    with pytest.raises(MeshError, match=f"{q}:2: not UTF-8"):
        load_obj(q, "m")
