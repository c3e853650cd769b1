"""Assertions for a renderer's own test suite, in numpy.testing's manner: each raises
AssertionError whose message is the whole comparison table.

    assert_fit_matches(fit_or_path, golden, tolerances=None, alpha=0.05, mode="both")
    assert_images_match(obtained, expected, counted=None, thresholds=None, artifacts=None)

`fit_or_path`: a calib.fit.Fit, or a FITTED.toml or REPORT.json path; `golden` the same (a
path, usually); images are (H, W, 3) arrays (uint8, or float display values) or PNG paths.
The pytest plugin (calib.check.plugin, fixture `calib_regression`) keeps the goldens for you.
"""

from __future__ import annotations

from pathlib import Path

from .check import compare
from .check.images import score, write_artifacts
from .check.thresholds import Thresholds


def record_of(fit) -> dict:
    """A Fit's record in calib.tables.record.read_record's shape (what `compare` reads)."""
    from .results.record import report
    from .tables.record import report_record

    where = "fit" if fit.scene.path is None else f"fit of {fit.scene.path}"
    return report_record(report(fit), where)


def _side(x):
    return x if isinstance(x, (str, Path, dict)) else record_of(x)


def assert_fit_matches(fit_or_path, golden, tolerances=None, alpha: float = 0.05,
                       mode: str = "both"):
    """Pass when no component of `fit_or_path` drifts from `golden` (calib.check.compare);
    returns the Comparison."""
    result = compare(_side(golden), _side(fit_or_path), tolerances=tolerances, alpha=alpha,
                     mode=mode)
    if not result.ok:
        raise AssertionError(result.text())
    return result


def _image(x):
    if isinstance(x, (str, Path)):
        import imageio.v3 as iio

        return iio.imread(x)
    return x


def assert_images_match(obtained, expected, counted=None, thresholds: Thresholds | None = None,
                        artifacts=None, name: str = "image"):
    """Pass when `obtained` renders `expected` within `thresholds` (ΔE00 mean, 95th
    percentile, fraction of pixels beyond a per-pixel ΔE00; calib.check.thresholds); on
    failure the expected, obtained and difference images go to folder `artifacts` (if given)
    and the message lists them. Returns the ViewCheck."""
    thresholds = thresholds or Thresholds()
    got, want = _image(obtained), _image(expected)
    view = score(name, got, want, counted, thresholds)
    if not view.ok:
        if artifacts is not None:
            write_artifacts(view, got, want, artifacts, thresholds)
        raise AssertionError("\n".join([view.line(), thresholds.describe()]
                                       + [f"  wrote {p}" for p in view.artifacts]))
    return view
