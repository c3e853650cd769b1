"""When a rendered view no longer matches its expected image: CIEDE2000 (ΔE00) between the
8-bit frame and the expected display values, over the counted pixels.

    mean      the mean ΔE00 may not exceed it              --max-mean-de  (default 0.25)
    p95       nor its 95th percentile                      --max-p95-de   (default 1.0)
    pixel     a pixel whose ΔE00 exceeds it differs         --pixel-de     (default 1.0)
    fraction  the fraction of counted pixels that differ   --max-fraction (default 0.01)

The defaults are for a renderer against its own stored frames, where nothing should move
(a diffuse color changed by 0.02 fails them; one 8-bit step, 1/255, passes). Against targets
OpenGL did not draw (photographs, physically based renders), set them to the level the fit
reached: ΔE00 of 2 to 3 is usual there.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

from .errors import CheckError


@dataclass(frozen=True)
class Thresholds:
    """The four limits of the module docstring; a view passes when it breaks none."""

    mean: float = 0.25
    p95: float = 1.0
    pixel: float = 1.0
    fraction: float = 0.01

    def __post_init__(self):
        for name in ("mean", "p95", "pixel", "fraction"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v < 0 or (name == "fraction" and v > 1):
                raise CheckError(f"image threshold {name} = {v!r}: must be a finite number "
                                 + ("in [0, 1]" if name == "fraction" else "≥ 0"))

    def failures(self, errors: dict) -> list[str]:
        """What view errors {delta_e_mean, delta_e_p95, beyond} break, as text."""
        out = []
        if errors["delta_e_mean"] > self.mean:
            out.append(f"ΔE00 mean {errors['delta_e_mean']:.3f} > {self.mean:g}")
        if errors["delta_e_p95"] > self.p95:
            out.append(f"ΔE00 95th percentile {errors['delta_e_p95']:.3f} > {self.p95:g}")
        if errors["beyond"] > self.fraction:
            out.append(f"{errors['beyond']:.2%} of pixels beyond ΔE00 {self.pixel:g} > "
                       f"{self.fraction:.2%}")
        return out

    def describe(self) -> str:
        return (f"thresholds: ΔE00 mean ≤ {self.mean:g} (--max-mean-de), 95th percentile ≤ "
                f"{self.p95:g} (--max-p95-de), at most {self.fraction:.2%} (--max-fraction) "
                f"of pixels beyond ΔE00 {self.pixel:g} (--pixel-de)")


def _limit(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"{text} must be a finite number >= 0")
    return value


def _fraction(text: str) -> float:
    value = _limit(text)
    if value > 1:
        raise argparse.ArgumentTypeError(f"{text} must lie in [0, 1]")
    return value


def add_threshold_options(parser) -> None:
    d = Thresholds()
    parser.add_argument("--max-mean-de", type=_limit, default=d.mean, metavar="DE",
                        help=f"largest mean ΔE00 of a view (default {d.mean:g})")
    parser.add_argument("--max-p95-de", type=_limit, default=d.p95, metavar="DE",
                        help=f"largest 95th percentile ΔE00 of a view (default {d.p95:g})")
    parser.add_argument("--pixel-de", type=_limit, default=d.pixel, metavar="DE",
                        help=f"ΔE00 beyond which a pixel differs (default {d.pixel:g})")
    parser.add_argument("--max-fraction", type=_fraction, default=d.fraction, metavar="F",
                        help=f"largest fraction of pixels that differ (default {d.fraction:g})")


def from_args(args) -> Thresholds:
    return Thresholds(args.max_mean_de, args.max_p95_de, args.pixel_de, args.max_fraction)
