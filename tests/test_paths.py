"""Parameter paths and patterns (calib.problem.paths), and the one table of GL fields they
derive from (model.fields)."""

import time

import pytest

from calib import ParamError, PathError, Pattern, all_paths, make_state, match
from calib.problem.paths import ParamPath
from examples.scenes import scene
from model.fields import FIELDS, field


@pytest.mark.parametrize("text", ["materials.steel.diffuse", "materials.steel.back.shininess",
                                  "lights[5].position", "light_model.ambient", "rig.diffuse",
                                  "views[3].exposure", "lights[0].quadratic_attenuation"])
def test_parse_and_format_round_trip(text):
    p = ParamPath.parse(text)
    assert str(p) == text and ParamPath.parse(str(p)) == p
    assert p.field is field(p.kind, p.name)


@pytest.mark.parametrize("text", ["materials.steel", "lights[x].position", "lights[1].frame",
                                  "rig.falloff", "materials.steel.colour", "views.exposure",
                                  "light_model.local_viewer", ""])
def test_malformed_paths_name_the_forms(text):
    with pytest.raises(PathError, match="forms|no numeric field"):
        ParamPath.parse(text)


def test_every_numeric_field_has_a_path_and_nothing_else_does():
    s = scene("spot")
    paths = all_paths(make_state(s))
    names = {(p.kind, p.name) for p in paths}
    for kind in ("material", "light", "light_model", "view"):
        for f in FIELDS[kind]:
            assert ((kind, f.name) in names) == f.numeric, (kind, f.name)
    assert len(paths) == len(set(paths))


@pytest.mark.parametrize("pattern, path, hit", [
    ("materials.*.diffuse", "materials.steel.diffuse", True),
    ("materials.*.diffuse", "materials.steel.back.diffuse", False),   # * is one name only
    ("materials.st*.shininess", "materials.steel.shininess", True),
    ("materials.st*l.shininess", "materials.steel.shininess", True),
    ("materials.st*l.shininess", "materials.stl.shininess", False),   # a star takes >= 1 char
    ("materials.**.diffuse", "materials.wood.diffuse", True),         # ** is *
    ("lights[*].diffuse", "lights[12].diffuse", True),
    ("lights[*].diffuse", "lights[].diffuse", False),
    ("*", "rig.diffuse", False),
    ("rig.*", "rig.diffuse", True),
    ("materials.wood.{ambient,diffuse}", "materials.wood.ambient", True),
    ("materials.wood.{ambient,diffuse}", "materials.wood.diffuse", True),
    ("materials.wood.{ambient,diffuse}", "materials.wood.specular", False),
    ("materials.wood.{ambient,diffuse}", "materials.wood.back.ambient", False),
    ("materials.{st*,w*}.diffuse", "materials.wood.diffuse", True),
    ("materials.{st*,w*}.diffuse", "materials.masonry.diffuse", False),
    ("lights[{5,7}].diffuse", "lights[7].diffuse", True),
    ("lights[{5,7}].diffuse", "lights[6].diffuse", False),
    ("materials.(*).{ambient,diffuse}", "materials.steel.diffuse", True),
    ("materials.(*).{ambient,diffuse}", "materials.steel.shininess", False),
])
def test_pattern_semantics(pattern, path, hit):
    assert Pattern(pattern).matches(path) == hit


def test_matching_takes_time_linear_in_the_pattern():
    """A run of stars (a regex would nest quantifiers and backtrack exponentially) and a long
    pattern of many star pieces both match at once, against every path of a scene."""
    state = make_state(scene("spot"))
    for n in (10, 1000, 100_000):
        t = time.perf_counter()
        with pytest.raises(ParamError, match="matches nothing"):
            match(state, "materials." + "*" * n + "x.diffuse")
        with pytest.raises(ParamError, match="matches nothing"):
            match(state, "materials." + "a*" * n + "x.diffuse")
        assert time.perf_counter() - t < 0.5, n


def test_a_free_cutoff_of_180_is_refused():
    """180 means "no spot", not an angle: freeing it would fit a spot down to some angle."""
    from calib import select

    d = {"viewport": {"width": 16, "height": 16}, "materials": {"m": {}},
         "lights": [{"position": [0, 0, 1, 0], "frame": "eye"}],
         "objects": [{"mesh": "box", "material": "m"}]}
    with pytest.raises(ParamError, match="180 means no spot"):
        select(make_state(scene(d)), ["lights[0].spot_cutoff"])


@pytest.mark.parametrize("pattern", [
    "materials.st{eel,one}.diffuse",            # braces list whole names only
    "materials.{wood.ambient,steel}.diffuse",   # no separator inside braces
    "materials.wood.{ambient,}",                # no empty alternative
    "materials.wood.{a,{b,c}}",                 # no nesting
    "materials.wood.diffuse,ambient",           # a comma outside braces
    "materials.().diffuse", "materials.(wood.diffuse)", "materials.wood.{ambient,diffuse"])
def test_bad_alternatives_and_parentheses_are_one_line_errors(pattern):
    with pytest.raises(PathError, match="is not a name, index or glob") as e:
        Pattern(pattern)
    assert "\n" not in str(e.value) and repr(pattern) in str(e.value)


def test_a_parenthesised_segment_keys_the_matches_by_its_name():
    p = Pattern("materials.(*).{ambient,diffuse}")
    assert p.key("materials.wood.ambient") == p.key("materials.wood.diffuse") == ("wood",)
    assert p.key("materials.steel.diffuse") == ("steel",)
    assert Pattern("materials.*.diffuse").key("materials.wood.diffuse") == ()
