"""The pytest plugin (entry point `pytest11`, installed with the package): goldens kept
beside the test module, as pytest-regressions lays them out.

    def test_masonry(calib_regression):
        calib_regression.check_fit("scenes/masonry.toml", free=["materials.*.diffuse"])
        calib_regression.check_render(image, name="front")

A test in tests/test_lighting.py keeps its goldens in tests/test_lighting/: `<test>.golden.toml`
(a fitted scene file, or its [fit] table alone for a scene with no file) and
`<test>[.<name>].golden.png`. A missing golden is created and its test fails, saying so;
`--calib-regen` rewrites the goldens of the checks that fail (they still fail),
`--calib-regen-all` rewrites every golden checked (those tests pass).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest


def pytest_addoption(parser):
    group = parser.getgroup("calib", "calib regression goldens")
    group.addoption("--calib-regen", action="store_true",
                    help="rewrite the goldens of failing calib_regression checks (they still fail)")
    group.addoption("--calib-regen-all", action="store_true",
                    help="rewrite every golden a calib_regression check reads (and pass)")


class Regression:
    """The `calib_regression` fixture: `check_fit` and `check_render` against goldens in
    `folder` (the test module's path without .py), named after `test`."""

    def __init__(self, folder: Path, test: str, regen: bool, regen_all: bool, artifacts: Path):
        self.folder, self.test = folder, test
        self.regen, self.regen_all, self.artifacts = regen, regen_all, artifacts

    def _path(self, name: str | None, suffix: str) -> Path:
        stem = self.test if name is None else f"{self.test}.{name}"
        return self.folder / f"{re.sub(r'[^0-9A-Za-z_.-]+', '_', stem).strip('_')}{suffix}"

    def _settle(self, path: Path, write, failure: str | None) -> None:
        """Write the golden and fail or pass as the module docstring says."""
        if not path.exists():
            write()
            pytest.fail(f"{path}: no golden yet; created it from this run (check it, commit "
                        "it, and run again)", pytrace=False)
        if self.regen_all or (failure is not None and self.regen):
            write()
            if failure is not None and not self.regen_all:
                pytest.fail(f"{path}: rewritten by --calib-regen; it failed:\n{failure}",
                            pytrace=False)
            return
        if failure is not None:
            raise AssertionError(f"{path}:\n{failure}")

    def check_fit(self, scene, free=None, tie=(), *, name: str | None = None, tolerances=None,
                  alpha: float = 0.05, mode: str = "both", **fit_options):
        """Fit `scene` (a Scene or a scene file path; calib.fit.fit's options) and compare it
        with its golden (calib.check.compare). Returns the Fit."""
        from model import load_scene

        from ..fit import fit
        from ..problem.params import DEFAULT_FREE
        from ..results.record import fitted_scene_text, report
        from ..tables.io import atomic_write
        from ..tables.numbers import toml_text
        from ..tables.record import fit_table, report_record
        from .compare import compare

        scene = load_scene(scene) if isinstance(scene, (str, Path)) else scene
        result = fit(scene, DEFAULT_FREE if free is None else free, tie, **fit_options)
        path = self._path(name, ".golden.toml")

        def write():
            path.parent.mkdir(parents=True, exist_ok=True)
            text = (fitted_scene_text(result, path) if scene.path is not None else
                    toml_text({"fit": fit_table(report(result), "<in memory>")}))
            atomic_write(path, text)

        failure = None
        if path.exists():
            c = compare(path, report_record(report(result), f"fit in {self.test}"),
                        tolerances=tolerances, alpha=alpha, mode=mode)
            failure = None if c.ok and result.success else c.text()
        self._settle(path, write, failure)
        return result

    def check_render(self, image, *, name: str | None = None, counted=None, thresholds=None):
        """Compare an (H, W, 3) render (uint8, or float display values) with its golden PNG
        (calib.testing.assert_images_match); failing views' images go to the test's tmp_path."""
        import numpy as np

        from ..tables.io import write_png
        from ..testing import assert_images_match
        from .images import display

        path = self._path(name, ".golden.png")

        def write():
            path.parent.mkdir(parents=True, exist_ok=True)
            write_png(path, np.rint(display(image) * 255).astype(np.uint8))

        failure = None
        if path.exists():
            try:
                assert_images_match(image, path, counted, thresholds, self.artifacts,
                                    name=path.stem)
            except AssertionError as e:
                failure = str(e)
        self._settle(path, write, failure)


@pytest.fixture
def calib_regression(request, tmp_path) -> Regression:
    """Goldens for `check_fit` and `check_render` beside the test module."""
    module = Path(request.node.path)
    return Regression(module.with_suffix(""), request.node.name,
                      request.config.getoption("calib_regen"),
                      request.config.getoption("calib_regen_all"), tmp_path / "artifacts")
