"""The built-in cylinder: counts, a closed outward solid, smooth side and flat caps."""

from __future__ import annotations

import numpy as np
import pytest

from model.shapes import SHAPES, cylinder, make_shape


def _welded(mesh) -> np.ndarray:
    """(T, 3) triangles over positions merged to 1e-9 (side and cap vertices share corners)."""
    _, pid = np.unique(np.round(mesh.positions, 9), axis=0, return_inverse=True)
    return pid.reshape(-1)[mesh.triangles]


@pytest.mark.parametrize("segments", [3, 7, 24])
def test_counts_closed_and_volume(segments):
    r, h = 0.4, 1.3
    m = cylinder(radius=r, height=h, segments=segments, material="wood")
    assert len(m.triangles) == 2 * segments + 2 * (segments - 2)
    assert m.material_names == ("wood",)
    t = _welded(m).astype(np.int64)
    a, b = t.reshape(-1), np.roll(t, -1, axis=1).reshape(-1)
    n = int(t.max()) + 1                      # every directed edge has its reverse: closed
    assert np.array_equal(np.sort(a * n + b), np.sort(b * n + a))
    p = m.positions[m.triangles]
    volume = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6
    assert volume == pytest.approx(segments / 2 * r * r * np.sin(2 * np.pi / segments) * h)


def test_normals_outward_side_smooth_caps_flat():
    r, h, s = 0.5, 1.0, 24
    m = cylinder(radius=r, height=h, segments=s)
    p = m.positions[m.triangles]
    face_n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    face_n /= np.linalg.norm(face_n, axis=1, keepdims=True)
    cap = np.abs(face_n[:, 1]) > 1 - 1e-12
    assert cap.sum() == 2 * (s - 2)
    # caps: in the planes y = ±h/2, facing away from the center, every corner normal ±y
    assert np.allclose(np.abs(p[cap][..., 1]), h / 2)
    assert np.all(face_n[cap, 1] * p[cap][:, 0, 1] > 0)
    cap_n = m.normals[m.triangles[cap]]
    assert np.allclose(cap_n, np.sign(p[cap][..., 1:2]) * np.array([0.0, 1.0, 0.0]))
    # side: facing away from the axis; corner normals radial, unit, horizontal (smooth)
    centroid = p[~cap].mean(axis=1) * [1, 0, 1]
    assert np.all(np.sum(face_n[~cap] * centroid, axis=1) > 0)
    side = m.triangles[~cap].reshape(-1)
    radial = m.positions[side] * [1, 0, 1] / r
    assert np.allclose(m.normals[side], radial)
    assert np.allclose(np.linalg.norm(m.positions[side][:, [0, 2]], axis=1), r)
    # each side vertex is shared by the two quads around it: one normal per ring corner
    assert len(np.unique(np.round(m.normals[side], 12), axis=0)) == s


def test_registered_and_validated():
    assert SHAPES["cylinder"] is cylinder
    assert len(make_shape("cylinder", segments=5).triangles) == 16
    for bad in (dict(segments=2), dict(radius=0.0), dict(height=-1.0), dict(segments=4.5)):
        with pytest.raises(ValueError):
            make_shape("cylinder", **bad)
