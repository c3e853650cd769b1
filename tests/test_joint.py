"""Joint fits over several scene files (calib.joint): the thesis rig's placement factors and
each file's material recovered from Mesa's renders of two files with different viewports,
meshes and materials; each file's part recorded as `calib fit` records a fit; and the files'
disagreements refused before anything is fitted."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from calib.check.rerun import CheckError, fit_options
from calib.joint import JointError, fit_joint, setup_joint
from calib.joint.command import check_outdir
from calib.sweep import SweepError
from calib.problem.params import make_state
from calib.tables.io import read_image, write_png
from model import load_scene, render, to_uint8

ROOT = Path(__file__).resolve().parents[1]
FACTORS = [1.35, 0.75, 1.1]          # the truth: not the thesis' (1.05, 1.05, 0.85)
FREE = ["rig.factors", "materials.*.diffuse"]


def _doc(name: str, size, objects, material, eyes, holdout=()) -> dict:
    return {"viewport": {"width": size[0], "height": size[1]},
            "camera": {"fovy": 35.0, "near": 0.5, "far": 30.0},
            "light_model": {"ambient": [0.1, 0.1, 0.1, 1.0]},
            "rig": {"preset": "thesis", "factors": FACTORS},
            "materials": {name: material},
            "objects": [{**o, "material": name} for o in objects],
            "views": [{"eye": e, "center": [0.0, 0.0, 0.0], "target": f"{name}{k}.png",
                       **({"holdout": True} if k in holdout else {})}
                      for k, e in enumerate(eyes)]}


BRICK = _doc("brick", (56, 48), [{"mesh": "sphere", "params": {"radius": 1.0, "segments": 20,
                                                                 "rings": 10}}],
             {"ambient": [0.2, 0.1, 0.08, 1], "diffuse": [0.6, 0.3, 0.2, 1],
              "specular": [0.1, 0.1, 0.1, 1], "shininess": 8.0},
             [[0.0, 1.0, 5.0], [4.0, 1.5, 3.0]])
METAL = _doc("metal", (40, 64), [{"mesh": "box", "params": {"size": 1.2},
                                  "translate": [0.0, -0.4, 0.0]},
                                 {"mesh": "sphere", "params": {"radius": 0.6, "segments": 16,
                                                               "rings": 8},
                                  "translate": [0.0, 0.8, 0.0]}],
             {"ambient": [0.1, 0.1, 0.12, 1], "diffuse": [0.3, 0.35, 0.4, 1],
              "specular": [0.6, 0.6, 0.6, 1], "shininess": 30.0},
             [[0.5, 2.0, 5.5], [-4.0, 1.0, 4.0], [3.0, 3.0, -4.0]], holdout=(2,))


def _write(tmp: Path, doc: dict, gl) -> Path:
    """The scene file of `doc` with Mesa's renders of it as its targets, at OpenGL's default
    diffuse and the thesis' placement factors (where every fit below starts)."""
    name = next(iter(doc["materials"]))
    path = tmp / f"{name}.toml"
    path.write_text(tomli_w.dumps(doc))
    truth = load_scene(path)
    for k, view in enumerate(doc["views"]):
        write_png(tmp / view["target"], gl(truth, view=k))
    start = json.loads(json.dumps(doc))
    start["rig"] = {"preset": "thesis"}
    start["materials"][name].pop("diffuse")
    path.write_text(tomli_w.dumps(start))
    return path


@pytest.fixture(scope="module")
def files(gl, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("joint")
    return [_write(tmp, BRICK, gl), _write(tmp, METAL, gl)]


@pytest.fixture(scope="module")
def joint(files):
    return fit_joint([load_scene(p) for p in files], FREE, outliers=False)


def test_the_shared_rig_and_each_files_material_are_recovered(joint):
    assert joint.success, joint.solution.status
    d = joint.diagnosis
    truth = {"rig.factors": FACTORS, "materials.brick.diffuse": BRICK["materials"]["brick"]
             ["diffuse"][:3], "materials.metal.diffuse": METAL["materials"]["metal"]["diffuse"][:3]}
    for g, s in joint.problem.params.slices():
        t = np.asarray(truth[g.label])
        np.testing.assert_allclose(joint.values[s], t, atol=0.01, err_msg=g.label)
        assert d.identified[s].all(), g.label
        assert np.all((d.ci_low[s] <= t + 1e-3) & (t - 1e-3 <= d.ci_high[s])), g.label
    # each file is reproduced to 8-bit precision, its held-out view included
    for part in joint.parts:
        assert all(v["rmse_255"] < 1.0 for v in part.diagnosis.views), part.scene.path
    assert set(joint.parts[1].holdout) == {2}
    assert joint.parts[1].holdout[2]["delta_e_mean"] < 0.5


def test_each_part_is_its_files_fit(joint, files):
    """A part holds its file's groups with its own view indices, the joint's values and
    uncertainty; its fitted state renders its views as the joint's images."""
    brick, metal = joint.parts
    assert brick.diagnosis.labels == ["rig.factors[x]", "rig.factors[y]", "rig.factors[z]",
                                      "materials.brick.diffuse[r]", "materials.brick.diffuse[g]",
                                      "materials.brick.diffuse[b]"]
    assert metal.problem.view_ids == (0, 1) and len(metal.state.views) == 3
    rig = slice(0, 3)
    np.testing.assert_array_equal(brick.values[rig], metal.values[rig])
    np.testing.assert_array_equal(brick.diagnosis.stderr[rig], joint.diagnosis.stderr[rig])
    for part, path in zip(joint.parts, files):
        assert Path(part.scene.path) == path
        assert set(part.state.lighting.materials) == set(load_scene(path).lighting.materials)
    np.testing.assert_allclose(metal.images[1], joint.images[3], atol=1e-12)


def test_cli_joint_writes_each_file_and_the_joint_record(files, tmp_path):
    out = tmp_path / "out"
    args = [sys.executable, "-m", "calib.cli", "fit", *map(str, files), "--joint", "-o", f"{out}/",
            "--keep-outliers", "--quiet"] + [a for f in FREE for a in ("--free", f)]
    run = subprocess.run(args, capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, run.stderr
    rep = json.loads((out / "joint.report.json").read_text())
    assert rep["scenes"] == [str(p) for p in files] and rep["names"] == ["brick", "metal"]
    np.testing.assert_allclose(rep["parameters"]["rig.factors"]["value"], FACTORS, atol=0.01)
    rows = (out / "results.csv").read_text().splitlines()
    assert rows[0].startswith("scene,parameter,value,stderr")
    assert sum(r.startswith("brick,rig.factors") for r in rows) == 3
    assert sum(r.startswith("metal,materials.metal.diffuse") for r in rows) == 3
    # each fitted file renders its targets
    for name, path in (("brick", files[0]), ("metal", files[1])):
        part = json.loads((out / f"{name}.report.json").read_text())
        assert part["joint"]["scenes"] == rep["scenes"]
        # a regression check cannot repeat one file's part alone: it says so
        with pytest.raises(CheckError, match="part of a joint fit"):
            fit_options(part["options"], out / f"{name}.fitted.toml")
        fitted = load_scene(out / f"{name}.fitted.toml")
        target = load_scene(path).views[0].target
        shown = np.round(255 * read_image(target, fitted.width, fitted.height).rgb)
        assert np.abs(to_uint8(render(fitted)).astype(int) - shown).max() <= 2
    # the same files may write into it again; other files may not; a missing file is refused
    check_outdir(out, files)
    with pytest.raises(SweepError, match="joint fit of other files"):
        check_outdir(out, files[:1] + [files[0].with_name("x.toml")])
    other = subprocess.run(args[:4] + [str(files[0]), str(files[0].with_name("x.toml")),
                                       "--joint", "-o", f"{out}/"], capture_output=True,
                           text=True, cwd=ROOT)
    assert other.returncode == 2 and "no such scene file" in other.stderr


def test_files_that_disagree_on_a_held_value_are_refused_naming_both(files, tmp_path):
    doc = json.loads(json.dumps(METAL))
    doc["light_model"]["ambient"] = [0.3, 0.3, 0.3, 1.0]
    other = tmp_path / "other.toml"
    other.write_text(tomli_w.dumps({**doc, "views": [{**v, "target": str(files[1].parent / v[
        "target"])} for v in doc["views"]]}))
    scenes = [load_scene(files[0]), load_scene(other)]
    with pytest.raises(JointError) as e:
        setup_joint(scenes, FREE)
    text = str(e.value)
    assert str(files[0]) in text and str(other) in text and "light_model.ambient" in text
    # freed, it is one value fitted to both, started from the first file's
    problem, merged, notes = setup_joint(scenes, FREE + ["light_model.ambient"])
    assert any("light_model.ambient" in n for n in notes)
    assert np.allclose(np.asarray(merged.state.lighting.light_model.ambient)[:3], 0.1)


def test_a_material_name_two_files_share_is_one_material(files, tmp_path):
    """Patterns match across files; a name in two files is one value (held alike, or
    refused), a view index counts the files' views one after another."""
    doc = json.loads(json.dumps(BRICK))
    doc["materials"]["brick"]["specular"] = [0.5, 0.5, 0.5, 1.0]
    other = tmp_path / "brick2.toml"
    other.write_text(tomli_w.dumps(doc))
    with pytest.raises(JointError, match="materials.brick.specular"):
        setup_joint([load_scene(files[0]), load_scene(other)], FREE)
    problem, merged, _ = setup_joint([load_scene(files[0]), load_scene(files[1])],
                                     FREE)
    assert merged.offsets == (0, 2) and problem.view_ids == (0, 1, 2, 3)
    assert merged.scene_of(3) == 1 and len(make_state(load_scene(files[1])).views) == 3
