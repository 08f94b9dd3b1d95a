"""PNG files encoded for speed: one filter for every row, chosen by the image's kind, and
deflate at level 1 (colour with zlib's run-length strategy).

Written here rather than through Pillow because Pillow filters each row adaptively, which at
zlib level 1 costs 2-3 times deflate's own time on a 640x480 frame (``docs/performance.md``);
the files are standard PNGs (any reader decodes them) within 10% of Pillow's size.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

__all__ = ["fast_png_bytes"]

_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: PNG colour types by channel count (greyscale, truecolour).
_COLOUR_TYPE = {1: 0, 3: 2}
#: Row filters (PNG specification, section 9): None keeps the bytes, Sub stores each byte
#: less the one a pixel to its left.
_NONE, _SUB = 0, 1


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def fast_png_bytes(image: np.ndarray, level: int = 1) -> bytes:
    """The PNG file of ``image`` as bytes.

    Parameters
    ----------
    image : (H, W) uint8 or uint16, or (H, W, 3) uint8
        A mask or depth image, or sRGB colour.
    level : int
        zlib level, 0-9.

    Returns
    -------
    bytes
        8-bit greyscale, 16-bit greyscale or 8-bit truecolour PNG, not interlaced. Colour rows
        are Sub-filtered (neighbouring pixels alike: 25% smaller and faster to deflate than
        unfiltered) and deflated with runs only (``Z_RLE``: a sensor's noisy colour has few
        longer matches, whose search took half the time at level 1 for larger files), masks
        and depth left unfiltered (their runs deflate well as they are).
    """
    image = np.asarray(image)
    channels = 1 if image.ndim == 2 else (image.shape[2] if image.ndim == 3 else 0)
    kinds = {(1, np.dtype(np.uint8)), (1, np.dtype(np.uint16)), (3, np.dtype(np.uint8))}
    if (channels, image.dtype) not in kinds or 0 in image.shape[:2]:
        raise ValueError(f"image must be (H, W) uint8/uint16 or (H, W, 3) uint8, got {image.dtype} "
                         f"with shape {image.shape}")
    if not 0 <= int(level) <= 9:
        raise ValueError(f"level must be 0-9, got {level!r}")
    h, w = image.shape[:2]
    bits = 8 * image.dtype.itemsize
    rows = np.ascontiguousarray(image, dtype=image.dtype.newbyteorder(">")).view(np.uint8).reshape(h, -1)
    raw = np.empty((h, rows.shape[1] + 1), dtype=np.uint8)
    if channels == 3:
        raw[:, 0] = _SUB
        raw[:, 1:4] = rows[:, :3]
        np.subtract(rows[:, 3:], rows[:, :-3], out=raw[:, 4:])  # uint8: modulo 256, as PNG's
    else:
        raw[:, 0] = _NONE
        raw[:, 1:] = rows
    header = struct.pack(">IIBBBBB", w, h, bits, _COLOUR_TYPE[channels], 0, 0, 0)
    strategy = zlib.Z_RLE if channels == 3 else zlib.Z_DEFAULT_STRATEGY
    deflate = zlib.compressobj(int(level), zlib.DEFLATED, zlib.MAX_WBITS, 8, strategy)
    data = deflate.compress(raw.tobytes()) + deflate.flush()
    return _SIGNATURE + _chunk(b"IHDR", header) + _chunk(b"IDAT", data) + _chunk(b"IEND", b"")
