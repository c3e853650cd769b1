"""Programs shared between scenes (calib.solve.programs): the reference folders name their
materials each its own way and count other pixels, yet their fits are one computation. A
program's key names materials by their place, and a view's triangle slots are padded to a
few sizes, so the second scene's fit compiles none of the first's programs again, and gives
what it gives compiled on its own."""

import copy

import numpy as np
import pytest

from calib import DEFAULT_FREE, fit
from calib.solve import programs
from calib.solve.least_squares import fit_program
from calib.solve.programs import bucket, canonical, material_names
from examples.scenes import at_defaults, doc, scene
from model import render, to_uint8


def _renamed(d: dict, name: str) -> dict:
    d = copy.deepcopy(d)
    d["materials"] = {name: m for m in d["materials"].values()}
    for o in d["objects"]:
        o["material"] = name
    return d


RENDER = {"smooth": {}, "srgb": {"framebuffer_srgb": True}, "phong": {"shade_model": "phong"}}


@pytest.mark.parametrize("how", sorted(RENDER))
def test_a_scene_named_otherwise_and_masked_otherwise_reuses_the_programs(how):
    """Gouraud in display values (the quadratic reduction), into an sRGB framebuffer (the
    reduction taken at each point: its pixels padded too) and per fragment (the per-pixel
    rows, padded with rows of weight 0)."""
    d = doc("highlight")
    d["viewport"] = {"width": 64, "height": 64}
    d.setdefault("render", {}).update(RENDER[how])
    target = to_uint8(render(scene(d))) / 255.0
    mask = np.ones((64, 64), bool)
    mask[:, :12] = False           # the sphere's left edge not counted: fewer triangles
    # and pixels (1774 of 1852: in one bucket, residual.pixel_slots)
    kw = dict(outliers=False, profile=False)
    programs.forget()
    first = fit(at_defaults(scene(d)), DEFAULT_FREE, targets=[target], **kw)
    held = programs.count(fit_program)
    other = at_defaults(scene(_renamed(d, "brass")))
    shared = fit(other, DEFAULT_FREE, targets=[target], masks=[mask], **kw)
    assert len(first.problem.views[0].A) == len(shared.problem.views[0].A)   # one bucket
    assert len(np.unique(first.problem.views[0].corner, axis=0)) > \
        len(np.unique(shared.problem.views[0].corner, axis=0))           # fewer triangles
    assert len(shared.problem.views[0].sel) < len(first.problem.views[0].sel)
    assert programs.count(fit_program) == held == 1
    programs.forget()
    alone = fit(other, DEFAULT_FREE, targets=[target], masks=[mask], **kw)
    np.testing.assert_array_equal(shared.values, alone.values)
    assert shared.solution.status == alone.solution.status == "successful"
    assert shared.diagnosis.labels[0].startswith("materials.brass.")


def test_only_material_names_are_canonical():
    """A key's material names become their places; a name that is also a word of the key's
    own (a field) leaves the key as it is, so no two keys of different programs meet."""
    tree = {"materials": {"b": 1, "a": 2}, "rest": 3}
    _, treedef = __import__("jax").tree_util.tree_flatten(tree)
    assert material_names(treedef) == ("a", "b")
    text = "(owner='a', name='diffuse', names=('b', 'a'), other='ab')"
    assert canonical(text, ("a", "b")) == \
        "(owner='<material 0>', name='diffuse', names=('<material 1>', '<material 0>'), " \
        "other='ab')"
    assert canonical("(owner='diffuse',)", ("diffuse",)) == "(owner='diffuse',)"
    assert [bucket(n, least=8, per_octave=4) for n in (1, 8, 9, 223, 232)] == [8, 8, 10, 256, 256]
