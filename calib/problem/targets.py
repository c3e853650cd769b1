"""What a fit compares OpenGL's frame with: target images, their encoding and exposure, and
the pixels that count.

OpenGL's 8-bit frame goes to the display as it is, so a target is compared in display values:

- encoding "display" (default): the image as shown (an sRGB PNG, a photo, a GL frame), compared
  as is; its values must lie in [0, 1].
- encoding "linear": scene-referred radiance (a 16-bit PNG, a float TIFF), brought to the
  display as sRGB(clip(exposure · L, 0, 1)); `exposure` is the view's gain (default 1), a
  parameter a fit can free (`views[N].exposure`).

Counted pixels: the view's mask (nonzero = counted, e.g. a silhouette eroded where the target is
antialiased, or a shadow mask), and, for an RGBA target, only its opaque pixels (alpha = 1).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from ..tables.io import lossy_format, read_image
from .color import linear_to_srgb


class FitError(ValueError):
    """Fitting cannot start: a bad target or mask, or nothing to fit; the message names the
    file or key and says why."""


@dataclass(frozen=True)
class Target:
    """One view's target: `values` (H, W, 3) as stored (display values, or linear radiance),
    `encoding`, `counted` (H, W) bool, and the file it came from (None for an array)."""

    values: np.ndarray
    encoding: str
    counted: np.ndarray
    source: Path | None = None
    _shown: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def display(self, exposure: float = 1.0) -> np.ndarray:
        """(H, W, 3) the display values GL's frame is compared with (read-only: computed once
        per exposure, as every stage of a fit asks for them)."""
        if self.encoding == "display":
            return self.values
        key = float(exposure)
        if key not in self._shown:
            shown = to_display(self.values, self.encoding, key, np)
            shown.setflags(write=False)
            self._shown[key] = shown
        return self._shown[key]


def to_display(values, encoding: str, exposure, xp=jnp):
    """Display values of `values` (..., 3): as they are, or sRGB(clip(exposure · values))."""
    if encoding == "display":
        return values
    clipped = xp.clip(exposure * values, 0.0, 1.0)
    return np.asarray(linear_to_srgb(clipped), np.float64) if xp is np else linear_to_srgb(clipped)


def load_target(scene, i: int, given=None, mask=None) -> Target:
    """View i's target: `given` (an (H, W, 3) array or an image path; default the view's
    `target` file) with the view's encoding, and its counted pixels (`mask`: an (H, W) array
    or image path; default the view's `mask` file)."""
    view = scene.views[i]
    where = f"views[{i}].target" if len(scene.views) > 1 else "target"
    name = scene.path or "scene"
    t = view.target if given is None else given
    if t is None:
        raise FitError(f"{name}: {where}: no target image; give --target IMG.png or a "
                          "[[views]] target")
    opaque, source = None, None
    if isinstance(t, np.ndarray):
        values = np.asarray(t, np.float64)
        if values.shape != (scene.height, scene.width, 3):
            raise FitError(f"{where}: array of shape {values.shape}; expected "
                              f"({scene.height}, {scene.width}, 3)")
        if not np.all(np.isfinite(values)):
            raise FitError(f"{where}: holds non-finite values (NaN or inf)")
    else:
        source = Path(t)
        try:
            img = read_image(source, scene.width, scene.height, "target")
        except ValueError as e:
            raise FitError(str(e)) from None
        values = img.rgb
        if view.encoding == "linear" and not img.floating and img.bits < 16:
            raise FitError(f"{source}: an {img.bits}-bit image as a linear target "
                           f"(views[{i}].encoding = \"linear\"): 8 bits cannot hold "
                           "scene-referred radiance (an 8-bit file is a display image: an sRGB "
                           "copy, a photo); give the 16-bit or float file, or encoding = "
                           "\"display\"")
        _warn_if_lossy(source)
        opaque = None if img.alpha is None else img.alpha >= 1.0
        if opaque is not None and not opaque.any():
            raise FitError(f"{source}: every pixel of the RGBA target is transparent "
                              "(alpha < 1): nothing to fit")
    slack = 1e-6  # a float image in [0, 1] that went through float32
    if view.encoding == "display" and (values.min() < -slack or values.max() > 1 + slack):
        raise FitError(f"{source or where}: values in [{values.min():.4g}, "
                          f"{values.max():.4g}], outside the display range [0, 1]; a "
                          "scene-referred (linear) image needs encoding = \"linear\" in its "
                          f"[[views]] entry (views[{i}].encoding)")
    if view.encoding == "linear" and values.min() < 0:
        raise FitError(f"{source or where}: negative radiance {values.min():.4g}; a linear "
                          "target holds values >= 0")
    counted = load_mask(scene, i, mask)
    if opaque is not None:
        counted = opaque if counted is None else counted & opaque
    if counted is None:
        counted = np.ones((scene.height, scene.width), bool)
    return Target(values, view.encoding, counted, source)


def _warn_if_lossy(source: Path) -> None:
    """A FitWarning naming a lossy target file: what its intervals then mean."""
    from .problem import FitWarning

    kind = lossy_format(source)
    if kind is not None:
        warnings.warn(f"{source}: a lossy {kind} target: its block artifacts are errors that "
                      "neighboring pixels share and that do not average out, so the 95% "
                      "intervals, which assume independent pixel errors, are too narrow and "
                      "often miss the truth; for a JPEG the fit's intervals therefore come "
                      "from running the codec again at the fit (docs/fitting.md, lossy "
                      "targets), other lossy formats keep them as they are; a lossless PNG "
                      "or TIFF avoids both", FitWarning, stacklevel=4)


def load_mask(scene, i: int, given=None) -> np.ndarray | None:
    """View i's mask as (H, W) bool (nonzero = counted), or None for every pixel."""
    m = scene.views[i].mask if given is None else given
    if m is None:
        return None
    where = f"{scene.path or 'scene'}: views[{i}].mask"
    if not isinstance(m, np.ndarray):
        where = f"{m} (views[{i}].mask)"
        try:
            m = mask_of(read_image(m, scene.width, scene.height, "mask"))
        except ValueError as e:
            raise FitError(str(e)) from None
    m = np.asarray(m)
    if m.shape != (scene.height, scene.width):
        raise FitError(f"{where}: shape {m.shape}; expected ({scene.height}, {scene.width})")
    m = m > 0
    if not m.any():
        raise FitError(f"{where}: the mask counts no pixel (every value is zero)")
    return m


def mask_of(img) -> np.ndarray:
    """(H, W) the counted pixels of a mask image (nonzero = counted): its gray or color
    values; with an alpha channel, the alpha where the colors are one value everywhere (a
    mask held in the alpha channel), else pixels both nonzero and not transparent."""
    value = img.rgb.max(axis=-1)
    if img.alpha is None:
        return value
    if np.ptp(img.rgb) == 0:
        return img.alpha
    return np.where(img.alpha > 0, value, 0.0)
