"""Which pixels a structured-light camera's block matcher gives a depth, and which it fills.

The Kinect v1 finds each pixel's disparity by correlating a small window of the IR image
(9x9 or 9x7 pixels) with the memorised speckle pattern (Konolige and Mihelich, "Technical
description of Kinect calibration", ROS wiki). A pixel therefore gets a depth when enough of
its window shows the pattern, whether or not the pattern lights the pixel itself, and at a
depth edge the window's own surface wins: the side of an edge away from the projector's shadow
keeps its depth (real frames: a hole on that side at 1-26% of edges, against 55-97% on the
shadow side, docs/references.md). This replaces, for such devices, the agreement test of the Handa 2014
dot-pattern filter (:mod:`render.depth.handa2014`), which drops both sides of every edge.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from render.depth.geometry import depth_to_disparity
from render.depth.noise_field import window_shape
from render.depth.state import DepthState

#: Kinect v1 correlation window, width x height in pixels (Konolige and Mihelich: 9x9 or 9x7;
#: 9x7 assumed). With it, noise correlated over the window gives the real frame's
#: autocorrelation of high-passed depth, 0.75 / 0.41 / 0.19 at lags 1 / 3 / 5 px (docs/references.md).
KINECT_V1_WINDOW = (9, 7)


def correlation_window(state: DepthState, rng: np.random.Generator,
                       window_px: int | list[int] = KINECT_V1_WINDOW, min_lit: float = 0.6,
                       fill_spread_px: float = 0.5) -> None:
    """Stage: the block matcher's validity (deterministic; ``rng`` unused).

    A pixel keeps or gets a depth when at least ``min_lit`` of its window has a depth so far
    (is lit by the pattern and not lost to a dropout); a pixel without one takes the mean
    disparity of its window's valid pixels when they lie on one surface (their disparity
    spread under ``fill_spread_px``), else stays empty. Needs a device baseline.

    Parameters
    ----------
    window_px : int or [width, height]
        The matcher's correlation window (Kinect v1: :data:`KINECT_V1_WINDOW`).
    min_lit : float
        Share of the window that must be valid (assumption: 0.6 lets holes grow by about one
        pixel per side; with the registration's narrowing, a box 1 m before a wall at 2 m then
        leaves a registered shadow 0.67 times f b (1/z_near - 1/z_far), where real registered
        frames show 0.8; tests/render/test_depth_realism.py).
    fill_spread_px : float
        Largest standard deviation of the window's disparities, pixels, that still counts as
        one surface (assumption: a floor at 3 m spreads about 0.15 px over 7 rows, a depth edge
        several pixels).
    """
    b = state.device.baseline_m
    if b == 0:
        return
    if not 0 < min_lit <= 1:
        raise ValueError(f"min_lit must be in (0, 1], got {min_lit!r}")
    wx, wy = window_shape(window_px)
    fb = np.float32(state.disparity_fb)
    z = np.ascontiguousarray(state.depth)
    state.depth = _matched(z, wx, wy, math.ceil((min_lit - 1e-6) * wx * wy), fb,
                           np.float32(fill_spread_px) ** 2)


def correlation_window_reference(state: DepthState, rng: np.random.Generator,
                                 window_px: int | list[int] = KINECT_V1_WINDOW,
                                 min_lit: float = 0.6, fill_spread_px: float = 0.5) -> None:
    """:func:`correlation_window` in numpy alone (the reference the compiled pass is tested
    against): the same validity and fills (the window sums exact in float64 in both, see
    :func:`_window_moments`)."""
    b = state.device.baseline_m
    if b == 0:
        return
    if not 0 < min_lit <= 1:
        raise ValueError(f"min_lit must be in (0, 1], got {min_lit!r}")
    wx, wy = window_shape(window_px)
    fb = np.float32(state.disparity_fb)
    z = state.depth
    valid = z > 0
    keep = window_count(valid, wx, wy) >= math.ceil((min_lit - 1e-6) * wx * wy)
    need = np.flatnonzero(keep & ~valid)
    if need.size:
        m, spread = _window_moments(z, fb, need, wx, wy)
        one_surface = spread < np.float32(fill_spread_px) ** 2
        z.put(need, np.where(one_surface, fb / m, np.float32(0)))
    z[~keep] = 0
    state.depth = z


@numba.njit(cache=True, nogil=True)
def _matched(z, wx, wy, min_count, fb, max_spread_sq):
    """The depth after the matcher's validity test and fill (see :func:`correlation_window`),
    (H, W) float32. Window counts by running sums along rows then columns; the fill's window
    sums of the disparities d = f b / z and of d^2 (rounded to float32) in float64, exact as
    in :func:`_window_moments`, gathered per pixel when few need a fill (about 1-2% of a
    frame, a band around holes), else by running sums as the counts."""
    h, w = z.shape
    count = _valid_count(z, wx, wy)
    need = 0
    for i in range(h):
        for j in range(w):
            need += (count[i, j] >= min_count) & (not z[i, j] > 0)
    out = np.empty((h, w), dtype=np.float32)
    if need == 0:
        for i in range(h):
            for j in range(w):
                out[i, j] = z[i, j] if count[i, j] >= min_count else np.float32(0)
        return out
    disparity = np.empty((h, w), dtype=np.float32)  # f b / z as depth_to_disparity gives it
    for i in range(h):
        for j in range(w):
            disparity[i, j] = fb / z[i, j] if z[i, j] > 0 else np.float32(0)
    many = need * wx * wy > 2 * h * w
    if many:
        total = _box_sum(disparity.astype(np.float64), wx, wy)
        square = _box_sum((disparity * disparity).astype(np.float64), wx, wy)
    for i in range(h):
        for j in range(w):
            if count[i, j] < min_count:
                out[i, j] = 0
            elif z[i, j] > 0:
                out[i, j] = z[i, j]
            elif many:
                out[i, j] = _fill_value(count[i, j], total[i, j], square[i, j], fb,
                                        max_spread_sq)
            else:
                out[i, j] = _gathered_fill(disparity, i, j, wx, wy, fb, max_spread_sq)
    return out


@numba.njit(cache=True, nogil=True)
def _valid_count(z, wx, wy):
    """How many pixels of each pixel's wx x wy window have z > 0, (H, W) uint16 (as
    :func:`window_count`): running sums along rows, then of whole rows along columns."""
    h, w = z.shape
    oy, ox = wy // 2, wx // 2
    rows = np.empty((h, w), dtype=np.uint16)
    for i in range(h):
        run = 0
        for j in range(min(wx - 1 - ox, w)):  # the window of column 0, right of it
            run += z[i, j] > 0
        for j in range(w):
            if j + wx - 1 - ox < w:
                run += z[i, j + wx - 1 - ox] > 0
            rows[i, j] = run
            if j - ox >= 0:
                run -= z[i, j - ox] > 0
    out = np.empty((h, w), dtype=np.uint16)
    acc = np.zeros(w, dtype=np.int32)
    for i in range(min(wy - 1 - oy, h)):
        for j in range(w):
            acc[j] += rows[i, j]
    for i in range(h):
        if i + wy - 1 - oy < h:
            for j in range(w):
                acc[j] += rows[i + wy - 1 - oy, j]
        for j in range(w):
            out[i, j] = acc[j]
        if i - oy >= 0:
            for j in range(w):
                acc[j] -= rows[i - oy, j]
    return out


@numba.njit(cache=True, nogil=True)
def _box_sum(a, wx, wy):
    """Sum of ``a`` (H, W) float64 over each pixel's wx x wy window (centred as scipy's
    ``uniform_filter`` centres it, nothing outside the image): prefix sums along rows, then
    running sums along columns; exact, as a gathered sum, for float32 values whose row sums
    stay within float64's 53 bits (see :func:`_window_moments`)."""
    h, w = a.shape
    oy, ox = wy // 2, wx // 2
    rows = np.empty((h, w), dtype=a.dtype)
    prefix = np.zeros(w + 1, dtype=a.dtype)
    for i in range(h):  # along rows: differences of the row's prefix sums
        for j in range(w):
            prefix[j + 1] = prefix[j] + a[i, j]
        for j in range(w):
            rows[i, j] = prefix[min(j - ox + wx, w)] - prefix[max(j - ox, 0)]
    out = np.empty((h, w), dtype=a.dtype)
    run = np.zeros(w, dtype=a.dtype)
    for i in range(oy + 1 - wy, h):  # along columns: a running sum of whole rows
        add, drop = i + wy - 1 - oy, i - oy - 1  # the row entering, the one leaving
        if add < h:
            run += rows[add]
        if drop >= 0:
            run -= rows[drop]
        if i >= 0:
            out[i] = run
    return out


@numba.njit(cache=True, nogil=True)
def _fill_value(n, total, square, fb, max_spread_sq):
    """f b / mean when the variance of ``n`` disparities (their ``total`` and sum of
    ``square``, float64) is under ``max_spread_sq``, else 0; mean and variance in float32 as
    :func:`_window_moments` computes them."""
    if not n > 0:
        return np.float32(0)
    mean = np.float32(total) / np.float32(n)
    spread = np.float32(square) / np.float32(n) - mean * mean
    return fb / mean if spread < max_spread_sq else np.float32(0)


@numba.njit(cache=True, nogil=True)
def _gathered_fill(disparity, i, j, wx, wy, fb, max_spread_sq):
    """:func:`_fill_value` of the window of (i, j), its valid (> 0) disparities gathered."""
    h, w = disparity.shape
    n, total, square = 0, 0.0, 0.0
    for r in range(max(i - wy // 2, 0), min(i - wy // 2 + wy, h)):
        for c in range(max(j - wx // 2, 0), min(j - wx // 2 + wx, w)):
            d = disparity[r, c]
            n += d > 0
            total += np.float64(d)
            square += np.float64(d * d)
    return _fill_value(n, total, square, fb, max_spread_sq)


def window_count(mask: np.ndarray, wx: int, wy: int) -> np.ndarray:
    """How many pixels of each pixel's wx x wy window (centred as scipy's ``uniform_filter``
    centres it, nothing counted outside the image) are set in ``mask``, (H, W) uint8 or
    uint16. Written as shifted adds of small integers: for the 9x7 window about a seventh of
    the time of scipy's float box filter, and exact."""
    h, w = mask.shape
    dtype = np.uint8 if wx * wy <= 255 else np.uint16
    oy, ox = wy // 2, wx // 2
    wide = np.pad(np.asarray(mask, dtype=bool).view(np.uint8), ((0, 0), (ox, wx - 1 - ox)))
    rows = np.zeros((h, w), dtype=dtype)
    for k in range(wx):
        rows += wide[:, k:k + w]
    tall = np.pad(rows, ((oy, wy - 1 - oy), (0, 0)))
    out = np.zeros((h, w), dtype=dtype)
    for k in range(wy):
        out += tall[k:k + h]
    return out


def _window_moments(z: np.ndarray, fb: np.float32, index: np.ndarray, wx: int, wy: int):
    """Mean and variance of the disparities d = f b / z of the valid (> 0) depths ``z`` in the
    wx x wy window (centred as scipy's ``uniform_filter`` centres it, nothing outside the
    image) of the pixels at flat ``index``, each (N,) float32, pixels and pixels squared.

    The window sums of d and of d^2 (each rounded to float32) are taken in float64, where
    they are exact (in the working range: disparities of a few pixels and more, rows of
    hundreds of pixels) and so independent of the order of summation; mean and variance
    follow in float32. The windows are gathered, in chunks.
    """
    h, w = z.shape
    d = depth_to_disparity(z, 1.0, float(fb))
    oy, ox = wy // 2, wx // 2
    padded = np.pad(d, ((oy, wy - 1 - oy), (ox, wx - 1 - ox)))
    pw = w + wx - 1
    offsets = (np.arange(wy)[:, None] * pw + np.arange(wx)[None, :]).ravel()
    count, total, square = (np.empty(index.size, dtype=np.float32) for _ in range(3))
    for start in range(0, index.size, 4096):
        part = slice(start, start + 4096)
        rows, cols = np.divmod(index[part], w)
        corner = rows * pw + cols  # the window's top-left sample in the padded image
        values = padded.ravel().take(corner[:, None] + offsets[None, :])
        count[part] = np.count_nonzero(values, axis=1)
        total[part] = values.astype(np.float64).sum(axis=1)
        square[part] = (values * values).astype(np.float64).sum(axis=1)
    mean = total / count
    return mean, square / count - mean * mean
