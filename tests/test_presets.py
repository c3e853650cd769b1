"""The thesis presets as data (model/presets.toml), exported exactly as the seed sets them."""

from __future__ import annotations

import csv
import tomllib

import numpy as np
import pytest

from calib.tables import build_table, dumps, export, load_table
from calib.tables.numbers import f32_repr
from calib.tables.presets import (PresetError, as_float32, from_values,
                           light_model_preset, material_preset, materials_from_table,
                           preset_names, rig_preset, values)
from model import load_scene
from model.fields import FIELDS
from model.presets import PRESET_FILES

PRESETS_FILE = PRESET_FILES[0]  # the thesis' presets

THESIS = ("masonry", "concrete", "aluminum", "wood", "steel")
# A few constants as the seed's section 3.3.3 prints them (its C initializers, verbatim).
SEED = {
    ("masonry", "ambient"): (0.2125, 0.1275, 0.054, 1.0),
    ("masonry", "diffuse"): (0.614, 0.4284, 0.38144, 1.0),
    ("masonry", "specular"): (0.493548, 0.41906, 0.466721, 1.0),
    ("masonry", "shininess"): 10.0,
    ("aluminum", "specular"): (0.7, 0.7, 0.8, 1.0),
    ("aluminum", "shininess"): 128.0,
    ("steel", "diffuse"): (0.5, 0.1, 0.1, 1.0),
    ("steel", "shininess"): 80.0,
    ("wood", "ambient"): (0.6, 0.5, 0.1, 1.0),
    ("concrete", "specular"): (0.0, 0.0, 0.0, 1.0),
}


def _bits(x) -> np.ndarray:
    return np.asarray(x, np.float32).reshape(-1).view(np.uint32)


def _raw() -> dict:
    """model/presets.toml, read independently of calib.presets."""
    with open(PRESETS_FILE, "rb") as f:
        return tomllib.load(f)


def _preset_scene(tmp_path):
    text = ["[light_model]\npreset = \"thesis\"\n", "[rig]\npreset = \"thesis\"\n",
            "[camera]\neye = [3.0, 2.0, 4.0]\ncenter = [0.0, 0.0, 0.0]\nfar = 100.0\n",
            "[viewport]\nwidth = 32\nheight = 32\n"]
    text += [f"[materials.{m}]\npreset = \"{m}\"\n" for m in THESIS]
    text += ["[[objects]]\nmesh = \"sphere\"\nmaterial = \"masonry\"\n"
             "params = { segments = 12, rings = 6 }\n"]
    path = tmp_path / "thesis.toml"
    path.write_text("\n".join(text))
    return path


def test_preset_names_and_unknown_names():
    """The thesis' five first, as its file lists them, then the measured library's."""
    assert preset_names()[:5] == THESIS == tuple(_raw()["materials"])
    measured = preset_names()[5:]
    assert measured and all(name.startswith("pbr_") for name in measured)
    assert preset_names("rigs") == ("thesis", "pbr_fitted", "pbr_linear_fitted")
    assert preset_names("light_models") == ("thesis",)
    with pytest.raises(PresetError, match="'marble'.*masonry, concrete, aluminum, wood, steel"):
        material_preset("marble")
    with pytest.raises(PresetError, match="valid kinds"):
        preset_names("textures")
    with pytest.raises(PresetError, match="rig preset 'x'.*thesis"):
        rig_preset("x")


@pytest.mark.parametrize("name", THESIS)
def test_material_presets_are_the_preset_file_and_the_seed(name):
    m, raw = material_preset(name), _raw()["materials"][name]
    for f in FIELDS["material"]:
        want = raw.get(f.name, [0.0, 0.0, 0.0, 1.0])   # the thesis never sets emission
        assert np.array_equal(_bits(getattr(m, f.name)), _bits(want)), f.name
    assert m.back is None
    for (mat, key), want in SEED.items():
        if mat == name:
            assert np.array_equal(_bits(getattr(m, key)), _bits(want)), key


def test_rig_and_light_model_presets():
    rig, raw = rig_preset("thesis"), _raw()["rigs"]["thesis"]
    for key, want in raw.items():
        assert np.array_equal(_bits(getattr(rig, key)), _bits(want)), key
    assert rig.attenuation is None                  # the thesis rule from view_scale
    lm = light_model_preset("thesis")
    assert np.array_equal(_bits(lm.ambient), _bits((0.3, 0.3, 0.3, 1.0)))
    assert lm.local_viewer and lm.two_side


def test_scene_presets_export_exactly_the_seed_constants(tmp_path):
    path = _preset_scene(tmp_path)
    raw = _raw()["materials"]
    tables = [load_table(export(path, fmt, tmp_path / f"t.{fmt}")) for fmt in ("toml", "json")]
    with open(export(path, "csv", tmp_path / "t.csv"), newline="") as f:
        rows = {r["name"]: r for r in csv.DictReader(f) if r["kind"] == "material"}
    header = export(path, "c", tmp_path / "t.h").read_text()
    for name in THESIS:
        for f in FIELDS["material"]:
            want = _bits(raw[name].get(f.name, [0.0, 0.0, 0.0, 1.0]))
            for table in tables:
                assert np.array_equal(_bits(table["materials"][name][f.name]), want)
            assert np.array_equal(_bits([float(rows[name][c]) for c in f.columns()]), want)
            # the header spells each constant as the preset file (and the seed) does
            seed = np.atleast_1d(raw[name].get(f.name, [0.0, 0.0, 0.0, 1.0]))
            lits = ", ".join(f"{x}f" for x in seed)
            decl = f"{name.upper()}_{f.name.upper()}"
            assert (f"{decl}[4] = {{ {lits} }};" if f.components else f"{decl} = {lits};") in header
            call = "glMaterialfv" if f.components else "glMaterialf"
            assert f"{call}(face, {f.gl}, {decl});" in header
    assert "MASONRY_DIFFUSE[4] = { 0.614f, 0.4284f, 0.38144f, 1.0f };" in header
    assert "STEEL_SHININESS = 80.0f;" in header
    rebuilt = materials_from_table(tables[0])
    for name in THESIS:
        for f in FIELDS["material"]:
            assert np.array_equal(_bits(getattr(rebuilt[name], f.name)),
                                  _bits(getattr(material_preset(name), f.name)))
    lm = tables[1]["light_model"]
    assert np.array_equal(_bits(lm["ambient"]), _bits((0.3, 0.3, 0.3, 1.0))) and lm["two_side"]
    assert tables[0]["rig"]["factors"].tolist() == pytest.approx([1.05, 1.05, 0.85])


def test_presets_render_as_the_seed_numbers(tmp_path, gl):
    """Through real OpenGL, a scene naming the preset renders bit for bit as one spelling out
    the seed's numbers."""
    path = _preset_scene(tmp_path)
    literal = path.read_text().replace('[materials.masonry]\npreset = "masonry"',
                                       "[materials.masonry]\n"
                                       "ambient = [0.2125, 0.1275, 0.054, 1.0]\n"
                                       "diffuse = [0.614, 0.4284, 0.38144, 1.0]\n"
                                       "specular = [0.493548, 0.41906, 0.466721, 1.0]\n"
                                       "shininess = 10.0")
    lpath = tmp_path / "literal.toml"
    lpath.write_text(literal)
    a, b = gl(load_scene(path)), gl(load_scene(lpath))
    assert np.array_equal(a, b) and a.max() > 25


def test_f32_repr_is_shortest_and_round_trips():
    rng = np.random.default_rng(1)
    x = rng.integers(0, 2**32, 20000, dtype=np.uint64).astype(np.uint32).view(np.float32)
    x = np.concatenate([x[np.isfinite(x)], np.float32([0.614, 1.0, -0.0, 1e-7, 3e38])])
    with np.printoptions(legacy="1.13"):            # as colour-science sets it: 8 digits
        for v in x:
            s = f32_repr(v)
            assert np.float32(float(s)).view(np.uint32) == v.view(np.uint32), s
            assert "." in s                          # a valid C float literal with an 'f'
        assert f32_repr(np.uint32(3215143732).view(np.float32)) == "-1.2750001"
    assert f32_repr(0.614) == "0.614" and f32_repr(2) == "2.0" and f32_repr(1e-7) == "1.0e-07"


def test_values_round_trip_and_shape_errors():
    m = material_preset("steel")
    d = values(m, "material")
    assert d["shininess"] == 80.0 and d["diffuse"] == [0.5, 0.1, 0.1, 1.0]
    back = from_values({**d, "back": values(material_preset("wood"), "material")}, "material")
    assert np.array_equal(_bits(back.back.ambient), _bits(material_preset("wood").ambient))
    assert as_float32(d, "material")["diffuse"].dtype == np.float32
    with pytest.raises(ValueError, match="diffuse.*4 number"):
        as_float32({**d, "diffuse": [0.5, 0.1]}, "material")
    light = from_values({"position": [1.0, 2.0, 3.0, 0.0], "frame": "world"}, "light", index=3)
    assert light.frame == "world" and float(light.diffuse[0]) == 0.0   # GL_LIGHT3's default


def test_preset_table_dumps_in_every_format(tmp_path):
    table = build_table(_preset_scene(tmp_path))
    for fmt in ("c", "toml", "json", "csv", "md"):
        text = dumps(table, fmt)
        assert "masonry" in text.lower() and "0.38144" in text
