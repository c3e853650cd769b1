"""The model against real OpenGL (Mesa llvmpipe through OSMesa), scene by scene.

Every scene: >= 99.5% of pixels within 1/255 in every channel, covered pixels the same but
for edges (IoU >= 0.995), and no disagreement above 1/255 inside a triangle."""

import numpy as np
import pytest
import tomli_w

from examples.oracle import BASE, CASES, OPEN_OBJ
from model import loads_scene, render
from model.agreement import agreement

@pytest.mark.parametrize("name", sorted(CASES))
def test_matches_opengl(name, gl, tmp_path):
    (tmp_path / "open.obj").write_text(OPEN_OBJ)
    scene = loads_scene(tomli_w.dumps(CASES[name]), tmp_path, name)
    result = agreement(scene, gl(scene))
    result.assert_ok(name)


def test_back_faces_really_seen(gl, tmp_path):
    """The open sheet shows its back (clockwise in window space) to the camera: two-sided
    lighting must switch to the back material there."""
    (tmp_path / "open.obj").write_text(OPEN_OBJ)
    scene = loads_scene(tomli_w.dumps(CASES["two_sided_back_material_from_behind"]), tmp_path)
    from model import prepare

    frags = prepare(scene).frags
    assert (~frags.front[frags.tri]).mean() > 0.9


def test_a_light_without_a_frame_is_a_world_frame_light(gl, tmp_path):
    """No `frame` key means "world" (fixed in the world, as every peer places lights): the
    same image as frame = "world", against Mesa too, and not the headlight's."""
    light = {k: v for k, v in BASE["lights"][0].items() if k != "frame"}
    light["position"] = [2.0, 1.5, 1.0, 1.0]          # positional: the frame moves it
    images = {}
    for frame in (None, "world", "eye"):
        doc = {**BASE, "lights": [light if frame is None else {**light, "frame": frame}]}
        scene = loads_scene(tomli_w.dumps(doc), tmp_path)
        assert scene.lighting.lights[0].frame == (frame or "world")
        images[frame] = np.asarray(render(scene))
        if frame is None:
            agreement(scene, gl(scene)).assert_ok("no frame")
    np.testing.assert_array_equal(images[None], images["world"])
    assert np.abs(images[None] - images["eye"]).max() > 0.1
