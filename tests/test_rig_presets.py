"""The rigs fitted with the reference materials (model/presets_rig.toml, experiments/
joint_rig.py): the values its joint fits recorded, a scene that names them drawn as Mesa draws
it, and its C header carrying the fitted placement."""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from calib.tables import build_table, dumps
from model import load_scene
from model.agreement import agreement
from model.presets import PRESET_FILES, preset_entry

ROOT = Path(__file__).resolve().parents[1]
FILE = PRESET_FILES[2]
SHIPPED = "placement_specular"     # experiments/joint_rig.py's variant written as presets
RECORD = [r for r in json.loads((ROOT / "docs" / "joint_rig.json").read_text())["results"]
          if r["variant"] == SHIPPED]
RIGS = {"display": "pbr_fitted", "linear": "pbr_linear_fitted"}


def _bits(x) -> np.ndarray:
    return np.asarray(x, np.float32).reshape(-1).view(np.uint32)


def _raw() -> dict:
    with open(FILE, "rb") as f:
        return tomllib.load(f)


@pytest.mark.parametrize("res", RECORD, ids=[r["mode"] for r in RECORD])
def test_the_presets_are_the_joint_fits_recorded(res):
    raw, rig = _raw(), RIGS[res["mode"]]
    assert res["status"] == "successful"
    for f, v in res["rig_values"].items():
        assert np.array_equal(_bits(raw["rigs"][rig][f]), _bits(v)), (rig, f)
    factors = res["rig"]["rig.factors"]
    assert all(factors["identified"]) and not np.allclose(factors["value"], [1.05, 1.05, 0.85])
    for m, r in res["folders"].items():
        entry = preset_entry("materials", f"{rig}_{m}")
        assert entry["provenance"]["rig"] == rig
        assert entry["provenance"]["framebuffer_srgb"] == (res["mode"] == "linear")
        for f, v in r["material"].items():
            assert np.array_equal(_bits(entry[f]), _bits(v)), (m, f)


@pytest.mark.parametrize("mode", [r["mode"] for r in RECORD])
def test_a_scene_on_a_fitted_rig_renders_as_mesa_draws_it(mode, gl, tmp_path):
    rig, srgb = RIGS[mode], mode == "linear"
    path = tmp_path / "scene.toml"
    path.write_text(
        f'[light_model]\npreset = "thesis"\n\n[rig]\npreset = "{rig}"\n\n'
        f"[render]\nframebuffer_srgb = {str(srgb).lower()}\n\n"
        "[camera]\neye = [3.0, 2.0, 4.0]\ncenter = [0.0, 0.0, 0.0]\nfar = 100.0\n\n"
        "[viewport]\nwidth = 40\nheight = 40\n\n"
        f'[materials.m]\npreset = "{rig}_steel"\n\n'
        '[[objects]]\nmesh = "sphere"\nmaterial = "m"\nparams = { segments = 16, rings = 8 }\n')
    scene = load_scene(path)
    assert np.array_equal(_bits(scene.rig.factors), _bits(_raw()["rigs"][rig]["factors"]))
    agreement(scene, gl(scene)).assert_ok(rig)
    # the header's lights stand where the fitted placement puts them, not the thesis'
    header = dumps(build_table(path), "c")
    cam = scene.views[0].camera
    placed = scene.rig.lights(cam.eye, cam.center)
    for k in (0, 1, 4):
        m = re.search(rf"CALIB_LIGHT{k}_POSITION\[4\] = \{{([^}}]*)\}}", header)
        written = [float(x.strip().rstrip("f")) for x in m.group(1).split(",")]
        np.testing.assert_allclose(written, np.asarray(placed[k].position), rtol=1e-5)
