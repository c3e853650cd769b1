"""Per-view lights and object transforms (`[[views]]` `lights = [...]`, `objects = [...]`):
against Mesa with each view's GL state as the scene file says, against the same light or
placement written out as a one-view scene, unchanged scenes where the keys are absent, bad
input refused, and fits of per-view light values recovering GL-drawn truth."""

import copy

import numpy as np
import pytest
import tomli_w

from calib import ParamError, PathError, fit, setup, solve
from calib.problem.paths import ParamPath
from calib.problem.residual import rows
from calib.solve.programs import count
from calib.results.record import fitted_scene_text
from calib.tables.table import build_table
from examples.oracle import BASE, SPOT
from model import SceneError, load_scene, loads_scene, render
from model.agreement import agreement
from model.lighting import lighting_key
from model.objects import placement, rotation

N = 48
LIGHT = BASE["lights"][0]                       # directional, white-ish, with a specular
SECOND = {"position": [-2.0, 1.0, 2.0, 1.0], "diffuse": [0.3, 0.3, 0.5, 1],
          "linear_attenuation": 0.2}
# what each view changes of the scene's lights (entry 0, then entry 1)
MOVES = {
    "as the scene": [],
    "positional, second's colour": [{"position": [2.0, 2.0, 1.5, 1.0],
                                     "quadratic_attenuation": 0.05},
                                    {"diffuse": [0.9, 0.2, 0.1, 1], "ambient": [0.1, 0.0, 0.2, 1]}],
    "directional": [{"position": [-1.0, 0.5, 1.0, 0.0]}],
    "spot": [{**{k: v for k, v in SPOT.items() if k != "specular"}, "frame": "world"}],
    "headlight, second off": [{"frame": "eye", "position": [0.0, 0.0, 1.0, 0.0]},
                              {"enabled": False}],
}


def doc_of(views, lights=(LIGHT, SECOND), **changes) -> dict:
    d = copy.deepcopy(BASE) | {"viewport": {"width": N, "height": N}, "lights": list(lights)}
    return d | {"views": views} | changes


def scene_of(d, tmp_path=None):
    return loads_scene(tomli_w.dumps(d), tmp_path or ".", "per_view.toml")


def written_out(d, v) -> dict:
    """View v of `d` as a one-view scene: its camera keys in [camera], its lights' keys in
    [[lights]] (an independent reading of what the view's keys mean)."""
    view = dict(d["views"][v])
    own = view.pop("lights", [])
    lights = [{**light, **(own[k] if k < len(own) else {})} for k, light in enumerate(d["lights"])]
    return {**d, "camera": {**d["camera"], **view}, "lights": lights, "views": []}


def test_lights_that_move_between_views_render_as_mesa_draws_them(gl):
    d = doc_of([{"lights": own} for own in MOVES.values()])
    # a camera that moves too: world-frame lights stay where the scene puts them
    d["views"][2]["eye"] = [-2.0, 1.5, 4.0]
    scene = scene_of(d)
    frames = [gl(scene, v) for v in range(len(MOVES))]
    for v, name in enumerate(MOVES):
        if v:                                    # (view 0 is the scene's own lighting)
            agreement(scene, frames[v], v).assert_ok(name)
        # the GL state the view's keys set is the one-view scene's with those values written out
        np.testing.assert_array_equal(frames[v], gl(scene_of(written_out(d, v))), err_msg=name)
        if v:
            assert np.abs(frames[v].astype(int) - frames[0]).max() > 20, f"{name}: no change"


def test_a_view_s_lighting_key_is_its_own():
    scene = scene_of(doc_of([{"lights": own} for own in MOVES.values()]))
    keys = [lighting_key(scene.lighting_for(v)) for v in range(len(MOVES))]
    assert keys[0].lights[0].directional and not keys[1].lights[0].directional
    assert keys[3].lights[0].spot and not keys[0].lights[0].spot
    assert keys[4].lights[0].eye and keys[4].lights[1] is None and not keys[0].lights[0].eye


def test_with_a_rig_entry_k_is_the_k_th_lights_entry(gl):
    d = doc_of([{}, {"lights": [{"diffuse": [0.2, 0.9, 0.3, 1], "position": [0, 3, 1, 1]}]}],
               lights=[SECOND], rig={"preset": "thesis"})
    scene = scene_of(d)
    own, shared = scene.lighting_for(1), scene.lighting_for(0)
    f32 = lambda x: np.asarray(x, np.float32)
    np.testing.assert_array_equal(own.lights[5].diffuse, f32([0.2, 0.9, 0.3, 1]))
    np.testing.assert_array_equal(shared.lights[5].diffuse, f32(SECOND["diffuse"]))
    for k in range(5):       # the rig's lights are the view's camera's, not the view's keys
        np.testing.assert_array_equal(own.lights[k].position, shared.lights[k].position)
    frame = gl(scene, 1)
    agreement(scene, frame, 1).assert_ok("rig, view 1")
    assert np.abs(frame.astype(int) - gl(scene, 0)).max() > 20


TURNS = [{}, {"rotate": [35.0, 0, 1, 0]},
         {"rotate": [70.0, 0.2, 1, 0], "translate": [0.1, 0.2, -0.3]}]


def test_a_turntable_renders_as_mesa_draws_it(gl):
    """Both objects turned per view (the box placed off the axis, so the order of the view's
    turn and the object's own placement shows). Against Mesa drawing the mesh under the
    viewing matrix times the view's transform, and against the same turn written into the
    [[objects]] placement (the view's turn after the object's: R p + t_v, R t_o + t_v)."""
    d = doc_of([{"objects": [t, t]} for t in TURNS])
    scene = scene_of(d)
    unturned = gl(scene, 0)
    for v, turn in enumerate(TURNS):
        frame = gl(scene, v)
        if v:
            agreement(scene, frame, v).assert_ok(f"turn {v}")
        placed = copy.deepcopy(d) | {"views": [{}]}
        for obj in placed["objects"]:
            r = np.eye(3)
            if "rotate" in turn:
                r = rotation(turn["rotate"][0], turn["rotate"][1:])
                obj["rotate"] = turn["rotate"]
            obj["translate"] = list(r @ np.asarray(obj.get("translate", [0, 0, 0]), float)
                                    + np.asarray(turn.get("translate", [0, 0, 0])))
        written = scene_of(placed)
        within = np.abs(gl(written).astype(int) - frame).max(-1) <= 1
        assert within.mean() >= 0.995, f"turn {v}: {within.mean():.4f}"
        if v:
            assert np.abs(frame.astype(int) - unturned).max() > 20, f"turn {v}: no change"


def test_rotate_is_gl_s_rotate_and_translate(gl):
    """`placement` against the matrix glTranslated then glRotated leave on Mesa's modelview."""
    from model.opengl import gl as opengl
    from model.opengl import gl_strings

    gl_strings()                                  # a current context (render_gl's)
    GL = opengl()[0]
    GL.glMatrixMode(GL.GL_MODELVIEW)
    for angle, axis, move in ((35.0, (0, 1, 0), (0.1, 0.2, -0.3)),
                              (-120.0, (1, -2, 0.5), (0, 0, 0))):
        GL.glLoadIdentity()
        GL.glTranslated(*move)
        GL.glRotated(angle, *axis)
        want = np.asarray(GL.glGetDoublev(GL.GL_MODELVIEW_MATRIX)).reshape(4, 4).T
        np.testing.assert_allclose(placement([angle, *axis], move), want, atol=1e-6)


def test_absent_or_empty_per_view_keys_change_nothing():
    plain = scene_of(doc_of([{}, {"eye": [-2.0, 1.5, 4.0]}]))
    empty = scene_of(doc_of([{"lights": [], "objects": []},
                             {"eye": [-2.0, 1.5, 4.0], "lights": [{}, {}], "objects": [{}, {}]}]))
    for v in range(2):
        assert plain.mesh_for(v) is plain.mesh and empty.mesh_for(v) is empty.mesh
        assert plain.lighting_for(v).lights == plain.lighting.lights
        assert lighting_key(plain.lighting_for(v)) == lighting_key(empty.lighting_for(v))
    np.testing.assert_array_equal(render(plain, 1), render(empty, 1))


@pytest.mark.parametrize("views, lights, extra, message", [
    ([{"lights": [{}, {}, {"diffuse": [1, 1, 1]}]}], None, {},
     "views[0].lights[2]: the scene has 2 [[lights]] entries"),
    ([{}, {"lights": [{}, {"colour": [1, 0, 0]}]}], None, {},
     "views[1].lights[1].colour: unknown key 'colour'; valid keys: enabled, frame, ambient"),
    ([{"lights": [{"spot_cutoff": 120.0}]}], None, {},
     "views[0].lights[0].spot_cutoff = 120.0 is outside the valid range [0, 90] or 180"),
    ([{"lights": [{}, {"diffuse": [1, 1, 1]}]}], [SECOND], {"rig": {"preset": "thesis"}},
     "views[0].lights[1]: the scene has 1 [[lights]] entries after the rig's 5 lights"),
    ([{"objects": [{}, {}, {"rotate": [10, 0, 1, 0]}]}], None, {},
     "views[0].objects[2]: the scene has 2 [[objects]] entries"),
    ([{"objects": [{"scale": 2.0}]}], None, {},
     "views[0].objects[0].scale: unknown key 'scale'; valid keys: rotate, translate"),
    ([{"objects": [{"rotate": [30, 0, 0, 0]}]}], None, {},
     "views[0].objects[0].rotate = [30, 0, 0, 0]: the axis (the last three numbers) must not"),
    ([{"lights": {"diffuse": [1, 1, 1]}}], None, {}, "views[0].lights = "),
])
def test_bad_per_view_keys_are_refused(views, lights, extra, message):
    with pytest.raises(SceneError) as e:
        scene_of(doc_of(views, **({"lights": lights} if lights else {}), **extra))
    assert str(e.value).startswith("per_view.toml: ") and message in str(e.value), str(e.value)
    assert "\n" not in str(e.value)


def test_per_view_light_paths_parse_match_and_refuse():
    p = ParamPath.parse("views[2].lights[1].spot_direction")
    assert (p.kind, p.owner, p.name, str(p)) == ("view_light", (2, 1), "spot_direction",
                                                 "views[2].lights[1].spot_direction")
    with pytest.raises(PathError, match="light has no numeric field 'frame'; valid: ambient"):
        ParamPath.parse("views[0].lights[0].frame")
    scene = scene_of(doc_of([{}, {}]))
    with pytest.raises(ParamError, match="'views\\[\\*\\].lights\\[2\\].diffuse' matches "
                                         "nothing"):
        setup(scene, ["views[*].lights[2].diffuse"], targets=[np.zeros((N, N, 3))] * 2)


# ------------------------------------------------------------------------------------ fits
LIT = [[1.0, 2.0, 3.0, 0.0], [-2.0, 1.0, 2.0, 0.0], [0.5, -1.0, 3.0, 0.0]]   # one light moving
NEAR = LIT[:2] + [[0.5, -1.0, 3.0, 1.0]]    # the last one positional: a key of its own


def moving(diffuse, material=None, lit=LIT) -> dict:
    """Three views of one light moving (to `lit[v]` in view v), each with its own `diffuse`
    (None: the scene's, white)."""
    d = doc_of([{"lights": [{"position": p} | ({} if c is None else {"diffuse": c})]}
                for p, c in zip(lit, diffuse)], lights=[{**LIGHT, "diffuse": [1, 1, 1, 1]}])
    if material is not None:
        d["materials"]["warm"] = {**d["materials"]["warm"], "diffuse": material}
    return d


def test_one_light_intensity_tied_across_views_is_recovered_and_written_back(gl, tmp_path):
    truth = scene_of(moving([[0.6, 0.5, 0.4, 1]] * 3))
    targets = [gl(truth, v) / 255 for v in range(3)]
    path = tmp_path / "start.toml"
    path.write_text(tomli_w.dumps(moving([None] * 3)))
    start = load_scene(path)
    free = ["views[*].lights[0].diffuse"]
    result = fit(start, free, free, targets=targets, start=False, outliers=False, profile=False)
    assert result.success and len(result.problem.params.groups) == 1
    np.testing.assert_allclose(result.values, [0.6, 0.5, 0.4], atol=0.005)
    # FITTED.toml: every view's own lights entry holds the shared value, the scene's stays
    out = tmp_path / "FITTED.toml"
    out.write_text(fitted_scene_text(result, out))
    fitted = load_scene(out)
    np.testing.assert_array_equal(fitted.lighting.lights[0].diffuse, [1, 1, 1, 1])
    for v in range(3):
        own = np.asarray(fitted.lighting_for(v).lights[0].diffuse)[:3]
        np.testing.assert_allclose(own, result.values, rtol=1e-6)
        np.testing.assert_array_equal(fitted.lighting_for(v).lights[0].position, LIT[v])
    # the export shows view 1's lights and says which keys are the view's own
    table = build_table(out, view=1)
    light = table["lights"][0]
    assert light["view_light"] == "views[1].lights[0]"
    assert light["view_keys"] == ["diffuse", "position"]
    assert light["position"] == LIT[1]


def test_material_and_each_view_s_light_intensity_are_recovered(gl):
    """Material diffuse times light diffuse is a product: view 0's light is held (it sets the
    scale), views 1 and 2 fit their own light diffuse with both materials' diffuse."""
    warm = [0.55, 0.35, 0.25, 1]
    shots = [[1, 1, 1, 1], [0.7, 0.6, 0.5, 1], [0.4, 0.5, 0.6, 1]]
    truth = scene_of(moving(shots, material=warm, lit=NEAR))
    targets = [gl(truth, v) / 255 for v in range(3)]
    start = scene_of(moving([None] * 3, material=[0.8, 0.8, 0.8, 1], lit=NEAR))
    free = ["materials.warm.diffuse", "views[1].lights[0].diffuse", "views[2].lights[0].diffuse"]
    problem = setup(start, free, targets=targets)
    assert len(problem.data[0]) == 2             # two keys: the views stacked in two batches
    result = solve(problem)
    assert result.success, result.status
    want = np.concatenate([warm[:3], shots[1][:3], shots[2][:3]])
    np.testing.assert_allclose(result.values, want, atol=0.01)
    # the views' own values are the programs' data: the light moved elsewhere in views 0 and 1
    # is the same program (kept, not compiled again) and another residual
    swapped = [NEAR[1], NEAR[0], NEAR[2]]
    other = setup(scene_of(moving([None] * 3, material=[0.8, 0.8, 0.8, 1], lit=swapped)), free,
                  targets=targets)
    here = problem.residual(result.values)
    held = count(rows)
    there = other.residual(result.values)
    assert count(rows) == held and np.abs(np.asarray(here) - np.asarray(there)).max() > 0.01
