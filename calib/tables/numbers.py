"""Numbers as tables write them: the shortest decimal of a float32, so that C, TOML, JSON and
CSV read back as the same float32 bit for bit; and TOML text with such numbers on one line
(`toml_text`)."""

from __future__ import annotations

import re

import numpy as np
import tomli_w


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


def plain(obj):
    """`obj` with float32 arrays and scalars (a `load_table` result) as short Python floats."""
    if isinstance(obj, dict):
        return {k: plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [plain(v) for v in obj]
    return f32_float(obj) if isinstance(obj, np.floating) else obj


_NUMBER_ARRAY = re.compile(r"\[\n((?:[ ]+(?:[-+0-9.eE]+|true|false),\n)+)[ ]*\]")


def toml_text(doc: dict) -> str:
    """`doc` as TOML (tomli_w), arrays of numbers or booleans on one line
    (`diffuse = [0.6, 0.15, 0.1, 1.0]`)."""
    return _NUMBER_ARRAY.sub(lambda m: "[" + ", ".join(
        item.strip().rstrip(",") for item in m.group(1).splitlines()) + "]",
        tomli_w.dumps(plain(doc)))
