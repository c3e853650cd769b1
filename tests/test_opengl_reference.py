"""The OpenGL reference renderer (model/opengl.py) against hand-computed GL equations."""

import numpy as np
import pytest

from model.camera import Camera
from model.mesh import Mesh
from model.scene import Scene, View
from model.state import Light, LightModel, Lighting, Material

W = H = 32


def _cam():
    return Camera.make("ortho", width=W, height=H, left=-1, right=1, bottom=-1, top=1,
                       near=0.5, far=10.0, eye=(0, 0, 5), center=(0, 0, 0), up=(0, 1, 0))


def _mesh(positions, normals, triangles, provoking, face, material=None, names=("m",)):
    v = len(positions)
    return Mesh(np.asarray(positions, np.float64), np.asarray(normals, np.float64),
                np.zeros(v, np.int32) if material is None else np.asarray(material, np.int32),
                np.asarray(triangles, np.int32), np.asarray(provoking, np.int8),
                np.asarray(face, np.int32), tuple(names))


def _quad(z=0.0, size=2.0, normal=(0, 0, 1)):
    """A square GL_POLYGON (two fan triangles of face 0), counter-clockwise seen from +z."""
    s = size
    pos = [(-s, -s, z), (s, -s, z), (s, s, z), (-s, s, z)]
    return _mesh(pos, [normal] * 4, [(0, 1, 2), (0, 2, 3)], [0, 0], [0, 0])


def _scene(mesh, lighting, shade_model="smooth", background=(0.0, 0.0, 0.0)):
    return Scene(W, H, lighting, mesh, (View(_cam()),), shade_model, background)


def _to8(c):
    return np.round(255 * np.clip(np.asarray(c, np.float64), 0, 1)).astype(int)


def _opengl():
    try:
        from model.opengl import GLRenderer, available, render_gl
        available()
        return GLRenderer, render_gl
    except RuntimeError as exc:  # pragma: no cover - only without libosmesa6
        pytest.skip(str(exc))


def test_directional_light_on_polygon_matches_equation():
    GLRenderer, _ = _opengl()
    mat = Material.make(ambient=(0.2, 0.3, 0.4, 1), diffuse=(0.5, 0.6, 0.7, 1),
                        specular=(0.4, 0.3, 0.2, 1), emission=(0.05, 0.0, 0.1, 1),
                        shininess=10.0)
    light = Light.make(0, ambient=(0.1, 0.2, 0.3, 1), diffuse=(0.9, 0.8, 0.7, 1),
                       specular=(0.6, 0.5, 0.4, 1), position=(1, 1, 2, 0))
    gamb = np.array([0.2, 0.25, 0.3])
    lighting = Lighting((light,), {"m": mat}, LightModel.make(ambient=(*gamb, 1)))
    scene = _scene(_quad(), lighting)
    renderer = GLRenderer(W, H)

    def expected(mat, light):
        L = np.array([1, 1, 2.0]) / np.sqrt(6.0)
        n = np.array([0, 0, 1.0])
        h = (L + [0, 0, 1]) / np.linalg.norm(L + [0, 0, 1])
        m = {k: np.asarray(getattr(mat, k), np.float64)[:3] for k in
             ("ambient", "diffuse", "specular", "emission")}
        l = {k: np.asarray(getattr(light, k), np.float64)[:3] for k in
             ("ambient", "diffuse", "specular")}
        s = float(mat.shininess)
        return _to8(m["emission"] + m["ambient"] * gamb + m["ambient"] * l["ambient"]
                    + n @ L * m["diffuse"] * l["diffuse"]
                    + (n @ h) ** s * m["specular"] * l["specular"])

    img = renderer.render(scene)
    assert img.shape == (H, W, 3) and img.dtype == np.uint8
    assert np.abs(img.astype(int) - expected(mat, light)).max() <= 1

    # Re-render with changed constants through the same context and cached geometry.
    mat2 = Material.make(ambient=(0.1, 0.1, 0.1, 1), diffuse=(0.2, 0.9, 0.3, 1),
                         specular=(0.9, 0.9, 0.9, 1), shininess=40.0)
    lighting2 = Lighting((light,), {"m": mat2}, lighting.light_model)
    img2 = renderer.render(scene, lighting=lighting2)
    assert np.abs(img2.astype(int) - expected(mat2, light)).max() <= 1
    assert np.array_equal(renderer.render(scene), img)


def test_background_and_top_row_orientation():
    _, render_gl = _opengl()
    bg = (0.25, 0.5, 0.75)
    # A triangle covering only part of the upper half of the view (world y > 0 is up).
    mesh = _mesh([(-0.8, 0.2, 0), (0.8, 0.2, 0), (0, 0.9, 0)], [(0, 0, 1)] * 3,
                 [(0, 1, 2)], [2], [0])
    emission = (0.9, 0.1, 0.2, 1)
    mat = Material.make(ambient=(0, 0, 0, 1), diffuse=(0, 0, 0, 1), emission=emission)
    lighting = Lighting((Light.make(0),), {"m": mat}, LightModel.make())
    img = render_gl(_scene(mesh, lighting, background=bg)).astype(int)
    bottom = img[H // 2:]
    assert (bottom == _to8(bg)).all()
    assert (img[0] == _to8(bg)).all() and (img[:, 0] == _to8(bg)).all()
    # Rows 4..11 from the top are y in (0.25, 0.75): the triangle is there at x = 0.
    assert (img[6:10, W // 2 - 1:W // 2 + 1] == _to8(emission[:3])).all()


def _diffuse_only():
    mat = Material.make(ambient=(0, 0, 0, 1), diffuse=(1, 1, 1, 1))
    return Lighting((Light.make(0, position=(0, 0, 1, 0)),), {"m": mat},
                    LightModel.make(ambient=(0, 0, 0, 1)))


NORMALS = [(0, 0, 1), (0.8, 0, 0.6), (0, 0.6, 0.8), (0.96, 0, 0.28)]  # n_z = lit value


def test_flat_shading_provoking_vertex():
    _, render_gl = _opengl()
    pos = [(-2, -2, 0), (2, -2, 0), (2, 2, 0), (-2, 2, 0)]
    # GL_TRIANGLES: the LAST corner's color (its normal (0, 0, 1) gives 1.0).
    tri = _mesh(pos[:3], NORMALS[:3][::-1], [(0, 1, 2)], [2], [0])
    img = render_gl(_scene(tri, _diffuse_only(), "flat")).astype(int)
    assert (img[H // 2 + 4, W // 2 + 4] == _to8([1.0] * 3)).all()
    # GL_POLYGON: the FIRST vertex's color (1.0) across both fan triangles.
    poly = _mesh(pos, NORMALS, [(0, 1, 2), (0, 2, 3)], [0, 0], [0, 0])
    img = render_gl(_scene(poly, _diffuse_only(), "flat")).astype(int)
    assert (img[1:-1, 1:-1] == _to8([1.0] * 3)).all()
    # The same corners as two GL_TRIANGLES: each triangle takes its own last corner.
    img = render_gl(_scene(_mesh(pos, NORMALS, [(0, 1, 2), (0, 2, 3)], [2, 2], [0, 1]),
                           _diffuse_only(), "flat")).astype(int)
    assert (img[H - 4, W - 6] == _to8([0.8] * 3)).all()     # triangle (0,1,2): lower right
    assert (img[4, 6] == _to8([0.28] * 3)).all()            # triangle (0,2,3): upper left


def test_material_runs_and_two_sided_back_material():
    GLRenderer, _ = _opengl()
    red = Material.make(ambient=(0, 0, 0, 1), diffuse=(0, 0, 0, 1), emission=(1, 0, 0, 1),
                        back=Material.make(ambient=(0, 0, 0, 1), diffuse=(0, 0, 0, 1),
                                           emission=(0, 0, 1, 1)))
    green = Material.make(ambient=(0, 0, 0, 1), diffuse=(0, 0, 0, 1), emission=(0, 1, 0, 1))
    # Left square material 0 (counter-clockwise: front), right square material 1.
    pos = [(-1, -1, 0), (0, -1, 0), (0, 1, 0), (-1, 1, 0),
           (0, -1, 0), (1, -1, 0), (1, 1, 0), (0, 1, 0)]
    mesh = _mesh(pos, [(0, 0, 1)] * 8, [(0, 1, 2), (0, 2, 3), (4, 5, 6), (4, 6, 7)],
                 [0, 0, 0, 0], [0, 0, 1, 1], material=[0] * 4 + [1] * 4, names=("r", "g"))
    lighting = Lighting((Light.make(0),), {"g": green, "r": red},
                        LightModel.make(ambient=(0, 0, 0, 1), two_side=True))
    r = GLRenderer(W, H)
    img = r.render(_scene(mesh, lighting)).astype(int)
    assert (img[H // 2, 4] == [255, 0, 0]).all() and (img[H // 2, W - 4] == [0, 255, 0]).all()
    # Reversed winding on the left square: it is back-facing and takes the back material.
    flipped = _mesh(pos, [(0, 0, 1)] * 8, [(0, 3, 2), (0, 2, 1), (4, 5, 6), (4, 6, 7)],
                    [0, 0, 0, 0], [0, 0, 1, 1], material=[0] * 4 + [1] * 4, names=("r", "g"))
    img = r.render(_scene(flipped, lighting)).astype(int)
    assert (img[H // 2, 4] == [0, 0, 255]).all() and (img[H // 2, W - 4] == [0, 255, 0]).all()
