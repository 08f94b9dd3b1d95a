"""Reading one image file of a dataset: regular files only, a size cap checked from the
header before any pixel is decoded, and every failure one ValueError naming the file.

:func:`read_image` reads colour and depth images as stored; :func:`read_mask` reads a
ground-truth mask as (H, W) bool, whatever its encoding (0/1, 0/255, bool, 16-bit), and
refuses one that is not binary or not of its image's size.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import imageio.v3 as iio
import numpy as np
from PIL import Image

__all__ = ["MAX_IMAGE_PIXELS", "read_image", "read_mask", "require_regular_file"]

#: Largest image read, in pixels: 50 megapixels, about four times the largest colour frame
#: of an RGB-D sensor (4096 x 3072); larger files are refused from their header, before a
#: pixel is decoded (a decoded 50-megapixel colour frame alone takes 150 MB).
MAX_IMAGE_PIXELS = 50_000_000


def require_regular_file(path: str | os.PathLike) -> Path:
    """``path`` when it is a regular file (after links); never opens it.

    Raises
    ------
    FileNotFoundError
        When nothing is there.
    ValueError
        When it is a folder, FIFO, socket or device (opening a FIFO would wait for a writer).
    """
    path = Path(path)
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such file") from None
    if not stat.S_ISREG(mode):
        kind = "a folder" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode) else \
            "a device or socket"
        raise ValueError(f"{path}: not a regular file ({kind})")
    return path


def read_image(path: str | os.PathLike, what: str = "image", **options) -> np.ndarray:
    """The pixels of image file ``path`` as stored (uint8 colour, uint16 depth ...).

    Parameters
    ----------
    path : path
        A PNG, JPEG or TIFF file.
    what : str
        What the file holds (``"depth image"``), for the error lines.
    **options
        Passed to ``imageio.v3.imread`` (``plugin="pillow"``).

    Returns
    -------
    (H, W) or (H, W, C) ndarray

    Raises
    ------
    FileNotFoundError
        When ``path`` does not exist.
    ValueError
        Naming the file: not a regular file, larger than :data:`MAX_IMAGE_PIXELS`, or not
        decodable (damaged, truncated, not an image).
    """
    path = require_regular_file(path)
    try:
        image = Image.open(path)
    except (OSError, SyntaxError, ValueError, Image.DecompressionBombError) as exc:
        raise ValueError(f"{path}: not a readable {what} ({exc})") from None
    with image:
        width, height = image.size
        if width * height > MAX_IMAGE_PIXELS:
            raise ValueError(f"{path}: {what} of {width} x {height} pixels is larger than the "
                             f"{MAX_IMAGE_PIXELS / 1e6:.0f}-megapixel cap (MAX_IMAGE_PIXELS)")
        if not options and (image.format, image.mode) in DIRECT_MODES and getattr(image, "n_frames", 1) == 1:
            return _decoded(image, path, what)
    try:
        return np.asarray(iio.imread(path, **options))
    except Exception as exc:  # noqa: BLE001  (decoders raise many types on damaged data)
        raise ValueError(f"{path}: not a readable {what} ({type(exc).__name__}: {exc})") from None


#: (format, mode) pairs that :func:`read_image` decodes with Pillow at once, the arrays
#: ``imageio.v3.imread`` gives for them (which it would reach through its plugin search and
#: a second opening of the file: a few milliseconds a frame); other files go through
#: imageio (palettes, 32-bit PNGs, TIFF and the rest).
DIRECT_MODES = frozenset({("PNG", "L"), ("PNG", "RGB"), ("PNG", "RGBA"), ("PNG", "I;16"),
                          ("JPEG", "L"), ("JPEG", "RGB")})


def _decoded(image: Image.Image, path: Path, what: str) -> np.ndarray:
    """The pixels of an opened image of :data:`DIRECT_MODES`, a writeable array."""
    try:
        pixels = np.asarray(image)
    except Exception as exc:  # noqa: BLE001  (decoders raise many types on damaged data)
        raise ValueError(f"{path}: not a readable {what} ({type(exc).__name__}: {exc})") from None
    return pixels if pixels.flags.writeable else np.array(pixels)


def read_mask(path: str | os.PathLike, shape: tuple[int, int]) -> np.ndarray:
    """A binary mask file as (H, W) bool, True where the stored value is not zero.

    Parameters
    ----------
    path : path
        A single-channel image (or one whose channels are equal) holding 0 and at most one
        other value: 0/1, 0/255, bool or 16-bit masks all read alike.
    shape : (H, W)
        Size of the image the mask belongs to.

    Raises
    ------
    ValueError
        Naming the file: not readable, not of size ``shape``, or not binary (two or more
        non-zero values: a label or grey image, not a mask).
    """
    raw = read_image(path, "mask")
    if raw.ndim == 3 and all(np.array_equal(raw[..., 0], raw[..., c])
                             for c in range(1, raw.shape[2])):
        raw = raw[..., 0]
    if raw.ndim != 2:
        raise ValueError(f"{path}: a mask must have one channel, got shape {raw.shape}")
    if raw.shape != tuple(shape):
        raise ValueError(f"{path}: mask is {raw.shape[1]} x {raw.shape[0]} pixels, its image "
                         f"is {shape[1]} x {shape[0]}")
    mask = raw != 0
    values = raw[mask]
    if values.size and values.min() != values.max():
        found = np.unique(values)
        raise ValueError(f"{path}: a mask must be binary (0 and one other value), got "
                         f"{found.size + 1} values {[0, *found[:4].tolist()]}"
                         f"{' ...' if found.size > 4 else ''}")
    return mask
