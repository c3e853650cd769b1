"""`calib export` of values the images cannot fix: every format marks them, `--strict`
refuses them. The fitted scene (tests/data/export) has `materials.steel-beam.diffuse`
identified in r and g but not in b."""

from __future__ import annotations

import csv
import json
import shutil
import subprocess

import pytest
from export_data import SCENE, run_calib, write_scene

from calib.tables import build_table, export, load_table
from calib.tables.identified import MEANING, UnidentifiedWarning

pytestmark = pytest.mark.filterwarnings("ignore::calib.tables.identified.UnidentifiedWarning")
ALL_IDENTIFIED = SCENE.replace("identified = [true, true, false]", "identified = [true, true, true]")


def test_every_format_marks_the_unidentified_value(tmp_path):
    scene = write_scene(tmp_path)
    with pytest.warns(UnidentifiedWarning, match="materials.steel-beam: diffuse_b"):
        header = export(scene, "c", tmp_path / "lighting.h").read_text().splitlines()
    line = next(i for i, s in enumerate(header) if s.startswith("static const GLfloat "
                                                                "STEEL_BEAM_DIFFUSE[4]"))
    assert header[line].endswith("{ 0.6f, 0.15f, 0.1f, 1.0f }; /* NOT IDENTIFIED (b): the images "
                                 "cannot fix this; prefer your preset's value */")
    marked = [s for s in header if s.startswith("static") and "NOT IDENTIFIED" in s]
    assert marked == [header[line]]                      # the identified values are not marked
    top = "\n".join(header[:header.index(" */")])
    assert " *   materials.steel-beam: diffuse_b" in top and "keep your" in top
    gcc = shutil.which("gcc")
    if gcc is not None:                                  # the comment keeps the header valid C89
        probe = tmp_path / "probe.c"
        probe.write_text('#include "lighting.h"\nint main(void) { return 0; }\n')
        r = subprocess.run([gcc, "-std=c89", "-pedantic", "-Wall", "-Werror", "-fsyntax-only",
                            "-I", str(tmp_path), str(probe)], capture_output=True, text=True)
        assert r.returncode == 0 or "GL/gl.h" in r.stderr, r.stderr

    for fmt in ("toml", "json"):
        table = load_table(export(scene, fmt, tmp_path / f"t.{fmt}"))
        assert table["materials"]["steel-beam"]["unidentified"] == ["diffuse_b"]
        assert "unidentified" not in table["materials"]["panel"]
        assert "unidentified" not in table["lights"][0]          # its spot cutoff is identified
        assert table["unidentified"] == {"meaning": MEANING,
                                         "values": ["materials.steel-beam: diffuse_b"]}
        # the number is the fit's, so the table draws what FITTED.toml renders
        assert float(table["materials"]["steel-beam"]["diffuse"][2]) == pytest.approx(0.1)

    with open(export(scene, "csv", tmp_path / "t.csv"), newline="") as f:
        rows = {r["name"]: r for r in csv.DictReader(f)}
    assert rows["steel-beam"]["unidentified"] == "diffuse_b"
    assert rows["panel"]["unidentified"] == "" and rows["GL_LIGHT0"]["unidentified"] == ""

    md = export(scene, "md", tmp_path / "t.md").read_text()
    assert "| name | not identified |" in md and "| steel-beam | diffuse_b |" in md
    assert "keep your preset's" in md


def test_a_fully_identified_fit_carries_no_marks(tmp_path):
    table = build_table(write_scene(tmp_path, ALL_IDENTIFIED))
    assert "unidentified" not in table and "unidentified" not in table["materials"]["steel-beam"]
    text = export(tmp_path / "fitted.toml", "c", tmp_path / "l.h", strict=True).read_text()
    assert "NOT IDENTIFIED" not in text


def test_unidentified_rig_values_mark_the_rig_lights_they_place(tmp_path):
    text = SCENE.replace("[[lights]]\nframe = \"world\"", "[rig]\npreset = \"thesis\"\n\n"
                         "[[lights]]\nframe = \"world\"", 1)
    text += ('\n[fit.parameters."rig.view_scale"]\nvalue = 1.0\nstderr = nan\nci_low = nan\n'
             'ci_high = nan\nidentified = false\n')
    table = build_table(write_scene(tmp_path, text))
    rig_light = table["lights"][0]
    assert rig_light["path"] == "rig"
    assert rig_light["unidentified"] == ["position_x", "position_y", "position_z", "position_w",
                                         "constant_attenuation", "linear_attenuation",
                                         "quadratic_attenuation"]
    assert table["rig"]["unidentified"] == ["view_scale"]
    assert "unidentified" not in table["lights"][5]               # the scene's own light


def test_strict_refuses_unidentified_values_and_writes_nothing(tmp_path, capsys, monkeypatch):
    scene = write_scene(tmp_path)
    for fmt in ("c", "json", "md"):
        out = tmp_path / f"t.{fmt}"
        code, err = run_calib(capsys, monkeypatch, "export", scene, "--format", fmt, "-o", out,
                              "--strict")
        assert code == 2 and len(err.strip().splitlines()) == 1
        assert "--strict" in err and "materials.steel-beam: diffuse_b" in err
        assert str(scene) in err and "not written" in err
        assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fitted.toml", "panels.obj"]
    code, err = run_calib(capsys, monkeypatch, "export", scene, "--format", "c", "-o",
                          tmp_path / "marked.h")                  # without --strict: marked
    assert code == 0 and err.startswith("calib export: warning: ") and len(err.splitlines()) == 1
    assert "materials.steel-beam: diffuse_b" in err and "--strict" in err
    write_scene(tmp_path, ALL_IDENTIFIED)
    code, err = run_calib(capsys, monkeypatch, "export", scene, "--format", "json", "-o",
                          tmp_path / "t.json", "--strict")
    assert code == 0 and err == ""
    assert "unidentified" not in json.loads((tmp_path / "t.json").read_text())
