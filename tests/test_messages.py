"""What `calib fit` prints says what happened: both solvers when LM ran out of steps, no
advice that contradicts itself, tied names that keep the table aligned, small values that can
be read, and nothing at all on stdout under --quiet."""

import json
from types import SimpleNamespace

import calib.cli
from calib.results.text import number, parameter_lines, solver_line


def test_lm_at_its_step_limit_then_l_bfgs_b_says_both():
    sol = SimpleNamespace(solver="lm", status="successful", steps=216, compile_s=1.0, run_s=2.0,
                          stages=["lm: nonlinear_max_steps_reached after 200 steps",
                                  "l-bfgs-b (bounds as they are): successful after 16 steps"])
    line = solver_line(sol)
    assert "(216 steps in all)" in line
    assert line.startswith("solver lm: stopped at its step limit after 200 steps; then "
                           "l-bfgs-b (bounds as they are): successful after 16 steps")
    assert "successful after 216" not in line
    one = SimpleNamespace(**{**vars(sol), "stages": ["lm: successful after 12 steps"], "steps": 12})
    assert solver_line(one).startswith("solver lm: successful after 12 steps")


def test_small_values_are_readable():
    assert number(1e-30) == "1e-30" and number(0.0) == "0.0000" and number(0.5) == "0.5000"
    assert number(2.5e-5) == "2.5e-05" and number(128.0) == "128.0000"


def test_a_tie_of_many_views_keeps_the_table_aligned():
    paths = [f"views[{i}].exposure" for i in range(6)]
    rep = {"parameters": {
        "tie(" + ", ".join(paths) + ")": {"paths": paths, "value": [8.0], "stderr": [0.1],
                                          "ci_low": [7.8], "ci_high": [8.2],
                                          "identified": [True]},
        "materials.steel.diffuse": {"paths": ["materials.steel.diffuse"],
                                    "value": [0.1, 0.2, 1e-30], "stderr": [0.01, 0.01, None],
                                    "ci_low": [0.08, 0.18, None], "ci_high": [0.12, 0.22, None],
                                    "identified": [True, True, False]}}}
    lines = parameter_lines(rep).splitlines()
    assert lines[1].startswith("views[*].exposure (6 tied) ")
    assert all(len(line) < 90 for line in lines)
    width = len("materials.steel.diffuse[r]")          # the longest name sets the column
    assert [line[width + 1:width + 11].strip() for line in lines] == \
        ["value", "8.0000", "0.1000", "0.2000", "1e-30"], lines
    assert "not identified" in lines[-1]


def test_quiet_prints_nothing_on_stdout(small_fit, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("CALIB_CACHE", "off")
    rep = tmp_path / "r.json"
    code = calib.cli.main(["fit", str(small_fit), "-o", str(tmp_path / "f.toml"), "--report",
                           str(rep), "--quiet", "--free", "materials.*.diffuse"])
    out, err = capsys.readouterr()
    assert code == 0 and out == "" and (tmp_path / "f.toml").is_file(), err
    assert json.loads(rep.read_text())["solver"]["success"]
    code = calib.cli.main(["fit", str(small_fit), "-o", str(tmp_path / "g.toml"),
                           "--free", "materials.*.diffuse"])
    out, _ = capsys.readouterr()
    assert code == 0 and "95% interval" in out and "rounded to 8 bits" in out
