"""Subdivision (model.subdivide, the [[objects]] keys `subdivide` and `max_edge`): more
vertices to light, the same surface."""

import numpy as np
import pytest

from examples.scenes import doc, scene
from model import MeshError, SceneError, prepare, render, subdivide
from model.shapes import box, cylinder, sphere
from model.subdivide import count_for


def _edges(mesh):
    """How many triangles use each undirected edge, vertices told apart by position (a vertex
    is stored once per normal and material)."""
    _, at = np.unique(np.round(mesh.positions, 9), axis=0, return_inverse=True)
    ids = at.reshape(-1)[mesh.triangles]
    e = np.sort(np.concatenate([ids[:, [0, 1]], ids[:, [1, 2]], ids[:, [2, 0]]]), axis=1)
    return np.unique(e, axis=0, return_counts=True)[1]


@pytest.mark.parametrize("mesh", [box(), sphere(segments=12, rings=6), cylinder(segments=10)],
                         ids=["box", "sphere", "cylinder"])
@pytest.mark.parametrize("k", [2, 3])
def test_subdivision_keeps_the_surface_and_its_closure(mesh, k):
    fine = subdivide(mesh, k)
    assert len(fine.triangles) == k * k * len(mesh.triangles)
    area = lambda m: np.linalg.norm(np.cross(*(m.positions[m.triangles[:, i]] - m.positions[m.triangles[:, 0]]
                                             for i in (1, 2))), axis=1).sum() / 2
    assert area(fine) == pytest.approx(area(mesh), rel=1e-12)
    # closed before, closed after: every edge (by position) shared by exactly two triangles,
    # so no T-junction leaves a crack
    assert set(_edges(mesh)) == {2} and set(_edges(fine)) == {2}
    # orientation kept: outward normals of the corners agree with the triangles' winding
    p = fine.positions[fine.triangles]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    assert np.all(np.sum(n * fine.normals[fine.triangles].mean(1), axis=1) > 0)


def test_a_subdivided_scene_covers_the_same_pixels_and_lights_more_vertices():
    d = doc("highlight")
    d["objects"][0]["params"] = {"radius": 1.0, "segments": 12, "rings": 6}
    coarse = scene(d, width=48, height=48)
    d["objects"][0]["subdivide"] = 4
    fine = scene(d, width=48, height=48)
    a, b = prepare(coarse), prepare(fine)
    np.testing.assert_array_equal(a.frags.coverage(), b.frags.coverage())
    assert len(b.eye_positions) > 4 * len(a.eye_positions)     # k² = 16 per triangle
    # more lighting samples: the highlight shows in the subdivided image, not the coarse
    assert np.asarray(render(fine)).max() > np.asarray(render(coarse)).max() + 0.02


def test_max_edge_picks_the_count_and_bad_values_are_refused():
    m = box(size=2.0)
    assert count_for(m, 10.0) == 1 and count_for(m, 0.5) == int(np.ceil(2 * np.sqrt(2) / 0.5))
    d = doc("highlight")
    d["objects"][0]["max_edge"] = 0.05
    assert len(scene(d, width=16, height=16).mesh.triangles) > len(scene(doc("highlight")).mesh.triangles)
    for key, value, words in (("subdivide", 0, "[1, 64]"), ("subdivide", 65, "[1, 64]"),
                              ("max_edge", -1.0, "max_edge"), ("subdivide", 64, "triangles")):
        bad = doc("highlight")
        bad["objects"][0][key] = value
        with pytest.raises(SceneError, match=r"objects\[0\]") as e:
            scene(bad)
        assert words in str(e.value), str(e.value)
    both = doc("highlight")
    both["objects"][0].update(subdivide=2, max_edge=1.0)
    with pytest.raises(SceneError, match="give one of them"):
        scene(both)
    assert issubclass(SceneError, ValueError) and issubclass(MeshError, ValueError)
