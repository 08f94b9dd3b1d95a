"""Resampling a depth image at shifted pixel positions (bilinear away from depth edges)."""

from __future__ import annotations

import numba
import numpy as np


def shift_resample(
    depth: np.ndarray, du: np.ndarray, dv: np.ndarray, edge_threshold_m: float = 0.05
) -> np.ndarray:
    """Sample ``depth`` at ``(u + du, v + dv)`` for every pixel ``(u, v)``.

    Bilinear where the four neighbours are valid and within ``edge_threshold_m`` of each other;
    nearest neighbour otherwise, so no depth is invented between a foreground and a background
    surface, nor between a surface and a hole.

    Parameters
    ----------
    depth : (H, W) float32, metres (0 = none)
    du, dv : (H, W) float32, pixels
        Column and row shifts.
    edge_threshold_m : float
        Largest depth spread of the four neighbours that is still interpolated, metres.

    Returns
    -------
    (H, W) float32, metres

    Notes
    -----
    One compiled pass (:func:`_shift_resample`), the float32 arithmetic of
    :func:`shift_resample_reference` in the same order (bit for bit), without its full-frame
    index and sample arrays.
    """
    depth = np.ascontiguousarray(depth, dtype=np.float32)
    du = np.ascontiguousarray(du, dtype=np.float32)
    dv = np.ascontiguousarray(dv, dtype=np.float32)
    if not depth.shape == du.shape == dv.shape or depth.ndim != 2:
        raise ValueError(f"depth, du and dv must be 2-D images of one shape, got {depth.shape}, "
                         f"{du.shape} and {dv.shape}")
    return _shift_resample(depth, du, dv, np.float32(edge_threshold_m))


@numba.njit(cache=True, nogil=True)
def _shift_resample(depth, du, dv, threshold):
    """Per pixel: the position clipped to the image, its 2x2 cell (edge copies past the last
    row and column), bilinear inside a cell spanning at most ``threshold`` with no hole, the
    nearest of the four otherwise; as :func:`shift_resample_reference`."""
    h, w = depth.shape
    out = np.empty((h, w), dtype=np.float32)
    zero, half = np.float32(0), np.float32(0.5)
    hi_x, hi_y = np.float32(w - 1), np.float32(h - 1)
    for i in range(h):
        for j in range(w):
            x = min(max(du[i, j] + np.float32(j), zero), hi_x)
            y = min(max(dv[i, j] + np.float32(i), zero), hi_y)
            x0, y0 = int(x), int(y)
            x1, y1 = min(x0 + 1, w - 1), min(y0 + 1, h - 1)
            tx, ty = x - np.float32(x0), y - np.float32(y0)
            d00, d01 = depth[y0, x0], depth[y0, x1]
            d10, d11 = depth[y1, x0], depth[y1, x1]
            lo = min(min(d00, d01), min(d10, d11))
            hi = max(max(d00, d01), max(d10, d11))
            if hi - lo > threshold or lo <= zero:
                out[i, j] = depth[y1 if ty >= half else y0, x1 if tx >= half else x0]
            else:
                top = (d01 - d00) * tx + d00
                bottom = (d11 - d10) * tx + d10
                out[i, j] = (bottom - top) * ty + top
    return out


def shift_resample_reference(
    depth: np.ndarray, du: np.ndarray, dv: np.ndarray, edge_threshold_m: float = 0.05
) -> np.ndarray:
    """:func:`shift_resample` in numpy alone (the reference the compiled pass is tested
    against).

    Notes
    -----
    Whether a 2x2 cell of the source may be interpolated is decided once per cell on the
    source image (a few slice operations), and then looked up with the same index as its
    top-left sample: cheaper than comparing the four gathered samples of every pixel.
    """
    h, w = depth.shape
    # One extra column and row (edge copies) so the +1 neighbours never need clipping.
    padded = np.pad(np.asarray(depth, dtype=np.float32), ((0, 1), (0, 1)), mode="edge")
    flat = padded.ravel()
    stride = w + 1
    x = du + np.arange(w, dtype=np.float32)[None, :]
    np.clip(x, 0, w - 1, out=x)
    y = dv + np.arange(h, dtype=np.float32)[:, None]
    np.clip(y, 0, h - 1, out=y)
    # Indices as intp: take converts any other integer type first, a full-frame copy per call.
    x0 = x.astype(np.intp)  # floor: x >= 0
    y0 = y.astype(np.intp)
    x -= x0  # now the fractional parts, float32
    y -= y0
    i00 = y0
    i00 *= stride
    i00 += x0
    del x0
    i01 = i00 + 1
    d00 = flat.take(i00, mode="clip")  # indices are in range; "clip" skips the bounds check
    d01 = flat.take(i01, mode="clip")
    i01 += stride - 1  # now i10
    d10 = flat.take(i01, mode="clip")
    i01 += 1  # now i11
    d11 = flat.take(i01, mode="clip")
    del i01
    d01 -= d00
    d01 *= x
    d01 += d00  # top row
    d11 -= d10
    d11 *= x
    d11 += d10  # bottom row
    d11 -= d01
    d11 *= y
    d11 += d01  # bilinear
    nearest = _edge_cells(padded, edge_threshold_m).ravel().take(i00, mode="clip")
    if nearest.any():
        pick = i00[nearest]
        pick += x[nearest] >= 0.5
        pick += (y[nearest] >= 0.5) * stride
        d11[nearest] = flat.take(pick, mode="clip")
    return d11


def _edge_cells(padded: np.ndarray, threshold: float) -> np.ndarray:
    """(H+1, W+1) bool: the 2x2 cell whose top-left sample is here spans more than
    ``threshold`` metres or a hole (the last row and column: by their edge copies)."""
    # Pairwise extremes along rows, then of adjacent rows: each 2x2 cell's max and min in two
    # passes instead of three.
    row_hi = np.maximum(padded[:, :-1], padded[:, 1:])
    row_lo = np.minimum(padded[:, :-1], padded[:, 1:])
    hi = np.maximum(row_hi[:-1], row_hi[1:])
    lo = np.minimum(row_lo[:-1], row_lo[1:])
    hi -= lo
    out = np.ones(padded.shape, dtype=bool)
    np.greater(hi, np.float32(threshold), out=out[:-1, :-1])
    out[:-1, :-1] |= lo <= 0
    return out
