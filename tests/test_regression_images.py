"""Regression checks on images: `calib check SCENE.toml` scoring a scene's values against its
own targets, `calib check --images DIR` against stored renders (a preset file on its reference
scenes too), and the artifacts of a failing view. (The committed preset library against its
references: tests/test_references_fit.py.)"""

import os
import stat
import tomllib
from pathlib import Path

import numpy as np
import tomli_w

from calib.cli import main
from calib.tables.io import write_png
from examples.scenes import doc
from model import loads_scene, render, to_uint8

PAINT = doc("tiny")["materials"]["paint"]


def _reference(folder: Path, size: int = 64) -> Path:
    """A reference folder like examples/references/NAME: the tiny scene at `size` pixels,
    two views (the second held out), targets rendered by the model from the true paint."""
    folder.mkdir(parents=True, exist_ok=True)
    d = doc("tiny")
    d["viewport"] = {"width": size, "height": size}
    d["views"] = [{"target": "view0.png"},
                  {"target": "view1.png", "eye": [2.0, 1.0, 4.5], "holdout": True}]
    scene = loads_scene(tomli_w.dumps(d), folder)
    for i in range(2):
        write_png(folder / f"view{i}.png", to_uint8(render(scene, i)))
    (folder / "scene.toml").write_text(tomli_w.dumps(d))
    return folder / "scene.toml"


def _presets(path: Path, reference: Path, diffuse_change: float = 0.0) -> Path:
    entry = {**PAINT, "diffuse": [c + diffuse_change for c in PAINT["diffuse"][:3]] + [1.0],
             "provenance": {"reference": str(reference), "bsdf": {"reference": "paint"}}}
    path.write_text(tomli_w.dumps({"materials": {"pbr_paint": entry}}))
    return path


def test_a_scene_is_scored_against_its_own_targets_without_a_fit(tmp_path, capsys):
    scene = _reference(tmp_path / "ref")
    assert main(["check", str(scene)]) == 0
    out = capsys.readouterr().out
    assert "scene view 0: ΔE00 mean 0.000" in out and "scene view 1 (held out): ΔE00 mean 0.000" in out
    wrong = tomllib.loads(scene.read_text())
    wrong["materials"]["paint"]["diffuse"] = [0.3, 0.3, 0.6, 1.0]
    (tmp_path / "ref" / "wrong.toml").write_text(tomli_w.dumps(wrong))
    assert main(["check", str(tmp_path / "ref" / "wrong.toml"), "--artifacts",
                 str(tmp_path / "out")]) == 1
    out = capsys.readouterr().out
    assert "2 of 2 views failed" in out and "wrong view 1 (held out)" in out
    assert len(list((tmp_path / "out").glob("*.png"))) == 6
    # a looser threshold, named as an option, lets the same scene through
    assert main(["check", str(tmp_path / "ref" / "wrong.toml"), "--max-mean-de", "100",
                 "--max-p95-de", "100", "--max-fraction", "1"]) == 0


def test_a_preset_changed_by_002_in_diffuse_fails_and_writes_three_images(tmp_path, capsys):
    reference = _reference(tmp_path / "ref").parent
    store, art = tmp_path / "stored", tmp_path / "artifacts"
    presets = _presets(tmp_path / "presets.toml", reference)
    assert main(["check", str(presets), "--images", str(store), "--update"]) == 0
    assert sorted(p.name for p in (store / "pbr_paint").iterdir()) == ["view0.png", "view1.png"]
    assert (store / "images.json").is_file()
    capsys.readouterr()
    assert main(["check", str(presets), "--images", str(store), "--artifacts", str(art)]) == 0
    assert "0 of 2 views failed" in capsys.readouterr().out and not art.exists()
    _presets(presets, reference, diffuse_change=0.02)
    assert main(["check", str(presets), "--images", str(store), "--artifacts", str(art)]) == 1
    out = capsys.readouterr().out
    assert "pbr_paint view 0:" in out and "FAILED" in out
    written = sorted(art.glob("pbr_paint_view_0.*.png"))
    assert [p.name.split(".")[1] for p in written] == ["diff", "expected", "obtained"]
    assert all(f"wrote {p}" in out for p in written)
    import imageio.v3 as iio

    expected = iio.imread(art / "pbr_paint_view_0.expected.png")
    obtained = iio.imread(art / "pbr_paint_view_0.obtained.png")
    assert np.array_equal(expected, iio.imread(store / "pbr_paint" / "view0.png"))
    lit = expected.sum(-1) > 30                   # the changed diffuse brightens the sphere
    assert (obtained[lit].astype(int) - expected[lit]).mean() > 2


def test_update_onto_a_read_only_stored_image_loses_nothing(tmp_path, capsys):
    scene = _reference(tmp_path / "ref", size=32)
    store = tmp_path / "stored"
    assert main(["check", str(scene), "--images", str(store), "--update"]) == 0
    changed = tomllib.loads(scene.read_text())
    changed["materials"]["paint"]["diffuse"] = [0.1, 0.1, 0.1, 1.0]
    scene.write_text(tomli_w.dumps(changed))
    before = {p: p.read_bytes() for p in store.iterdir()}
    os.chmod(store / "view1.png", stat.S_IRUSR)
    try:
        capsys.readouterr()
        assert main(["check", str(scene), "--images", str(store), "--update"]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "view1.png" in err and "read-only" in err
        assert {p: p.read_bytes() for p in store.iterdir()} == before
    finally:
        os.chmod(store / "view1.png", stat.S_IRUSR | stat.S_IWUSR)


def test_bad_check_input_is_one_line(tmp_path, capsys):
    scene = _reference(tmp_path / "ref", size=32)
    for args, words in [(["--images", str(tmp_path / "none")], ("view0.png", "--update")),
                        (["--update"], ("--update", "--against")),
                        (["--max-fraction", "2"], ("--max-fraction", "[0, 1]"))]:
        assert main(["check", str(scene), *args]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and all(w in err for w in words), err


def test_frames_stored_from_opengl_record_its_strings(tmp_path, capsys, gl):
    """`--backend opengl --update` records GL_VENDOR, GL_RENDERER and GL_VERSION beside the
    frames; the model's frames then pass against them (within one 8-bit step of OpenGL's),
    with a warning that another backend rendered them."""
    import json

    scene = _reference(tmp_path / "ref", size=32)
    store = tmp_path / "stored"
    assert main(["check", str(scene), "--images", str(store), "--update", "--backend",
                 "opengl"]) == 0
    manifest = json.loads((store / "images.json").read_text())
    assert manifest["backend"] == "opengl"
    assert {"vendor", "renderer", "version"} <= set(manifest["provenance"]["gl"])
    assert "Mesa" in manifest["provenance"]["gl"]["version"]
    capsys.readouterr()
    assert main(["check", str(scene), "--images", str(store)]) == 0
    err = capsys.readouterr().err
    assert "rendered by opengl, these by model" in err and "provenance: gl.renderer" in err
