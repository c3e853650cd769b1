"""How far a fitted image is from its target, as a person would judge it: RMSE and CIEDE2000
in display values (the 8-bit frame OpenGL draws), CIEDE2000 on the target's highlight, SSIM,
and how many channels saturate.

A mean over every counted pixel cannot see a small highlight: a sphere's specular spot covers
a few percent of it. `delta_e_highlight` is the mean ΔE00 over the target's brightest
`HIGHLIGHT` fraction of counted pixels that show the scene (by relative luminance), so a fit
that paints a metal matte scores badly there however well it matches the rest.

    errors = image_errors(fitted, target, counted, covered)   # one view
    summary([errors, ...])                                     # all views, by counted pixels
"""

from __future__ import annotations

import jax
import numpy as np

from model.render import to_uint8

from ..problem.color import delta_e_2000_srgb, srgb_to_linear
from ..solve import programs
from ..solve.programs import ahead, compiled, run_once

KEYS = ("rmse_255", "delta_e_mean", "delta_e_p95", "delta_e_highlight", "ssim",
        "saturated_target", "saturated_fit")
LABELS = {"rmse_255": "RMSE (of 255)", "delta_e_mean": "mean ΔE00",
          "delta_e_p95": "95th percentile ΔE00",
          "delta_e_highlight": "highlight ΔE00 (brightest 5%)", "ssim": "SSIM",
          "saturated_target": "saturated target channels",
          "saturated_fit": "saturated fit channels", "pixels": "counted pixels"}
"""What a person calls each image error (tables and pictures print these, not the keys)."""
FRACTIONS = ("saturated_target", "saturated_fit")   # printed as percentages
HIGHLIGHT = 0.05
"""The fraction of a target's counted pixels, its brightest, that `delta_e_highlight` averages."""
SSIM_WINDOW = 7   # skimage's default window side


def error_text(errors: dict) -> str:
    """"RMSE (of 255) 0.41, mean ΔE00 0.2, …, saturated target channels 1.5%": the image
    errors of a fit record by their names (a key without one as it is)."""
    return ", ".join(f"{LABELS.get(k, k)} {v:.2%}" if k in FRACTIONS and isinstance(v, float)
                     else f"{LABELS.get(k, k)} {v:.4g}" if isinstance(v, (int, float))
                     else f"{LABELS.get(k, k)} {v}" for k, v in errors.items())


@run_once
def _delta_e(_, pred, target) -> jax.Array:
    return delta_e_2000_srgb(pred, target)


def bucket(n: int) -> int:
    """The pixel count `delta_e`'s program is compiled for, for n pixels: the next power of
    two, at least 1024 (a few programs serve every view and mask)."""
    return programs.bucket(n, least=1024)


def compile_ahead(*counts: int) -> None:
    """Start compiling `delta_e`'s programs for these pixel counts in the background."""
    for size in sorted({bucket(n) for n in counts}):
        pixels = jax.ShapeDtypeStruct((size, 3), np.float64)
        ahead(_delta_e, None, pixels, pixels)


def delta_e(pred: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(N,) CIEDE2000 between display colors (N, 3) and (N, 3), computed on N padded to its
    `bucket` (the padding is black against black)."""
    n = len(pred)
    pad = lambda x: np.concatenate([np.asarray(x, np.float64), np.zeros((bucket(n) - n, 3))])
    pred, target = pad(pred), pad(target)
    return np.asarray(compiled(_delta_e, None, pred, target)(pred, target))[:n]


def highlight(target: np.ndarray, on: np.ndarray, fraction: float = HIGHLIGHT) -> np.ndarray:
    """(H, W) bool: the brightest `fraction` of the `on` pixels of display-valued `target`
    (H, W, 3), by relative luminance (Rec. 709 weights of the sRGB-decoded values); at least
    one pixel when any is on. Ties at the threshold are all kept."""
    if not on.any():
        return on
    # (decoded over the whole image: one compiled program per image size, not per mask)
    lum = np.asarray(srgb_to_linear(np.asarray(target, np.float64))) \
        @ np.array([0.2126, 0.7152, 0.0722])
    k = max(1, int(round(fraction * on.sum())))
    threshold = np.sort(lum[on])[-k]
    return on & (lum >= threshold)


def _ssim(pred: np.ndarray, target: np.ndarray, counted: np.ndarray) -> float:
    """Mean SSIM (skimage's, 7 × 7 windows, channels averaged) over the counted pixels, on the
    counted pixels' bounding box widened by the window: there every counted pixel's window
    is the one of the whole image, so the value is the whole image's."""
    from skimage.metrics import structural_similarity

    if not counted.any():
        return float("nan")

    def span(hits, n):   # the counted extent and a window's reach, at least a window wide
        reach = SSIM_WINDOW // 2 + 1
        lo, hi = max(hits[0] - reach, 0), min(hits[-1] + reach + 1, n)
        if hi - lo < SSIM_WINDOW:
            hi = min(lo + SSIM_WINDOW, n)
            lo = max(hi - SSIM_WINDOW, 0)
        return slice(lo, hi)

    box = (span(np.flatnonzero(counted.any(axis=1)), counted.shape[0]),
           span(np.flatnonzero(counted.any(axis=0)), counted.shape[1]))
    _, ssim_map = structural_similarity(pred[box], target[box], channel_axis=2,
                                        data_range=1.0, full=True, win_size=SSIM_WINDOW)
    return float(ssim_map.mean(axis=-1)[counted[box]].mean())


def image_errors(fitted: np.ndarray, target: np.ndarray, counted: np.ndarray,
                 covered: np.ndarray) -> dict:
    """Errors of the 8-bit frame of `fitted` (H, W, 3) against `target` (H, W, 3) display
    values over the `counted` (H, W) pixels; the highlight's and the saturation over the
    counted pixels the scene `covered` (not the background)."""
    pred8 = to_uint8(fitted) / 255.0
    target = np.asarray(target)
    diff = (pred8 - target)[counted] * 255
    de = delta_e(pred8[counted], target[counted])
    on = counted & covered
    bright = highlight(target, on)[counted]
    sat = lambda img: float(np.mean((img[on] >= 254.5 / 255) | (img[on] <= 0.5 / 255))) \
        if on.any() else 0.0
    return {"rmse_255": float(np.sqrt(np.mean(diff ** 2))), "delta_e_mean": float(de.mean()),
            "delta_e_p95": float(np.percentile(de, 95)),
            "delta_e_highlight": float(de[bright].mean()) if bright.any() else 0.0,
            "ssim": _ssim(pred8, target, counted),
            "saturated_target": sat(target), "saturated_fit": sat(pred8),
            "pixels": int(counted.sum())}


def summary(views: list) -> dict:
    """Image errors over all views, weighted by counted pixels (RMSE pooled, the 95th
    percentile as the pixel-weighted mean of the views')."""
    w = np.array([v["pixels"] for v in views], float)
    w /= w.sum()
    out = {k: float(np.sum(w * [v[k] for v in views])) for k in KEYS}
    out["rmse_255"] = float(np.sqrt(np.sum(w * [v["rmse_255"] ** 2 for v in views])))
    return out
