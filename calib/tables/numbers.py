"""Numbers as tables write them: the shortest decimal of a float32, so that C, TOML, JSON and
CSV read back as the same float32 bit for bit."""

from __future__ import annotations

import numpy as np


def f32_repr(x) -> str:
    """The shortest decimal that reads back (as C, TOML, JSON or CSV) as the float32 of `x`:
    `f32_repr(0.614) == "0.614"`, always with a '.' ("1.0", "1.0e-07"). Independent of
    numpy's print options (legacy="1.13", which some libraries set, prints 8 digits)."""
    v = np.float32(x)
    if v == 0 or 1e-4 <= abs(v) < 1e16:
        return np.format_float_positional(v, unique=True, trim="0")
    return np.format_float_scientific(v, unique=True, trim="0")


def f32_float(x) -> float:
    """`x` as float32, returned as the Python float of its shortest decimal (0.614, not
    0.6140000224113464), so JSON and TOML writers print the short form."""
    return float(f32_repr(x))
