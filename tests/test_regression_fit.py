"""Regression checks on fitted values: `calib diff`, `calib check --against`, calib.compare,
calib.testing and the pytest plugin, on one tiny fit (examples/scenes/tiny.toml: a 32x32
sphere, its diffuse, specular and shininess fitted from OpenGL's defaults to the model's
render of the true values with Gaussian noise of 2/255, quantized to 8 bits).

The truth each test checks against is known by construction: the component the test moved,
the parameter it renamed, the noise it drew."""

import json
import os
import shutil
import stat
import tomllib
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import tomli_w

from calib import compare, fit
from calib.cli import main
from calib.tables.io import write_png
from calib.testing import assert_fit_matches, record_of
from examples.scenes import doc
from model import loads_scene, render

pytest_plugins = ["pytester"]

SIGMA = 2 / 255
FREE = ["materials.paint.diffuse", "materials.paint.specular", "materials.paint.shininess"]
COMPONENTS = 7                          # diffuse and specular r, g, b; shininess
CLEAN = np.asarray(render(loads_scene(tomli_w.dumps(doc("tiny")))), np.float64)


def noisy(seed: int) -> np.ndarray:
    """The true render with fresh noise of SIGMA, as an 8-bit target stores it, (32, 32, 3)."""
    rng = np.random.default_rng(seed)
    return np.rint(np.clip(CLEAN + rng.normal(0, SIGMA, CLEAN.shape), 0, 1) * 255) / 255


@pytest.fixture(scope="module")
def tiny_job(tmp_path_factory):
    """The fitting tiny_job on disk, fitted by `calib fit`: a folder with fit.toml (the ambient
    known, the rest at OpenGL's defaults), target.png, fitted.toml and report.json."""
    d = tmp_path_factory.mktemp("tiny_job")
    write_png(d / "target.png", np.rint(noisy(0) * 255).astype(np.uint8))
    scene = doc("tiny")
    scene["materials"]["paint"] = {"ambient": scene["materials"]["paint"]["ambient"]}
    scene["views"] = [{"target": "target.png"}]
    (d / "fit.toml").write_text(tomli_w.dumps(scene))
    free = [a for f in FREE for a in ("--free", f)]
    assert main(["fit", str(d / "fit.toml"), *free, "-o", str(d / "fitted.toml"),
                 "--report", str(d / "report.json"), "--quiet"]) == 0
    return d


def _diff(capsys, *args) -> tuple[int, str, str]:
    rc = main(["diff", *map(str, args)])
    out = capsys.readouterr()
    return rc, out.out, out.err


def _edit_fit(src, dst, change) -> None:
    """Copy fitted scene `src` to `dst` with change(doc["fit"]) applied."""
    d = tomllib.loads(src.read_text())
    change(d["fit"])
    dst.write_text(tomli_w.dumps(d))


def test_the_record_holds_the_fit_options_and_provenance(tiny_job):
    fit_table = tomllib.loads((tiny_job / "fitted.toml").read_text())["fit"]
    assert fit_table["options"]["free"] == FREE and fit_table["options"]["solver"] == "lm"
    import jax

    assert fit_table["provenance"]["jax"] == jax.__version__
    assert fit_table["provenance"]["backend"] == jax.default_backend()
    assert json.loads((tiny_job / "report.json").read_text())["options"]["free"] == FREE


def test_the_same_fit_is_the_same_from_either_file_and_the_same_path(tiny_job, capsys):
    for golden, new in [("fitted.toml", "report.json"), ("report.json", "report.json"),
                        ("fitted.toml", "fitted.toml")]:
        rc, out, _ = _diff(capsys, tiny_job / golden, tiny_job / new)
        assert rc == 0, out
        assert out.splitlines()[0] == f"0 of {COMPONENTS} components drifted (beyond " \
            "tolerance and significant, Holm α = 0.05)"
        assert "tolerances (defaults): *.shininess: rtol 0.01; *: atol 0.002" in out


def test_a_color_moved_by_ten_standard_errors_drifts_and_is_named(tiny_job, tmp_path, capsys):
    moved = tmp_path / "moved.toml"
    entry = tomllib.loads((tiny_job / "fitted.toml").read_text())["fit"]["parameters"][
        "materials.paint.diffuse"]
    se = entry["stderr"][1]
    assert 10 * se > 2e-3               # 10 s.e. is beyond the default tolerance, 2e-3 ...

    def move(f):
        f["parameters"]["materials.paint.diffuse"]["value"][1] += 10 * se

    _edit_fit(tiny_job / "fitted.toml", moved, move)
    rc, out, _ = _diff(capsys, tiny_job / "fitted.toml", moved)
    assert rc == 1
    assert out.splitlines()[0].startswith(f"1 of {COMPONENTS} components drifted")
    drifted = [line for line in out.splitlines() if line.rstrip().endswith("drift")]
    assert len(drifted) == 1 and drifted[0].startswith("materials.paint.diffuse[g]")
    z = float(drifted[0].split()[-2].rstrip("*"))       # 10 s.e. over √2 s.e.: z = 7.07
    assert z == pytest.approx(10 / np.sqrt(2), rel=1e-3)
    with pytest.raises(AssertionError, match=r"materials\.paint\.diffuse\[g\].*drift"):
        assert_fit_matches(moved, tiny_job / "report.json")
    # ... and by the tolerance alone, a tolerance of 20 s.e. lets it through
    (tmp_path / "tol.toml").write_text(f'"materials.*.diffuse" = {{ atol = {20 * se} }}\n')
    assert _diff(capsys, tiny_job / "fitted.toml", moved, "--tolerances", tmp_path / "tol.toml")[0] == 0
    assert _diff(capsys, tiny_job / "fitted.toml", moved, "--mode", "stats",
                 "--tolerances", tmp_path / "tol.toml")[0] == 1


def test_junit_has_a_testcase_per_component_and_a_failure_per_drift(tiny_job, tmp_path, capsys):
    moved = tmp_path / "moved.toml"

    def move(f):
        p = f["parameters"]
        p["materials.paint.specular"]["value"][0] += 10 * p["materials.paint.specular"]["stderr"][0]
        p["materials.paint.shininess"]["value"][0] *= 1.2

    _edit_fit(tiny_job / "fitted.toml", moved, move)
    rc, out, _ = _diff(capsys, tiny_job / "report.json", moved, "--format", "junit", "-o",
                       tmp_path / "diff.xml")
    assert rc == 1 and out.startswith(f"2 of {COMPONENTS} components drifted")  # the table
    root = ET.parse(tmp_path / "diff.xml").getroot()
    cases = root.findall(".//testcase")
    assert len(cases) == COMPONENTS
    failed = sorted(c.get("name") for c in cases if c.find("failure") is not None)
    assert failed == ["materials.paint.shininess", "materials.paint.specular[r]"]
    rc, out, _ = _diff(capsys, tiny_job / "report.json", moved, "--format", "json")
    doc_ = json.loads(out)
    assert rc == 1 and not doc_["ok"] and len(doc_["rows"]) == COMPONENTS


def test_a_renamed_parameter_is_removed_and_added(tiny_job, tmp_path, capsys):
    rep = json.loads((tiny_job / "report.json").read_text())
    entry = rep["parameters"].pop("materials.paint.specular")
    entry["paths"] = ["materials.lacquer.specular"]
    rep["parameters"]["materials.lacquer.specular"] = entry
    (tmp_path / "renamed.json").write_text(json.dumps(rep))
    rc, out, _ = _diff(capsys, tiny_job / "report.json", tmp_path / "renamed.json")
    assert rc == 1
    assert out.splitlines()[0] == ("0 of 4 components drifted (beyond tolerance and "
                                   "significant, Holm α = 0.05); 3 removed; 3 added")
    rows = {line.split()[0]: line.split()[-1] for line in out.splitlines()
            if line.startswith("materials.")}
    assert {rows[f"materials.paint.specular[{c}]"] for c in "rgb"} == {"removed"}
    assert {rows[f"materials.lacquer.specular[{c}]"] for c in "rgb"} == {"added"}


def test_other_software_a_changed_target_and_free_set_are_warnings(tiny_job, tmp_path, capsys):
    rep = json.loads((tiny_job / "report.json").read_text())
    rep["provenance"]["jax"] = "0.0.1"
    rep["targets"][0]["sha256"] = "0" * 64
    rep["options"]["free"] = ["materials.*"]
    shininess = rep["parameters"]["materials.paint.shininess"]
    shininess["identified"], shininess["value"] = [False], [shininess["value"][0] * 1.5]
    (tmp_path / "other.json").write_text(json.dumps(rep))
    rc, out, _ = _diff(capsys, tiny_job / "report.json", tmp_path / "other.json")
    assert rc == 1                      # only the shininess, by its tolerance alone
    assert "warning: provenance: jax" in out and "0.0.1 (new)" in out
    assert "warning: target target.png changed" in out
    assert "warning: a different fit: free = " in out
    line = next(x for x in out.splitlines() if x.startswith("materials.paint.shininess"))
    assert "drift  (tolerance only: not identified (new))" in line


def test_trouble_is_exit_2_and_one_line(tiny_job, tmp_path, capsys):
    text = (tiny_job / "report.json").read_text()
    (tmp_path / "cut.json").write_text(text[: len(text) // 2])
    (tmp_path / "neg.toml").write_text('"materials.*.diffuse" = { rtol = -0.1 }\n')
    for args, words in [((tiny_job / "fitted.toml", tmp_path / "cut.json"), ("cut.json", "REPORT")),
                        ((tiny_job / "fitted.toml", tiny_job / "fitted.toml", "--tolerances",
                          tmp_path / "neg.toml"), ("neg.toml", "rtol", "≥ 0")),
                        ((tiny_job / "fitted.toml", tiny_job / "fit.toml"), ("fit.toml", "[fit]"))]:
        rc, out, err = _diff(capsys, *args)
        assert rc == 2 and out == "" and len(err.strip().splitlines()) == 1, err
        assert err.startswith("calib diff: error:") and all(w in err for w in words), err
    for alpha in ("0", "1.5"):
        rc, _, err = _diff(capsys, tiny_job / "fitted.toml", tiny_job / "fitted.toml", "--alpha", alpha)
        assert rc == 2 and "(0, 1)" in err and len(err.strip().splitlines()) == 1
    with pytest.raises(ValueError, match=r"alpha"):
        compare(tiny_job / "fitted.toml", tiny_job / "fitted.toml", alpha=1.0)


def test_a_tolerance_pattern_that_matches_nothing_is_a_warning(tiny_job, tmp_path, capsys):
    (tmp_path / "tol.toml").write_text('"materials.steel.*" = { atol = 0.01 }\n'
                                       '"*" = { atol = 1e-3 }\n')
    rc, out, _ = _diff(capsys, tiny_job / "fitted.toml", tiny_job / "report.json", "--tolerances",
                       tmp_path / "tol.toml")
    assert rc == 0
    assert "warning: tolerance pattern 'materials.steel.*'" in out and "matches no parameter" in out
    assert "'*'" not in out.split("tolerances from")[0]


def test_refits_with_fresh_noise_rarely_raise_a_false_alarm(tiny_job):
    """The false-alarm rate: 20 re-fits of the same scene to targets with fresh noise of the
    same level (seeds 1..20), each compared with the fit of seed 0. Holm's correction keeps
    the family-wise rate at α = 0.05 if the standard errors are right, so at least 18 of 20
    must pass, with the default tolerances and by the statistics alone (mode "stats")."""
    from calib.check.rerun import fit_options

    scene = loads_scene((tiny_job / "fit.toml").read_text(), tiny_job)
    options = {**fit_options(record_of_file(tiny_job)["options"], tiny_job), "profile": False,
               "outliers": False}
    golden = record_of(fit(scene, targets=[noisy(0)], **options))
    passed = {"both": 0, "stats": 0}
    for seed in range(1, 21):
        new = record_of(fit(scene, targets=[noisy(seed)], **options))
        for mode in passed:
            passed[mode] += compare(golden, new, mode=mode).ok
    assert passed["both"] >= 18 and passed["stats"] >= 18, passed


def record_of_file(tiny_job):
    from calib.tables.record import read_record

    return read_record(tiny_job / "report.json")


def test_check_refits_with_the_golden_options_and_updates_only_when_asked(tiny_job, tmp_path, capsys):
    scene = tiny_job / "fit.toml"
    assert main(["check", str(scene), "--against", str(tiny_job / "fitted.toml")]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"0 of {COMPONENTS} components drifted")
    moved = tmp_path / "golden.toml"

    def move(f):
        f["parameters"]["materials.paint.diffuse"]["value"][0] += 0.05

    _edit_fit(tiny_job / "fitted.toml", moved, move)
    shutil.copy(tiny_job / "target.png", tmp_path / "target.png")
    before = moved.read_text()
    assert main(["check", str(scene), "--against", str(moved)]) == 1
    assert "materials.paint.diffuse[r]" in capsys.readouterr().out
    assert moved.read_text() == before                      # never rewritten by default
    os.chmod(moved, stat.S_IRUSR)
    try:
        assert main(["check", str(scene), "--against", str(moved), "--update"]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "read-only" in err and str(moved) in err
        assert moved.read_text() == before
    finally:
        os.chmod(moved, stat.S_IRUSR | stat.S_IWUSR)
    assert main(["check", str(scene), "--against", str(moved), "--update"]) == 0
    assert main(["diff", str(tiny_job / "fitted.toml"), str(moved)]) == 0
    # the updated golden is a fitted scene file with the same options
    assert tomllib.loads(moved.read_text())["fit"]["options"]["free"] == FREE


PLUGIN_TEST = """
from model import load_scene, render

def test_tiny(calib_regression):
    fit = calib_regression.check_fit(load_scene({scene!r}), free={free!r}, profile=False)
    calib_regression.check_render(render(fit.scene.with_materials(
        fit.state.lighting.materials)), name="front")
"""


def test_the_pytest_plugin_keeps_goldens_beside_the_test(tiny_job, pytester):
    pytester.makepyfile(test_tiny=PLUGIN_TEST.format(scene=str(tiny_job / "fit.toml"), free=FREE))
    golden = pytester.path / "test_tiny" / "test_tiny.golden.toml"
    frame = pytester.path / "test_tiny" / "test_tiny.front.golden.png"
    for missing in (golden, frame):                 # each missing golden: created, failed
        first = pytester.runpytest_inprocess("-p", "no:cacheprovider")
        first.assert_outcomes(failed=1)
        assert f"{missing}: no golden yet; created it" in first.stdout.str()
        assert missing.is_file()
    pytester.runpytest_inprocess().assert_outcomes(passed=1)
    import imageio.v3 as iio

    stored = iio.imread(frame)
    write_png(frame, np.clip(stored.astype(int) + 12, 0, 255).astype(np.uint8))
    brighter = pytester.runpytest_inprocess()
    brighter.assert_outcomes(failed=1)
    assert "test_tiny.front.golden: ΔE00 mean" in brighter.stdout.str()
    write_png(frame, stored)
    d = tomllib.loads(golden.read_text())
    d["fit"]["parameters"]["materials.paint.specular"]["value"][2] += 0.1
    golden.write_text(tomli_w.dumps(d))
    regen = pytester.runpytest_inprocess("--calib-regen")       # the failure, rewritten
    regen.assert_outcomes(failed=1)
    assert "rewritten by --calib-regen" in regen.stdout.str()
    assert "materials.paint.specular[b]" in regen.stdout.str()
    assert tomllib.loads(golden.read_text()) != d
    pytester.runpytest_inprocess().assert_outcomes(passed=1)
    pytester.runpytest_inprocess("--calib-regen-all").assert_outcomes(passed=1)
