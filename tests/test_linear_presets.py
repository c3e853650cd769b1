"""The measured library's linear-light presets (pbr_linear_*, experiments/preset_library.py):
fitted for `[render] framebuffer_srgb = true`, drawn by the model as Mesa draws them into an
sRGB framebuffer, their C header enabling GL_FRAMEBUFFER_SRGB, and `calib check` placing
them on their reference in linear light."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from calib.tables import build_table, dumps
from model import load_scene
from model.agreement import agreement
from model.presets import PRESET_FILES, preset_entry, preset_names

ROOT = Path(__file__).resolve().parents[1]
PRESETS = PRESET_FILES[1]                                  # model/presets_measured.toml
HEADER, HEADER_LINEAR = (ROOT / "examples" / f"presets_measured{s}.h" for s in ("", "_linear"))
# the library's (the materials fitted with a fitted rig are model/presets_rig.toml's)
LIBRARY = tuple(n for n in preset_names() if preset_entry("materials", n)["file"] == PRESETS.name)
LINEAR = tuple(n for n in LIBRARY if n.startswith("pbr_linear_"))
VALUES = ("ambient", "diffuse", "specular", "emission", "shininess")


def _raw() -> dict:
    """The measured preset file, read independently of model.presets."""
    with open(PRESETS, "rb") as f:
        return tomllib.load(f)["materials"]


def _bits(x) -> np.ndarray:
    return np.asarray(x, np.float32).reshape(-1).view(np.uint32)


def _scene_file(tmp_path, name: str, srgb: bool) -> Path:
    path = tmp_path / f"{name}_{srgb}.toml"
    path.write_text(
        '[light_model]\npreset = "thesis"\n\n[rig]\npreset = "thesis"\n\n'
        f"[render]\nframebuffer_srgb = {str(srgb).lower()}\n\n"
        "[camera]\neye = [3.0, 2.0, 4.0]\ncenter = [0.0, 0.0, 0.0]\nfar = 100.0\n\n"
        "[viewport]\nwidth = 40\nheight = 40\n\n"
        f'[materials.m]\npreset = "{name}"\n\n'
        '[[objects]]\nmesh = "sphere"\nmaterial = "m"\nparams = { segments = 16, rings = 8 }\n')
    return path


def test_each_material_has_a_linear_preset_fitted_for_framebuffer_srgb():
    display = [n for n in LIBRARY if n.startswith("pbr_") and n not in LINEAR]
    assert len(LINEAR) == 6 and sorted(n.replace("linear_", "") for n in LINEAR) == sorted(display)
    raw = _raw()
    for name in LINEAR:
        prov = preset_entry("materials", name)["provenance"]
        assert prov["framebuffer_srgb"] is True and "GL_FRAMEBUFFER_SRGB" in prov["fitted_to"]
        twin = name.replace("linear_", "")
        assert preset_entry("materials", twin)["provenance"]["framebuffer_srgb"] is False
        assert prov["reference"] == preset_entry("materials", twin)["provenance"]["reference"]
        # a fit of its own, not the display preset copied: linear light needs other constants
        assert not np.array_equal(_bits(raw[name]["ambient"]), _bits(raw[twin]["ambient"]))


@pytest.mark.parametrize("name", LINEAR)
def test_a_linear_preset_renders_as_mesa_draws_it(name, gl, tmp_path):
    """`preset = "pbr_linear_..."` gives the file's values; with framebuffer_srgb the model
    draws them as Mesa does into a GL_SRGB8_ALPHA8 framebuffer, and brighter than the same
    constants written as they are."""
    scene = load_scene(_scene_file(tmp_path, name, True))
    m, raw = scene.lighting.materials["m"], _raw()[name]
    for f in VALUES:
        assert np.array_equal(_bits(getattr(m, f)), _bits(raw[f])), f
    drawn = gl(scene)
    agreement(scene, drawn).assert_ok(name)
    plain = gl(load_scene(_scene_file(tmp_path, name, False))).astype(int)
    lit = plain.max(-1) > 0
    assert lit.mean() > 0.2 and (drawn.astype(int)[lit] >= plain[lit]).all()
    assert (drawn.astype(int)[lit] - plain[lit]).mean() > 10


def _declared(text: str, ident: str) -> np.ndarray:
    """The float32 bits of `static const GLfloat IDENT[n] = {...};` (or a scalar) in a header."""
    m = re.search(rf"GLfloat {ident}(?:\[\d\])? = \{{?([^;}}]*)\}}?;", text)
    assert m, ident
    return _bits([float(x.strip().rstrip("f")) for x in m.group(1).split(",")])


def test_the_linear_header_enables_framebuffer_srgb_and_holds_the_presets():
    text, display = HEADER_LINEAR.read_text(), HEADER.read_text()
    assert "glEnable(GL_FRAMEBUFFER_SRGB);" in text
    assert "#define GL_FRAMEBUFFER_SRGB 0x8DB9" in text
    assert "GL_SRGB8_ALPHA8" in text and "sRGB-capable" in text   # what the framebuffer needs
    assert "GL_FRAMEBUFFER_SRGB" not in display and "PBR_LINEAR" not in display
    raw = _raw()
    for name in LINEAR:
        assert f"CALIB_{name.upper()}" in text
        for f in VALUES:
            assert np.array_equal(_declared(text, f"{name.upper()}_{f.upper()}"),
                                  _bits(raw[name][f])), (name, f)


def test_a_scene_using_a_linear_preset_exports_the_enable(tmp_path):
    header = dumps(build_table(_scene_file(tmp_path, "pbr_linear_masonry", True)), "c")
    assert "glEnable(GL_FRAMEBUFFER_SRGB);" in header
    assert np.array_equal(_declared(header, "M_DIFFUSE"),
                          _bits(_raw()["pbr_linear_masonry"]["diffuse"]))


def test_calib_check_scores_a_linear_preset_in_linear_light():
    """`calib check model/presets_measured.toml` places pbr_linear_masonry on its reference
    with framebuffer_srgb, and its held-out score is the one its fit recorded (within 0.05:
    the fit left out the few pixels no lighting explains)."""
    from calib.check.rerun import score_targets
    from calib.check.subjects import subjects
    from calib.check.thresholds import Thresholds

    found = {s.label: s for s in subjects(PRESETS)}
    assert found["pbr_linear_masonry"].scene.framebuffer_srgb
    assert not found["pbr_masonry"].scene.framebuffer_srgb
    views, _ = score_targets(found["pbr_linear_masonry"].scene, "pbr_linear_masonry",
                             Thresholds())
    held = [v for v in views if "held out" in v.name]
    assert len(held) == 2
    pooled = (sum(v.errors["delta_e_mean"] * v.errors["pixels"] for v in held)
              / sum(v.errors["pixels"] for v in held))
    recorded = preset_entry("materials", "pbr_linear_masonry")["provenance"]
    assert abs(pooled - recorded["delta_e_held_out_views"]) < 0.05
