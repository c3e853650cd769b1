"""The comparison picture of a fit: per view with a target, one row of three panels,

    target as the fit compares it | the fitted 8-bit frame | ΔE00 between them (with a scale)

The target panel is the target's display values (a linear target as sRGB(clip(exposure · L))
with its view's exposure; a display target as it is), rounded to 8 bits; the ΔE00 panel is
CIEDE2000 between the frame and those display values (as calib.results.errors measures the
fit), on one scale for every view, grey where a pixel is not counted (outside the view's mask,
or transparent in an RGBA target; pixels the fit left out as outliers are shown, since they
are what a look should find). Panels are pixel-exact (each image pixel is z × z picture
pixels, z the integer zoom that makes a panel at least 200 pixels high, at most 8), so the
picture can be read and checked as an image.

    rows = from_fit(fit)             # the fitted views of a calib.fit.Fit, and held-out ones
    rows = from_scene(scene)         # every view with a target of a (fitted) scene file
    layout = draw(rows, "compare.png")
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass

import numpy as np

from model.render import to_uint8

from ..problem.targets import FitError, load_target
from ..tables.io import atomic_write
from .errors import delta_e

MIN_HEIGHT, MAX_ZOOM = 200, 8
_MARGIN, _TITLE, _SCALE = 10, 34, 80        # picture pixels: gaps, a row's title, the scale
_UNCOUNTED = np.array([64, 64, 64], np.uint8)
_DPI = 100


@dataclass(frozen=True)
class Row:
    """One view: `view` its index in the scene, `label` (what the target is and how it is shown),
    `target` (H, W, 3) the display values the fit compares with, `frame` (H, W, 3) float the
    fitted image (as the renderer computes it), `counted` (H, W) bool the pixels that count."""

    view: int
    label: str
    target: np.ndarray
    frame: np.ndarray
    counted: np.ndarray

    @property
    def delta_e(self) -> np.ndarray:
        """(H, W) CIEDE2000 of the 8-bit frame against the target, NaN where not counted."""
        out = np.full(self.counted.shape, np.nan)
        out[self.counted] = delta_e(to_uint8(self.frame)[self.counted] / 255.0,
                                    self.target[self.counted])
        return out


def _label(scene, i: int, exposure: float) -> str:
    view = scene.views[i]
    shown = (f"linear, shown as sRGB(clip({exposure:.4g} · target))"
             if view.encoding == "linear" else "display values, shown as they are")
    return f"view {i}{' (held out)' if view.holdout else ''}: target in {shown}"


def from_fit(fit) -> list[Row]:
    """The rows of a calib.fit.Fit: each fitted view (its target as the fit compared it, at
    the fitted exposure), then each held-out view with a target."""
    problem, rows = fit.problem, []
    outliers = fit.outliers if fit.outliers is not None and fit.outliers.excluded else None
    for k, (i, target) in enumerate(zip(problem.view_ids, problem.targets)):
        exposure = problem.exposure(k, fit.state)
        counted = target.counted if outliers is None else target.counted | outliers.masks[k]
        rows.append(Row(i, _label(fit.scene, i, exposure), target.display(exposure),
                        fit.images[k], counted))
    for i, frame in fit.holdout_images.items():
        target = load_target(fit.scene, i)
        exposure = float(fit.state.views[i].exposure)
        rows.append(Row(i, _label(fit.scene, i, exposure), target.display(exposure), frame,
                        target.counted))
    return rows


def from_scene(scene, frame=None) -> list[Row]:
    """The rows of every view of `scene` (a model Scene, e.g. a fitted one) with a target, its
    exposure as the scene file gives it; `frame(scene, i)` draws view i (default: the JAX model
    in float64, compiled, as a fit draws its held-out views). FitError when no view has a
    target."""
    from ..problem.params import make_state
    from .images import view_image

    if frame is None:
        state = make_state(scene)

        def frame(s, i):
            return view_image(s, i, state)[0]
    views = [i for i, v in enumerate(scene.views) if v.target is not None]
    if not views:
        raise FitError(f"{scene.path or 'scene'}: no view has a target image, so there is "
                       "nothing to compare with; give a [[views]] target")
    rows = []
    for i in views:
        target = load_target(scene, i)
        exposure = float(scene.views[i].exposure)
        rows.append(Row(i, _label(scene, i, exposure), target.display(exposure),
                        np.asarray(frame(scene, i), np.float64), target.counted))
    return rows


def zoom(height: int) -> int:
    """Picture pixels per image pixel (each way) for images `height` pixels high."""
    return max(1, min(MAX_ZOOM, math.ceil(MIN_HEIGHT / height)))


def _scale_top(values: list[np.ndarray]) -> float:
    """The top of the ΔE00 scale: the 99th percentile over every counted pixel, rounded up to
    a whole number, at least 1."""
    counted = np.concatenate([v[np.isfinite(v)] for v in values])
    return float(max(1.0, math.ceil(np.percentile(counted, 99)))) if counted.size else 1.0


def draw(rows: list[Row], path) -> list[dict]:
    """Write the comparison picture of `rows` to PNG `path` (atomically); returns per row
    {"view", "target", "fit", "delta_e"}: each panel's (left, top, width, height) in picture
    pixels, row 0 at the top."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    h, w = rows[0].target.shape[:2]
    z = zoom(h)
    ph, pw = h * z, w * z
    width = 3 * pw + 4 * _MARGIN + _SCALE
    height = len(rows) * (_TITLE + ph) + _MARGIN
    errors = [r.delta_e for r in rows]
    norm, cmap = Normalize(0.0, _scale_top(errors)), matplotlib.colormaps["viridis"]
    fig = plt.figure(figsize=(width / _DPI, height / _DPI), dpi=_DPI, facecolor="white")
    layout = []
    for k, (row, de) in enumerate(zip(rows, errors)):
        top = k * (_TITLE + ph) + _TITLE
        colored = (cmap(norm(np.nan_to_num(de)))[..., :3] * 255).round().astype(np.uint8)
        colored[~np.isfinite(de)] = _UNCOUNTED
        box = {"view": row.view}
        panels = (("target", to_uint8(row.target)), ("fit", to_uint8(row.frame)),
                  ("delta_e", colored))
        for j, (name, img) in enumerate(panels):
            left = _MARGIN + j * (pw + _MARGIN)
            fig.figimage(np.kron(img, np.ones((z, z, 1), np.uint8)), xo=left,
                         yo=height - top - ph, origin="upper")
            box[name] = (left, top, pw, ph)
        layout.append(box)
        finite = de[np.isfinite(de)]
        stats = (f"mean {finite.mean():.2f}, 95th percentile {np.percentile(finite, 95):.2f}"
                 if finite.size else "no counted pixel")
        fig.text(_MARGIN / width, 1 - (top - 20) / height, row.label, fontsize=9)
        for j, title in enumerate(("target (as the fit compares it)", "fit (8-bit frame)",
                                   f"ΔE00: {stats}")):
            fig.text((_MARGIN + j * (pw + _MARGIN)) / width, 1 - (top - 4) / height, title,
                     fontsize=8, color="0.25")
    cax = fig.add_axes([(width - _SCALE + 8) / width, _MARGIN / height, 14 / width,
                        (height - _TITLE - _MARGIN) / height])
    fig.colorbar(ScalarMappable(norm, cmap), cax=cax).set_label("ΔE00 (grey: not counted)")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=_DPI, facecolor="white")
    plt.close(fig)
    atomic_write(path, buf.getvalue())
    return layout
