"""Per-fragment lighting (`shade_model = "phong"`) and the rig's inverse-square falloff."""

import numpy as np
import pytest

from examples.scenes import doc, scene
from model import Rig, render
from model.agreement import agreement


def _sphere(shade_model="smooth", subdivide=1):
    d = doc("highlight")
    d["objects"][0]["params"] = {"radius": 1.0, "segments": 16, "rings": 8}
    d["render"] = {"shade_model": shade_model}
    if subdivide > 1:
        d["objects"][0]["subdivide"] = subdivide
    return scene(d, width=64, height=64)


def test_phong_is_the_limit_of_gouraud_on_ever_finer_subdivisions():
    """Subdividing mixes positions and normals as per-fragment lighting interpolates them, so
    Gouraud shading of the mesh subdivided k times tends to per-fragment lighting of the
    coarse mesh: the mean error about as 1/k² (the lighting is smooth between vertices), the
    largest about as 1/k (where a clamp, max(n·l, 0) at the terminator, puts a kink in it)."""
    phong = np.asarray(render(_sphere("phong")), np.float64)
    errors = [np.abs(np.asarray(render(_sphere("smooth", k)), np.float64) - phong)
              for k in (1, 3, 9)]
    mean, largest = [e.mean() for e in errors], [e.max() for e in errors]
    assert largest[0] > 0.05                    # the coarse Gouraud highlight is far off
    assert mean[1] < mean[0] / 6 and mean[2] < mean[1] / 6, mean
    assert largest[1] < largest[0] / 2.5 and largest[2] < largest[1] / 2.5, largest
    assert largest[2] < 6 / 255, largest


def test_phong_has_no_opengl_reference(tmp_path, capsys, monkeypatch):
    import tomli_w

    import calib.cli

    monkeypatch.setenv("CALIB_CACHE", "off")  # main() leaves the cache conftest.py set
    d = doc("highlight")
    d["render"] = {"shade_model": "phong"}
    (tmp_path / "s.toml").write_text(tomli_w.dumps(d))
    code = calib.cli.main(["render", str(tmp_path / "s.toml"), "-o", str(tmp_path / "o.png"),
                           "--backend", "opengl"])
    assert code != 0 and "phong" in capsys.readouterr().err
    assert not (tmp_path / "o.png").exists()


def test_inverse_square_rig_matches_the_thesis_rule_at_the_center():
    """Each light's attenuation at the view's center is the thesis rule's, with only a
    quadratic term: 1 / (k_q D²) = 1 / (k_c + k_l D)."""
    eye, center = np.array([55.0, 28.0, 75.0]), np.array([0.0, 8.0, 0.0])
    thesis = Rig.make(view_scale=1.7).lights(eye, center)
    physical = Rig.make(view_scale=1.7, falloff="inverse_square").lights(eye, center)
    for a, b in zip(thesis, physical):
        d = float(np.linalg.norm(np.asarray(a.position[:3]) - center))
        att_thesis = 1 / float(a.constant_attenuation + a.linear_attenuation * d)
        assert float(b.constant_attenuation) == 0 and float(b.linear_attenuation) == 0
        assert 1 / float(b.quadratic_attenuation * d * d) == pytest.approx(att_thesis, rel=1e-5)
        np.testing.assert_array_equal(a.position, b.position)


def test_inverse_square_rig_against_mesa(gl):
    d = doc("frame")
    d["rig"]["falloff"] = "inverse_square"
    s = scene(d, width=160, height=120)
    agreement(s, gl(s)).assert_ok("inverse-square rig")
