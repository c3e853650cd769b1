"""Files in and out: atomic writes that never leave half a file; 8- and 16-bit images."""

from __future__ import annotations

import os
import tempfile
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np


class OutputError(OSError):
    """An output that cannot or may not be written; the old file, if any, is untouched."""


def _identity(path: Path):
    """What names the same file: (device, inode) if it exists, else its resolved path."""
    try:
        st = path.stat()
        return (st.st_dev, st.st_ino)
    except OSError:
        return str(path.resolve())


def check_outputs(outputs: dict, inputs) -> None:
    """The one place that decides what a command may write: OutputError when an output (option
    -> Path, None = not asked for) is an existing folder, a block device or socket, one of the
    command's `inputs` (the scene, its meshes, targets and masks: by file identity, so links
    and other spellings count), the same file as another output, or in a folder that does not
    exist or cannot be written. Nothing is written here."""
    ins = {}
    for p in inputs:
        if p is not None:
            ins.setdefault(_identity(Path(p)), Path(p))
    seen = {}
    for option, path in outputs.items():
        if path is None:
            continue
        path = Path(path)
        if path.is_dir():
            raise OutputError(f"{option} {path}: is a folder; give a file name")
        if path.exists() and (path.is_block_device() or path.is_socket()):
            raise OutputError(f"{option} {path}: is a {'block device' if path.is_block_device() else 'socket'}; "
                              "give a regular file (or a pipe, or a character device)")
        folder = path.parent if str(path.parent) else Path(".")
        if not folder.is_dir():
            raise OutputError(f"{option} {path}: the folder {folder} does not exist; create it "
                              "first (nothing was run)")
        if not os.access(folder, os.W_OK | os.X_OK) and not path.exists():
            raise OutputError(f"{option} {path}: the folder {folder} is not writable")
        key = _identity(path)
        if key in ins:
            raise OutputError(f"{option} {path}: is an input of this command ({ins[key]}); "
                              "refusing to overwrite it, give another output name")
        if key in seen:
            raise OutputError(f"{option} {path}: is also the output of {seen[key]}; give each "
                              "output its own file")
        seen[key] = option


TEMPORARY = (".calib-", ".tmp")      # the name of atomic_write's file before its rename


def remove_leftovers(folder) -> None:
    """Remove the temporary files that atomic_write left in `folder` when its process was
    killed (kill -9) before the rename: only in a folder no other process writes into."""
    for p in Path(folder).glob(f"{TEMPORARY[0]}*{TEMPORARY[1]}"):
        p.unlink(missing_ok=True)


def atomic_write(path, data: bytes | str, force: bool = True) -> Path:
    """Write `data` to `path` via a temporary file in the same folder and os.replace: a crash
    leaves the old file or the new one, never half of one. With force=False an existing file
    is an error. A character device or a pipe (/dev/null, /dev/stdout, a FIFO) is written into,
    not replaced; a folder, a block device or a socket is an OutputError."""
    path = Path(path)
    raw = data.encode() if isinstance(data, str) else data
    if path.is_dir():
        raise OutputError(f"{path}: is a folder; give a file name")
    if path.exists() and not path.is_file():
        if path.is_char_device() or path.is_fifo():
            with open(path, "wb") as f:
                f.write(raw)
            return path
        raise OutputError(f"{path}: not a regular file, a character device or a pipe")
    if not force and path.exists():
        raise OutputError(f"{path}: exists; pass --force to replace it")
    folder = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=TEMPORARY[0], suffix=TEMPORARY[1])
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
    except OSError as e:
        Path(tmp).unlink(missing_ok=True)
        raise OutputError(f"{path}: cannot write it ({e.strerror or e})") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_png(path, image: np.ndarray, force: bool = True) -> Path:
    """Write an (H, W, 3) uint8 image (row 0 at the top) as PNG, atomically."""
    import imageio.v3 as iio

    return atomic_write(path, iio.imwrite("<bytes>", np.asarray(image, np.uint8), extension=".png"),
                        force)


PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@dataclass(frozen=True)
class Image:
    """An image file's pixels: rgb (H, W, 3) float64 (1-, 8- and 16-bit integers scaled to
    [0, 1], floats as stored), alpha (H, W) float64 in [0, 1] or None, whether the file
    holds floats (which may be scene-referred values above 1), and its bits per channel (1,
    8, 16, or 32 and 64 for floats)."""

    rgb: np.ndarray
    alpha: np.ndarray | None
    floating: bool
    bits: int = 8


def _png_bit_depth(head: bytes) -> int | None:
    """The bit depth of a PNG from its first 25 bytes (IHDR), None if not a PNG."""
    if len(head) < 25 or not head.startswith(PNG_SIGNATURE) or head[12:16] != b"IHDR":
        return None
    return head[24]


def _header_size(path: Path, head: bytes) -> tuple[int, int] | None:
    """(width, height) from the file's header, without decoding its pixels (a PNG's IHDR, or
    what Pillow reads lazily); None where neither knows the format."""
    if _png_bit_depth(head) is not None:
        return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    from PIL import Image as PILImage

    try:
        with PILImage.open(path) as img:
            return img.size
    except PILImage.DecompressionBombError:
        raise
    except Exception:  # noqa: BLE001  (not a format Pillow knows: imageio's plugins may)
        return None


def image_size(path) -> tuple[int, int] | None:
    """(width, height) of an image file from its header, without decoding its pixels; None
    where the file cannot be read or its header says nothing (`read_image` then says why)."""
    try:
        with open(path, "rb") as f:
            head = f.read(25)
        return _header_size(Path(path), head)
    except Exception:  # noqa: BLE001  (reading it later names the problem)
        return None


def read_png16(path: Path) -> np.ndarray:
    """A 16-bit PNG as (H, W, C) uint16: imageio's default PNG plugin (Pillow) would
    return 8 bits of it."""
    import png

    width, height, rows, info = png.Reader(filename=str(path)).asDirect()
    return np.vstack([np.asarray(r, np.uint16) for r in rows]).reshape(height, width,
                                                                       info["planes"])


LOSSY = {"JPEG": "JPEG", "MPO": "JPEG", "WEBP": "WebP", "JPEG2000": "JPEG 2000"}
LOSSY_SUFFIXES = {".jpg": "JPEG", ".jpeg": "JPEG", ".jpe": "JPEG", ".jfif": "JPEG",
                  ".webp": "WebP", ".jp2": "JPEG 2000", ".j2k": "JPEG 2000", ".avif": "AVIF",
                  ".heic": "HEIC", ".heif": "HEIC", ".jxl": "JPEG XL"}


def lossy_format(path) -> str | None:
    """The lossy format of an image file ("JPEG", "WebP", ...), as Pillow identifies it from
    its content (a JPEG named .png is a JPEG), else from its suffix; None for a lossless one
    (PNG, TIFF, EXR, ...). Every WebP counts: Pillow cannot cheaply tell a lossless one."""
    from PIL import Image as PILImage

    try:
        with PILImage.open(path) as img:
            return LOSSY.get(img.format or "")
    except Exception:  # noqa: BLE001  (not a format Pillow knows: judge by the name)
        return LOSSY_SUFFIXES.get(Path(path).suffix.lower())


_DECODED: OrderedDict = OrderedDict()   # (path, size, mtime, inode, ...) -> Image
DECODED_KEPT = 32


def read_image(path, width: int, height: int, what: str = "target") -> Image:
    """The pixels of an 8- or 16-bit (or float) RGB(A) or gray image file, checked against
    the viewport; errors name the file and say what was expected. The last DECODED_KEPT
    files read are kept decoded, keyed by their path, size, modification time and inode (as
    Python keeps bytecode): a later fit of the same targets does not decode them again (a
    16-bit PNG is decoded in Python, 80 ms at 256²). Each call gets its own arrays."""
    try:
        st = os.stat(path)
        key = (str(Path(path).resolve()), st.st_size, st.st_mtime_ns, st.st_ino, width, height,
               what)
    except OSError:
        key = None
    if key is not None and key in _DECODED:
        _DECODED.move_to_end(key)
        img = _DECODED[key]
    else:
        img = _read_image(path, width, height, what)
        if key is not None:
            _DECODED[key] = img
            while len(_DECODED) > DECODED_KEPT:
                _DECODED.popitem(last=False)
    return Image(img.rgb.copy(), None if img.alpha is None else img.alpha.copy(),
                 img.floating, img.bits)


def _read_image(path, width: int, height: int, what: str) -> Image:
    """`read_image`, from the file."""
    import imageio.v3 as iio
    from PIL import Image as PILImage

    path = Path(path)
    try:
        with open(path, "rb") as f:
            head = f.read(25)
    except OSError as e:
        raise ValueError(f"{path}: cannot read the {what} image ({e.strerror})") from None
    if not head:
        raise ValueError(f"{path}: the {what} image file is empty")
    try:
        size = _header_size(path, head)
    except PILImage.DecompressionBombError as e:
        raise ValueError(f"{path}: the {what} image is too large to decode safely ({e}); the "
                         f"viewport is {width}x{height}") from None
    if size is not None and size != (width, height):
        raise ValueError(f"{path}: {what} image is {size[0]}x{size[1]}; the scene's viewport "
                         f"is {width}x{height}")
    try:
        img = read_png16(path) if _png_bit_depth(head) == 16 else np.asarray(iio.imread(path))
    except PILImage.DecompressionBombError as e:
        raise ValueError(f"{path}: the {what} image is too large to decode safely ({e}); the "
                         f"viewport is {width}x{height}") from None
    except Exception as e:  # noqa: BLE001  (imageio's and the plugins' many error types)
        raise ValueError(f"{path}: cannot read the {what} image: not an image file imageio "
                         f"or pypng can decode ({type(e).__name__})") from None
    floating = img.dtype.kind == "f"
    bits = 1 if img.dtype == bool else 8 * img.dtype.itemsize
    if img.dtype == bool:                          # a 1-bit image (Pillow's mode "1")
        img = img.astype(np.float64)
    elif img.dtype.kind in "ui" and img.dtype.itemsize <= 2:
        img = img / float(np.iinfo(img.dtype).max)
    elif floating:
        img = img.astype(np.float64)
    else:
        raise ValueError(f"{path}: {what} image has pixel type {img.dtype}; expected 1-, 8- "
                         "or 16-bit integers or floats")
    if img.ndim == 2:
        img = img[..., None]
    if img.ndim != 3 or img.shape[2] not in (1, 2, 3, 4):
        raise ValueError(f"{path}: {what} image has shape {img.shape}; expected (H, W, 3) RGB "
                         "or (H, W, 4) RGBA")
    if img.shape[:2] != (height, width):
        raise ValueError(f"{path}: {what} image is {img.shape[1]}x{img.shape[0]}; the scene's "
                         f"viewport is {width}x{height}")
    if not np.all(np.isfinite(img)):
        raise ValueError(f"{path}: {what} image holds non-finite values (NaN or inf)")
    channels = img.shape[2]
    if channels == 2 and what != "mask":
        raise ValueError(f"{path}: {what} image has 2 channels (gray and alpha); expected RGB, "
                         "RGBA or gray")
    rgb = np.repeat(img[..., :1], 3, axis=2) if channels <= 2 else img[..., :3]
    alpha = img[..., -1] if channels in (2, 4) else None
    return Image(rgb, alpha, floating, bits)
