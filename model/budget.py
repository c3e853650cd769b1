"""What a render or a fit needs in memory, estimated before anything is allocated.

A view costs memory in proportion to its pixels (the rasterizer's depth buffer and fragments,
the image, the targets) and its mesh's triangles. The figures are measured
(experiments/memory.py, docs/limits.md): the growth of a process's peak resident memory with
the pixels (the thesis building at 256² to 4096²) and with the triangles (a sphere of 10,000
to 1,000,000 triangles), rounded up from the largest slope.

    check_view(width, height, triangles, "render")   # BudgetError with the estimate and the limit

The limit is the memory the system has available when the check runs (Linux' MemAvailable),
or CALIB_MEMORY_LIMIT (bytes, or with a K, M, G suffix) where it is set.
"""

from __future__ import annotations

import os

BYTES_PER_PIXEL = {"render": 200, "fit": 440}   # measured (experiments/memory.py), docs/limits.md
BYTES_PER_TRIANGLE = 1100


class BudgetError(MemoryError):
    """A render or fit that would need more memory than the limit; the message has both."""


def _bytes(text: str) -> int:
    units = {"K": 1 << 10, "M": 1 << 20, "G": 1 << 30, "T": 1 << 40}
    text = text.strip().upper().removesuffix("B")
    scale = units.get(text[-1:], 1)
    return int(float(text[:-1] if scale > 1 else text) * scale)


def limit() -> int:
    """The memory a render or fit may use, in bytes."""
    given = os.environ.get("CALIB_MEMORY_LIMIT")
    if given:
        try:
            return _bytes(given)
        except ValueError:
            raise BudgetError(f"CALIB_MEMORY_LIMIT = {given!r}: expected bytes, e.g. 8G") from None
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 8 << 30


def need(width: int, height: int, triangles: int, what: str) -> int:
    """Estimated bytes to render (`what` = "render") or fit ("fit") one view."""
    return width * height * BYTES_PER_PIXEL[what] + triangles * BYTES_PER_TRIANGLE


def check_view(width: int, height: int, triangles: int, what: str, views: int = 1,
               where=None) -> None:
    """BudgetError when `views` views of width × height of a mesh of `triangles` triangles
    would need more memory than `limit()`, saying both (after `where`, the scene file)."""
    needed = views * need(width, height, triangles, what)
    available = limit()
    if needed > available:
        gb = lambda b: f"{b / (1 << 30):.1f} GB"
        raise BudgetError(
            (f"{where}: " if where is not None else "") + f"a {what} of {views} view(s) of "
            f"{width}x{height} pixels and {triangles:,} "
            f"triangles needs about {gb(needed)} ({BYTES_PER_PIXEL[what]} bytes a pixel, "
            f"{BYTES_PER_TRIANGLE} a triangle); {gb(available)} is available (set "
            "CALIB_MEMORY_LIMIT to change the limit); use a smaller viewport")
