"""The untextured twins of the textured reference folders (examples/references/masonry_plain,
concrete_plain, wood_plain): each is its textured folder in every respect but for the
albedo, one constant, the mean of the texture the textured render uses, so that a fit of
the twin compares like with like. (Their 16-bit targets, masks on the GL mesh and exposure
rule are checked with every folder's in test_references_render.py.)
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
REFS = ROOT / "examples" / "references"
sys.path.insert(0, str(ROOT / "experiments"))
INDEX = json.loads((REFS / "references.json").read_text())["folders"]
TWINS = ("masonry_plain", "concrete_plain", "wood_plain")


def test_the_twins_are_derived_from_their_textured_folders():
    """Three twins, one per textured material, each FOLDERS entry its original's but for the
    reference material (the GL material and its thesis preset stay the original's), the
    material its original's coat with a constant albedo; not among the six materials the
    preset library and the splits fit."""
    import preset_library
    import reference_folders as folders
    import reference_materials as rm

    assert rm.TWINS == TWINS and set(TWINS) <= set(folders.FOLDERS) and set(TWINS) <= set(INDEX)
    assert set(TWINS).isdisjoint(set(folders.TRIO_MATERIALS) | set(preset_library.MATERIALS))
    for twin in TWINS:
        original = folders.FOLDERS[twin]["twin_of"]
        assert twin == original + "_plain" and "albedo" in rm.MATERIALS[original]
        assert folders.FOLDERS[twin] == {**folders.FOLDERS[original], "twin_of": original,
                                         "materials": {original: twin}}
        m, o = rm.material(twin), rm.MATERIALS[original]
        assert {k: v for k, v in m.items() if k not in ("albedo", "sources")} == \
            {k: v for k, v in o.items() if k not in ("albedo", "sources")}
        assert set(m["albedo"]) == {"constant", "twin_of"} and m["albedo"]["twin_of"] == original
        assert m["sources"][1:] == o["sources"] and "untextured twin" in m["sources"][0]


@pytest.mark.parametrize("twin", TWINS)
def test_a_twins_scene_file_is_its_originals_but_for_folder_and_exposure(twin):
    """The committed scene.toml of a twin is its original's, line for line, but for the
    header's folder name and the views' exposure (each folder has its own by the rule); the
    GL material name, preset, objects, views, masks' names and lights are the same."""
    original = INDEX[twin]["twin_of"]
    ours, theirs = ((REFS / n / "scene.toml").read_text().splitlines() for n in (twin, original))
    assert len(ours) == len(theirs)
    differ = [(a, b) for a, b in zip(ours, theirs) if a != b]
    assert differ[0] == (theirs[0].replace(f"folder {original!r}", f"folder {twin!r}"),
                         theirs[0])
    assert all(re.fullmatch(r"exposure = \S+", a) and re.fullmatch(r"exposure = \S+", b)
               for a, b in differ[1:])
    assert f"[materials.{original}]" in ours and f'material = "{original}"' in ours


@pytest.mark.parametrize("twin", TWINS)
def test_a_twins_albedo_is_its_originals_texture_mean_as_rendered(twin):
    """references.json records the twin's original and albedo (linear RGB, in the folder
    entry, its material entry and its first source); that albedo is the mean of the
    texture the textured folder was rendered with (albedo_texture prefiltered for the
    folder's pixel footprint, as bsdf makes it, to the 1e-6 it is rounded to), and for the
    photographs the measured mean that albedo_texture scales them to."""
    import reference_materials as rm
    import references as refs

    entry = INDEX[twin]
    original = entry["twin_of"]
    ((gl, material),) = entry["materials"].items()
    assert gl == original and material["gl_preset"] == INDEX[original]["materials"][gl][
        "gl_preset"] and material["reference"] == twin
    assert material["albedo"] == dict(constant=entry["albedo"], twin_of=original)
    assert str(entry["albedo"]) in material["sources"][0]
    assert {k: v for k, v in material.items() if k not in ("reference", "gl_preset")} == \
        rm.material(twin)
    spec = rm.MATERIALS[original]["albedo"]
    rendered = rm.albedo_texture(spec, refs.footprint(original, json.loads(
        (REFS / "references.json").read_text())["size"])).astype(np.float32)
    np.testing.assert_allclose(entry["albedo"], rendered.mean(axis=(0, 1), dtype=np.float64),
                               atol=1e-6)
    if "mean" in spec:
        np.testing.assert_allclose(entry["albedo"], spec["mean"], atol=1e-6)


def radiance_and_masks(name: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per view of folder `name`, its radiance (H, W, 3), storage scale x stored / 65535,
    and its counted pixels (H, W) bool."""
    import imageio.v3 as iio

    from calib.tables.io import read_png16

    scale = INDEX[name]["storage_scale"]
    return [(scale * read_png16(REFS / name / f"view{v['view']}.png") / 65535.0,
             iio.imread(REFS / name / f"mask{v['view']}.png") > 0) for v in INDEX[name]["views"]]


@pytest.mark.parametrize("twin", TWINS)
def test_a_twin_is_as_bright_as_its_original_where_both_count(twin):
    """Same objects, lights and coat, the albedo the texture's mean: over the pixels both
    folders count, the twin's summed radiance (per channel) is its original's within 2%
    (what the texture's uneven cover of the surfaces and Monte Carlo noise leave: 0.6% on
    concrete when rendered), and no view's count of counted pixels differs by more than 5%
    (the environment-occlusion test sees the albedo: 2.3% at most when rendered)."""
    original = INDEX[twin]["twin_of"]
    ours, theirs = radiance_and_masks(twin), radiance_and_masks(original)
    both = [(a[m & n], b[m & n]) for (a, m), (b, n) in zip(ours, theirs)]
    for (_, m), (_, n) in zip(ours, theirs):
        assert abs(int(m.sum()) - int(n.sum())) <= 0.05 * n.sum(), twin
    sums = [np.sum([x.sum(0) for x, _ in both], 0), np.sum([y.sum(0) for _, y in both], 0)]
    np.testing.assert_allclose(sums[0], sums[1], rtol=0.02)
