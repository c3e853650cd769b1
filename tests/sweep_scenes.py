"""Tiny sweeps on disk for the sweep tests: examples/scenes/highlight.toml at a few small
viewports, each with its own paint diffuse (the truth), rendered by the model as its 8-bit
target, and fitted from OpenGL's default diffuse. Every scene file is `s<i>/scene.toml`, so
the sweep names them by their folders.

    scenes, truth = write(tmp_path, 4)             # paths, {name: diffuse rgb}
    run = start_sweep(scenes, out, "--jobs", "2")  # a `calib fit` sweep as its own process
    check(out, truth)                              # every row there, and right
"""

import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SIZES = (20, 24)       # s0 at the first, the others at the second: the first fit of each size
                       # in a process takes a moment, the next ones a fraction of a second
DIFFUSE = ((0.6, 0.3, 0.2), (0.2, 0.5, 0.3), (0.3, 0.3, 0.7), (0.5, 0.5, 0.1))
OPTIONS = ("--free", "materials.*.diffuse", "--no-init", "--quiet")
CACHE = os.environ.get("CALIB_CACHE", "off")   # the session's (conftest.py), as collected:
                                               # not the `job` fixture's "off"


def write(folder: Path, n: int) -> tuple[list[Path], dict]:
    import tomli_w

    from calib.tables.io import write_png
    from examples.scenes import doc, scene
    from model import render, to_uint8

    paths, truth = [], {}
    for i in range(n):
        d = doc("highlight")
        size = SIZES[min(i, 1)]
        d["viewport"] = {"width": size, "height": size}
        d["materials"]["paint"]["diffuse"] = [*DIFFUSE[i % len(DIFFUSE)], 1.0]
        (folder / f"s{i}").mkdir()
        write_png(folder / f"s{i}" / "target.png", to_uint8(render(scene(d))))
        d["materials"]["paint"]["diffuse"] = [0.8, 0.8, 0.8, 1.0]
        d["views"] = [{"target": "target.png"}]
        paths.append(folder / f"s{i}" / "scene.toml")
        paths[-1].write_text(tomli_w.dumps(d))
        truth[f"s{i}"] = DIFFUSE[i % len(DIFFUSE)]
    return paths, truth


def start_sweep(scenes, out: Path, *extra, **popen) -> subprocess.Popen:
    """`calib fit SCENES -o OUT/ OPTIONS EXTRA` as its own process (this checkout first on the
    path, the session's compilation cache in the environment)."""
    env = {**os.environ, "CALIB_CACHE": CACHE, "PYTHONPATH": os.pathsep.join(
        [str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])}
    return subprocess.Popen([sys.executable, "-m", "calib.cli", "fit", *map(str, scenes), "-o",
                             f"{out}/", *OPTIONS, *extra], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=ROOT, **popen)


def records(out: Path) -> dict:
    """{name: record} of the fits finished so far."""
    found = {}
    for p in (out / "records").glob("*.json"):
        try:
            found[p.stem] = json.loads(p.read_text())
        except (OSError, ValueError):
            pass                     # (never half a file: atomic) but it may vanish
    return found


def wait_for(predicate, seconds: float, what: str):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        got = predicate()
        if got:
            return got
        time.sleep(0.02)
    raise AssertionError(f"timed out after {seconds} s waiting for {what}")


def check(out: Path, truth: dict, failed=()) -> list[dict]:
    """results.csv holds three rows (r, g, b) of each scene of `truth`, each the scene's own
    diffuse to 2e-3 (8-bit targets), successful, and agreeing with its FITTED.toml and
    REPORT.json; one error row for each name in `failed`. Returns the rows."""
    import tomllib

    rows = list(csv.DictReader((out / "results.csv").open()))
    names = [r["scene"] for r in rows]
    assert sorted(set(names)) == sorted([*truth, *failed]), names
    for name, rgb in truth.items():
        mine = [r for r in rows if r["scene"] == name]
        assert [r["parameter"] for r in mine] == [f"materials.paint.diffuse[{c}]" for c in "rgb"]
        assert all(r["status"] == "successful" and r["error"] == "" for r in mine), mine
        values = np.array([float(r["value"]) for r in mine])
        np.testing.assert_allclose(values, rgb, atol=2e-3, err_msg=name)
        assert all(r["identified"] == "True" and float(r["stderr"]) > 0 for r in mine)
        fitted = tomllib.loads((out / f"{name}.fitted.toml").read_text())
        np.testing.assert_allclose(fitted["materials"]["paint"]["diffuse"][:3], values, rtol=1e-6)
        rep = json.loads((out / f"{name}.report.json").read_text())
        assert rep["parameters"]["materials.paint.diffuse"]["value"] == list(values)
    for name in failed:
        (row,) = [r for r in rows if r["scene"] == name]
        assert row["status"] == "error" and row["error"] and row["value"] == "", row
    return rows
