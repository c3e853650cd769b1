"""Ties across fields (`materials.wood.{ambient,diffuse}`: one albedo) and per owner
(`materials.(*).{ambient,diffuse}`), and that the tie semantics before them are unchanged."""

import numpy as np
import pytest
import tomli_w

from calib import ParamError, fit, make_state, select
from examples.scenes import at_defaults, doc, scene
from model import loads_scene

FRAME = scene("frame")
FREE = ["materials.*.specular"]


def labels(params):
    return [g.label for g in params.groups]


def test_a_tie_across_fields_shares_one_color_per_material():
    params = select(make_state(FRAME), FREE, ["materials.(*).{ambient,diffuse}"])
    materials = list(FRAME.lighting.materials)
    for name in materials:
        assert f"tie(materials.{name}.ambient, materials.{name}.diffuse)" in labels(params)
    assert params.size == 3 * len(materials) * 2          # specular + one albedo each


def test_without_parentheses_every_match_shares_one_value():
    params = select(make_state(FRAME), FREE, ["materials.*.{ambient,diffuse}"])
    (tie,) = [g for g in params.groups if len(g.paths) > 1]
    assert len(tie.paths) == 2 * len(FRAME.lighting.materials) and tie.size == 3


def test_the_old_tie_semantics_hold():
    """`materials.*.diffuse` ties every material's diffuse together; ties of one field across
    owners, or of different kinds, behave as before."""
    params = select(make_state(FRAME), FREE, ["materials.*.diffuse"])
    (tie,) = [g for g in params.groups if len(g.paths) > 1]
    assert {p.name for p in tie.paths} == {"diffuse"}
    assert len(tie.paths) == len(FRAME.lighting.materials)
    with pytest.raises(ParamError, match="different kinds of value"):
        select(make_state(FRAME), FREE, ["materials.wood.*"])          # shininess with colors
    with pytest.raises(ParamError, match="tied by two"):
        select(make_state(FRAME), FREE, ["materials.(*).{ambient,diffuse}",
                                         "materials.wood.diffuse"])


def test_a_tied_albedo_is_recovered_from_opengl(gl, tmp_path):
    """A sphere whose truth has ambient == diffuse, drawn by Mesa (8-bit): a fit from GL's
    default material with the two tied recovers the shared color."""
    d = doc("highlight")
    d["viewport"] = {"width": 40, "height": 40}
    albedo = [0.55, 0.3, 0.15]
    d["materials"]["paint"].update(ambient=albedo + [1], diffuse=albedo + [1])
    truth = loads_scene(tomli_w.dumps(d), tmp_path)
    result = fit(at_defaults(truth), ["materials.paint.{ambient,diffuse,specular,shininess}"],
                 ["materials.paint.{ambient,diffuse}"], targets=[gl(truth) / 255.0],
                 outliers=False, profile=False)
    labels_ = result.problem.params.labels()
    assert labels_[:3] == [f"tie(materials.paint.ambient, materials.paint.diffuse)[{c}]"
                           for c in "rgb"]
    assert result.solution.status == "successful"
    np.testing.assert_allclose(result.values[:3], albedo, atol=0.01)
    m = result.state.lighting.materials["paint"]
    np.testing.assert_array_equal(np.asarray(m.ambient)[:3], np.asarray(m.diffuse)[:3])


def test_the_parameter_table_names_a_tie_across_fields_in_braces():
    from calib.results.text import tied_name

    assert tied_name(["materials.wood.ambient", "materials.wood.diffuse"]) == \
        "materials.wood.{ambient,diffuse} (2 tied)"
    assert tied_name(["views[0].exposure", "views[1].exposure"]) == "views[*].exposure (2 tied)"


def test_calib_fit_ties_on_the_command_line_and_writes_both_keys(job):
    """`calib fit --tie 'materials.(*).{ambient,diffuse}'` writes the one fitted color into
    both keys of FITTED.toml; a malformed brace list is one line naming the pattern."""
    import tomllib

    out = job.dir / "fitted.toml"
    scene = job.dir / "scene.toml"
    code, _ = job("fit", scene, "--free", "materials.paint.{ambient,diffuse}", "--tie",
                  "materials.(*).{ambient,diffuse}", "-o", out, "--max-steps", "20", ok=True)
    assert code == 0
    m = tomllib.loads(out.read_text())["materials"]["paint"]
    assert m["ambient"][:3] == m["diffuse"][:3]
    code, err = job("fit", scene, "--tie", "materials.paint.{ambient,diffuse", "-o", out)
    assert "materials.paint.{ambient,diffuse" in err[0] and "not a name" in err[0]


@pytest.mark.parametrize("name", ["a,b", "(old)", "{x}"])
def test_a_material_name_with_pattern_syntax_is_refused(name):
    from model.scene import SceneError

    d = {"viewport": {"width": 8, "height": 8}, "materials": {name: {}},
         "objects": [{"mesh": "box", "material": name}]}
    with pytest.raises(SceneError, match="'\\{', '\\}', ','"):
        scene(d)
