"""Intervals for a fit to lossy (JPEG) targets, by running the codec again.

A JPEG stores an image as quantized DCT coefficients of 8×8 blocks, its chroma usually
subsampled 2×2 first. Its error is no independent noise: it is a deterministic function of
the image, alike over a block and over neighboring blocks of alike content, and it does not
average out: at quality 80 the smoothed shading gradients of a sphere read as more ambient and
less diffuse, the same way in every block. `calib.diagnose` assumes errors that a triangle's
pixels may share, and its intervals then miss the truth (docs/fitting.md measures it).

The remedy simulates the codec at the fit: the fitted frame (8-bit, as OpenGL writes it) is
encoded with the target file's own quantization tables and chroma subsampling (Pillow
re-encodes a Pillow JPEG byte for byte), at K offsets of the 16×16 block grid (the image
shifted by (dx, dy) with its edges repeated, encoded, decoded and shifted back: K draws of
how the codec's errors fall), and fitted again from the fitted values. With v*_k the K
refits, the codec's bias b = mean_k(v*_k) − v̂ and its spread s = sd_k(v*_k) give

    interval = v̂ − b ± 1.96 · √(se² + s²)

(se the diagnosis' standard error), widened to contain v̂ itself and cut to the bounds: the
bias-corrected estimate's interval, which still holds the value the fit reports.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..problem.color import srgb_to_linear
from ..problem.targets import FitError
from ..solve import solve
from .diagnosis import Z95
from .images import fitted_images

OFFSETS = ((0, 0), (8, 8), (4, 12), (12, 4), (2, 6), (10, 14), (6, 2), (14, 10),
           (1, 9), (9, 1), (5, 13), (13, 5), (3, 3), (11, 11), (7, 15), (15, 7))


@dataclass(frozen=True)
class JpegCodec:
    """A JPEG file's encoder settings: its quantization tables ({table: 64 values}, as
    Pillow reads them) and chroma subsampling (0: 4:4:4, 1: 4:2:2, 2: 4:2:0)."""

    qtables: dict
    subsampling: int

    @classmethod
    def of(cls, file) -> "JpegCodec | None":
        """The settings of a JPEG file (a path or a binary file object); None if it is no
        JPEG."""
        from PIL import Image, JpegImagePlugin

        with Image.open(file) as img:
            if img.format not in ("JPEG", "MPO"):
                return None
            return cls(dict(img.quantization), JpegImagePlugin.get_sampling(img))

    def __call__(self, frame: np.ndarray, offset=(0, 0)) -> np.ndarray:
        """(H, W, 3) uint8 through this encoder and Pillow's decoder, the block grid moved by
        `offset` (dx, dy) pixels; [0, 1] float64."""
        from PIL import Image

        dx, dy = offset
        h, w = frame.shape[:2]
        shifted = np.pad(frame, ((dy, 0), (dx, 0), (0, 0)), mode="edge")
        buf = io.BytesIO()
        Image.fromarray(shifted).save(buf, format="JPEG", qtables=self.qtables,
                                      subsampling=max(self.subsampling, 0))
        with Image.open(io.BytesIO(buf.getvalue())) as img:
            out = np.asarray(img.convert("RGB"))
        return out[dy:dy + h, dx:dx + w] / 255.0


@dataclass(frozen=True)
class CodecIntervals:
    """Per free value (n,): `bias` mean_k(v*_k) − v̂ and `spread` sd_k(v*_k) of the K refits
    to the codec's renderings of the fit, `stderr` √(se² + spread²), and the 95% interval
    `ci_low`, `ci_high` (NaN where the diagnosis found the value not identified); `labels`
    as in the diagnosis; `refits` (K, n)."""

    labels: list
    bias: np.ndarray
    spread: np.ndarray
    stderr: np.ndarray
    ci_low: np.ndarray
    ci_high: np.ndarray
    refits: np.ndarray


def codecs_of(problem) -> list:
    """Per fitted view, its target file's JpegCodec, or None (lossless, or an array)."""
    out = []
    for target in problem.targets:
        out.append(None if target.source is None or not Path(target.source).exists()
                   else JpegCodec.of(target.source))
    return out


def _as_stored(image: np.ndarray, target, exposure: float) -> np.ndarray:
    """A fitted display image as its view's target stores it: as is, or (linear) the
    radiance that `exposure` brings to it (clipped pixels stay at the clip)."""
    if target.encoding == "display":
        return image
    return np.asarray(srgb_to_linear(np.clip(image, 0.0, 1.0)), np.float64) / exposure


def codec_intervals(result, codecs=None, shifts: int = 8, max_steps: int = 200) -> CodecIntervals:
    """The codec-aware intervals (the module's docstring) of a calib.fit Fit (its problem,
    solution, diagnosis and images) whose display targets include JPEG files (the other
    views keep the fitted images as their targets, so only the codec moves the refits).
    `codecs`:
    per fitted view a JpegCodec or None (default: read from the target files); `shifts`:
    K, 1..16 offsets of the block grid."""
    from model.render import to_uint8

    problem, solution, diagnosis = result.problem, result.solution, result.diagnosis
    codecs = codecs_of(problem) if codecs is None else list(codecs)
    if not any(codecs):
        raise FitError("codec intervals: no fitted view has a JPEG target")
    if not 1 <= shifts <= len(OFFSETS):
        raise FitError(f"codec intervals: shifts = {shifts}; valid: 1..{len(OFFSETS)}")
    for target, codec in zip(problem.targets, codecs):
        if codec is not None and target.encoding != "display":
            raise FitError(f"{target.source}: a JPEG holds display values; its view's "
                           f"encoding is {target.encoding!r}")
    values = np.asarray(solution.values, np.float64)
    images = result.images or fitted_images(problem, solution.state)
    frames = [np.asarray(to_uint8(img)) for img in images]
    exact = [_as_stored(img, target, problem.exposure(i, solution.state))
             for i, (img, target) in enumerate(zip(images, problem.targets))]
    refits = []
    for offset in OFFSETS[:shifts]:
        targets = [same if codec is None else codec(frame, offset)
                   for same, frame, codec in zip(exact, frames, codecs)]
        r = solve(problem.with_targets(targets), max_steps=max_steps, start=values)
        refits.append(np.asarray(r.values, np.float64))
    refits = np.array(refits)
    bias = refits.mean(axis=0) - values
    spread = refits.std(axis=0, ddof=1) if shifts > 1 else np.zeros_like(values)
    se = np.sqrt(np.asarray(diagnosis.stderr) ** 2 + spread ** 2)
    bounds = np.array(problem.params.bounds(), np.float64)
    lo = np.minimum(values - bias - Z95 * se, values)
    hi = np.maximum(values - bias + Z95 * se, values)
    lo, hi = np.maximum(lo, bounds[:, 0]), np.minimum(hi, bounds[:, 1])
    return CodecIntervals(list(diagnosis.labels), bias, spread, se, lo, hi, refits)


def with_codec_intervals(result, **options):
    """The Fit `result` with its diagnosis' stderr, ci_low and ci_high replaced by
    codec_intervals(result, **options)' (the values stay the fit's)."""
    from dataclasses import replace

    ci = codec_intervals(result, **options)
    return replace(result, diagnosis=replace(result.diagnosis, stderr=ci.stderr,
                                             ci_low=ci.ci_low, ci_high=ci.ci_high))
