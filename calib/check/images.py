"""A rendered view against the image it should match, as `calib check --images` and
calib.testing.assert_images_match judge it: CIEDE2000 of the 8-bit frame (what GL writes)
against the expected display values, per counted pixel, and, for a view that fails, the
expected, obtained and difference images written where CI keeps them.

    view = score("view 0", obtained, expected, counted=None, thresholds=None)  # the defaults
    view.ok, view.errors, view.failures
    write_artifacts(view, obtained, expected, folder) -> [expected, obtained, difference] paths
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import CheckError
from .thresholds import Thresholds


@dataclass
class ViewCheck:
    """One view: its `name`, `errors` {delta_e_mean, delta_e_p95, beyond (fraction of counted
    pixels beyond the pixel threshold), pixels}, the thresholds it broke (`failures`, text),
    its (H, W) ΔE00 map (`delta_e`, 0 where not counted), and the paths of the images written
    for it (`artifacts`)."""

    name: str
    errors: dict
    failures: list
    delta_e: np.ndarray
    artifacts: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.failures

    def line(self) -> str:
        e = self.errors
        verdict = "ok" if self.ok else "FAILED: " + "; ".join(self.failures)
        return (f"{self.name}: ΔE00 mean {e['delta_e_mean']:.3f}, 95th pct "
                f"{e['delta_e_p95']:.3f}, {e['beyond']:.2%} of {e['pixels']} pixels beyond: "
                f"{verdict}")


def display(image: np.ndarray) -> np.ndarray:
    """(H, W, 3) display values in [0, 1] of an 8-bit image or of float values (quantized to
    the 8-bit frame GL would write)."""
    image = np.asarray(image)
    if image.dtype == np.uint8:
        return image[..., :3] / 255.0
    return np.rint(np.clip(image[..., :3], 0.0, 1.0) * 255.0) / 255.0


def score(name: str, obtained, expected, counted=None,
          thresholds: Thresholds | None = None) -> ViewCheck:
    """Judge `obtained` against `expected` (each (H, W, 3) uint8 or float display values) over
    the `counted` (H, W) pixels (default: all)."""
    from ..results.errors import delta_e

    thresholds = thresholds or Thresholds()
    got, want = display(obtained), display(expected)
    if got.shape != want.shape:
        raise CheckError(f"{name}: the rendered image is {got.shape[1]}x{got.shape[0]}, the "
                         f"expected one {want.shape[1]}x{want.shape[0]}")
    counted = np.ones(got.shape[:2], bool) if counted is None else np.asarray(counted, bool)
    if not counted.any():
        raise CheckError(f"{name}: no pixel is counted (an empty mask)")
    # every pixel, then the counted ones: one compiled program per image size, not per mask
    de = np.where(counted, delta_e(got.reshape(-1, 3), want.reshape(-1, 3)).reshape(counted.shape), 0.0)
    errors = {"delta_e_mean": float(de[counted].mean()),
              "delta_e_p95": float(np.percentile(de[counted], 95)),
              "beyond": float(np.mean(de[counted] > thresholds.pixel)),
              "pixels": int(counted.sum())}
    return ViewCheck(name, errors, thresholds.failures(errors), de)


def _stem(name: str) -> str:
    return re.sub(r"[^0-9A-Za-z_.-]+", "_", name).strip("_") or "view"


def difference_image(view: ViewCheck, pixel: float) -> np.ndarray:
    """(H, W, 3) uint8: ΔE00 as gray (white at twice the pixel threshold), the pixels beyond
    the threshold in red."""
    scale = np.clip(view.delta_e / (2 * pixel if pixel > 0 else 1.0), 0, 1)
    out = np.repeat(scale[..., None], 3, axis=-1)
    out[view.delta_e > pixel] = (1.0, 0.0, 0.0)
    return np.rint(out * 255).astype(np.uint8)


def write_artifacts(view: ViewCheck, obtained, expected, folder,
                    thresholds: Thresholds | None = None) -> list[Path]:
    """Write `<view>.expected.png`, `<view>.obtained.png` and `<view>.diff.png` into `folder`
    (created), each atomically; their paths are also kept in `view.artifacts`."""
    from ..tables.io import write_png

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    stem = _stem(view.name)
    images = {"expected": display(expected), "obtained": display(obtained),
              "diff": difference_image(view, (thresholds or Thresholds()).pixel)}
    paths = []
    for kind, image in images.items():
        path = folder / f"{stem}.{kind}.png"
        write_png(path, image if image.dtype == np.uint8 else np.rint(image * 255).astype(np.uint8))
        paths.append(path)
    view.artifacts = paths
    return paths
