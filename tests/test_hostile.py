"""Hostile but realistic input, generated: the `calib` command's contract for every case.

Each example mutates a valid job (a scene file, its target image and the command line of
`calib render`, `calib fit` or `calib export`): wrong types, values out of range or not
finite, aliased paths (an output onto an input), broken images, bad arguments. Whatever the
mutation, the command either exits 0 with a valid output, or exits non-zero with one line on
stderr, no traceback, no output written, no temporary file left, and every input unchanged
byte for byte. The "ci" profile (tests/conftest.py) derandomizes: 80 examples, the same on
every run.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math

import imageio.v3 as iio
import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import calib.cli
from calib.tables.io import write_png
from examples.scenes import doc, scene
from model import render, to_uint8

EXAMPLES = 80
BASE = doc("highlight")
BASE["viewport"] = {"width": 24, "height": 24}
BASE["views"] = [{"target": "target.png", "mask": "target.png", "weight": 1.0,
                  "exposure": 1.0, "encoding": "display"}]

HOSTILE_VALUES = st.sampled_from([
    "x", "", True, [], {}, [1, 2], [0.5] * 7, -1, 0, 1e308, -1e308, 1e40, 3.0e38, 1e-320,
    math.nan, math.inf, -math.inf, 2 ** 63, 200000, "scene.toml", "target.png", "../x.obj",
    {"a": 1}, [[1, 2, 3]], 129.0, 95.0, 180.0, -0.1, "linear", "display", "phong", 2.0,
    1e-20, 1e-9])
COMMANDS = st.sampled_from(["render", "fit", "export"])
ARGUMENTS = st.sampled_from([
    [], ["--view", "3"], ["--view", "-1"], ["--max-steps", "-5"], ["--max-steps", "x"],
    ["--prior-weight", "nan"], ["--prior-weight", "-1"], ["--free", "materials.**********x.diffuse"],
    ["--free", "lights[0].spot_cutoff"], ["--free", "views[0].exposure"],
    ["--free", "lights[9].diffuse"], ["--free", "materials.paint.diffuse", "--tie", "materials.*.*"],
    ["--loss", "huber"], ["--solver", "newton"], ["--format", "xml"], ["--target", "scene.toml"],
    ["--full"], ["--float32"], ["--free", "views[*].exposure", "--free", "materials.*.*"],
    ["--backend", "opengl"]])
OUTPUTS = st.sampled_from(["out", "scene.toml", "target.png", ".", "sub/out", "o" * 240])


def _paths(tree, prefix=()):
    """Every (path of keys, value) of a TOML document, tables and arrays walked."""
    items = tree.items() if isinstance(tree, dict) else enumerate(tree)
    for k, v in items:
        yield prefix + (k,), v
        if isinstance(v, (dict, list)):
            yield from _paths(v, prefix + (k,))


@st.composite
def mutated_doc(draw):
    d = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(0, 2))):
        paths = [p for p, _ in _paths(d)]
        path = draw(st.sampled_from(paths))
        parent = d
        for k in path[:-1]:
            parent = parent[k]
        action = draw(st.sampled_from(["replace", "replace", "delete", "unknown"]))
        if action == "replace":
            parent[path[-1]] = draw(HOSTILE_VALUES)
        elif action == "delete" and isinstance(parent, dict):
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent["unknwon_key"] = 1
    return d


@st.composite
def target_bytes(draw, good: bytes):
    kind = draw(st.sampled_from(["good", "good", "empty", "truncated", "small", "rgba0",
                                 "text", "jpeg", "bits1", "bits16", "alpha_mask"]))
    if kind == "good":
        return good
    if kind in ("jpeg", "bits1", "bits16", "alpha_mask"):
        return _encoded(iio.imread(good), kind)
    if kind == "empty":
        return b""
    if kind == "truncated":
        return good[: len(good) // 2]
    if kind == "text":
        return b"not an image"
    if kind == "small":
        return iio.imwrite("<bytes>", np.zeros((4, 4, 3), np.uint8), extension=".png")
    rgba = np.zeros((24, 24, 4), np.uint8)  # every pixel transparent
    return iio.imwrite("<bytes>", rgba, extension=".png")


def _encoded(img: np.ndarray, kind: str) -> bytes:
    """The image as a lossy JPEG, a 1-bit PNG, a 16-bit PNG or black RGB with it as alpha."""
    import io

    import png
    from PIL import Image

    buf = io.BytesIO()
    if kind == "jpeg":
        Image.fromarray(img).save(buf, "JPEG", quality=80)
    elif kind == "bits1":
        Image.fromarray(img.max(axis=-1) > 40).convert("1").save(buf, "PNG")
    elif kind == "alpha_mask":
        rgba = np.zeros(img.shape[:2] + (4,), np.uint8)
        rgba[..., 3] = img.max(axis=-1)
        Image.fromarray(rgba, "RGBA").save(buf, "PNG")
    else:
        h, w, _ = img.shape
        png.Writer(w, h, greyscale=False, bitdepth=16).write(
            buf, (img.astype(np.uint16) * 257).reshape(h, -1))
    return buf.getvalue()


def _snapshot(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in folder.iterdir() if p.is_file()}


@pytest.fixture(scope="module")
def good_target():
    return iio.imwrite("<bytes>", to_uint8(render(scene(BASE | {"views": []}))), extension=".png")


@settings(max_examples=EXAMPLES, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                 HealthCheck.data_too_large])
@given(data=st.data())
def test_every_mutation_keeps_the_contract(data, good_target, tmp_path_factory, monkeypatch,
                                           capsys):
    monkeypatch.setenv("CALIB_CACHE", "off")  # main() leaves the cache conftest.py set
    folder = tmp_path_factory.mktemp("job")
    (folder / "sub").mkdir()
    d = data.draw(mutated_doc(), "scene")
    try:
        text = tomli_w.dumps(d)
    except (TypeError, ValueError):   # a value TOML cannot hold (a nested None, ...)
        text = "materials = [broken"
    (folder / "scene.toml").write_text(text)
    (folder / "target.png").write_bytes(data.draw(target_bytes(good_target), "target"))
    command = data.draw(COMMANDS, "command")
    output = folder / data.draw(OUTPUTS, "output")
    existed = output.exists()
    argv = [command, str(folder / "scene.toml"), "-o", str(output)]
    argv += data.draw(ARGUMENTS, "arguments")
    if command == "fit":
        argv += ["--max-steps", "5", "--quiet", "--no-init", "--keep-outliers"]
    if command == "export" and "--format" not in argv:
        argv += ["--format", data.draw(st.sampled_from(["c", "toml", "json", "csv", "md"]))]
    argv = [str(folder / a) if a in ("scene.toml", "target.png") else a for a in argv]
    before = _snapshot(folder)
    try:
        code = calib.cli.main(argv)
    except SystemExit as e:          # argparse: a usage error
        code = e.code
    out, err = capsys.readouterr()
    after = _snapshot(folder)
    assert "Traceback" not in err and "Traceback" not in out, err
    if code == 0:
        assert output.is_file(), (argv, out)
        _valid(command, output, argv)
        for name, digest in before.items():   # the inputs are as they were
            if folder / name != output:
                assert after[name] == digest, (name, argv)
    else:
        lines = [line for line in err.splitlines() if line.strip() and ": warning: " not in line]
        assert len(lines) == 1, (argv, err)
        assert after == before, (argv, err)          # nothing written, nothing changed
        assert existed or not output.exists(), (argv, err)
    leftovers = [p.name for p in folder.rglob(".calib-*")]
    assert not leftovers, leftovers


def _valid(command: str, output, argv) -> None:
    """The output of a command that succeeded is what it claims to be."""
    from calib.tables import load_table
    from model import load_scene

    if command == "render":
        img = iio.imread(output)
        assert img.ndim == 3 and img.shape[2] == 3
    elif command == "fit":
        load_scene(output)
    elif "--format" in argv and argv[argv.index("--format") + 1] in ("toml", "json"):
        load_table(output, argv[argv.index("--format") + 1])
    else:
        assert output.stat().st_size > 0


def test_the_unmutated_job_succeeds(good_target, tmp_path, monkeypatch, capsys):
    """The base of the mutations is a valid job: each command succeeds on it."""
    monkeypatch.setenv("CALIB_CACHE", "off")  # main() leaves the cache conftest.py set
    (tmp_path / "scene.toml").write_text(tomli_w.dumps(BASE))
    (tmp_path / "target.png").write_bytes(good_target)
    for command, extra in (("render", []), ("export", ["--format", "json"]),
                           ("fit", ["--max-steps", "50", "--quiet"])):
        out = tmp_path / f"out-{command}"
        assert calib.cli.main([command, str(tmp_path / "scene.toml"), "-o", str(out), *extra]) == 0, \
            capsys.readouterr().err
        _valid(command, out, ["--format", "json"] if command == "export" else [])
    json.loads((tmp_path / "out-export").read_text())
    write_png(tmp_path / "again.png", iio.imread(tmp_path / "out-render"))
