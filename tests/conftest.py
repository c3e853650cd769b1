"""Shared test setup: float64 available, real OpenGL (Mesa through OSMesa) required, property
tests reproducible, and one compilation cache for the whole session.

- In CI (CI=true) a missing OSMesa is a failure, not a skip: the oracle tests are the truth.
- Hypothesis runs the "ci" profile unless HYPOTHESIS_PROFILE says otherwise: derandomized and
  without the example database, so a test run passes or fails the same way on every machine
  (never by the luck of a draw). The wider random exploration is
  `HYPOTHESIS_PROFILE=explore STRESS_FACTOR=10 python -m pytest tests/test_stress.py`
  (docs/developer.md).
- The command-line tests share one persistent compilation cache (CALIB_CACHE) for the
  session, so each program is compiled once, not in every `calib` process.
"""

import os
import tempfile
from pathlib import Path

import pytest
from hypothesis import settings

import model  # noqa: F401  (enables jax float64)

settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
settings.register_profile("explore", derandomize=False, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

_CACHE = tempfile.TemporaryDirectory(prefix="calib-test-cache-")
os.environ.setdefault("CALIB_CACHE", str(Path(_CACHE.name) / "jax"))


@pytest.fixture(scope="session")
def gl():
    """`render_gl(scene, view=0, lighting=None) -> (H, W, 3) uint8` from real OpenGL."""
    from model.opengl import available, render_gl

    try:
        available()
    except RuntimeError as e:
        if os.environ.get("CI"):
            raise
        pytest.skip(str(e))
    return render_gl


@pytest.fixture
def small_fit(tmp_path):
    """A small fitting job on disk: examples/scenes/highlight.toml at 48x48, its material at
    OpenGL's defaults, fitted to the model's 8-bit render of the original (`target.png`).
    Returns the scene file's path."""
    import tomli_w

    from calib.tables.io import write_png
    from examples.scenes import doc, scene
    from model import render, to_uint8

    d = doc("highlight")
    d["viewport"] = {"width": 48, "height": 48}
    write_png(tmp_path / "target.png", to_uint8(render(scene(d))))
    d["materials"] = {name: {} for name in d["materials"]}
    d["views"] = [{"target": "target.png"}]
    path = tmp_path / "fit.toml"
    path.write_text(tomli_w.dumps(d))
    return path
