"""Files in and out: atomic writes that never leave half a file, and 8-bit images."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np


class OutputError(OSError):
    """An output that cannot be written; the old file, if any, is untouched."""


def atomic_write(path, data: bytes | str, force: bool = True) -> Path:
    """Write `data` to `path` via a temporary file in the same folder and os.replace: a crash
    leaves the old file or the new one, never half of one. With force=False an existing file
    is an error."""
    path = Path(path)
    if not force and path.exists():
        raise OutputError(f"{path}: exists; pass --force to replace it")
    raw = data.encode() if isinstance(data, str) else data
    folder = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as e:
        raise OutputError(f"{path}: cannot write here ({e.strerror})") from None
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, (path.stat().st_mode & 0o777) if path.exists() else 0o666 & ~umask)
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_png(path, image: np.ndarray, force: bool = True) -> Path:
    """Write an (H, W, 3) uint8 image (row 0 at the top) as PNG, atomically."""
    import imageio.v3 as iio

    return atomic_write(path, iio.imwrite("<bytes>", np.asarray(image, np.uint8), extension=".png"),
                        force)


def read_image(path, width: int, height: int, what: str = "target") -> np.ndarray:
    """(height, width, 3) float64 in [0, 1] from an 8- or 16-bit RGB(A) or gray image file.

    Errors name the file and say what was expected (size, channels, finite values)."""
    import imageio.v3 as iio

    path = Path(path)
    try:
        img = np.asarray(iio.imread(path))
    except (OSError, ValueError) as e:
        raise ValueError(f"{path}: cannot read the {what} image ({e})") from None
    if img.dtype == np.uint8:
        img = img / 255.0
    elif img.dtype == np.uint16:
        img = img / 65535.0
    else:
        img = img.astype(np.float64)
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=-1)
    if img.ndim != 3 or img.shape[2] not in (3, 4):
        raise ValueError(f"{path}: {what} image has shape {img.shape}; expected (H, W, 3) RGB "
                         "or (H, W, 4) RGBA")
    if img.shape[:2] != (height, width):
        raise ValueError(f"{path}: {what} image is {img.shape[1]}x{img.shape[0]}; the scene's "
                         f"viewport is {width}x{height}")
    if not np.all(np.isfinite(img)):
        raise ValueError(f"{path}: {what} image holds non-finite values (NaN or inf)")
    return img[..., :3]
