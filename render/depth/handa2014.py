"""Kinect v1 effects after Handa, Whelan, McDonald and Davison 2014 (ICL-NUIM, "simkinect"):
Gaussian pixel shifts and the 9x9 window validity filter over a speckle dot pattern.

Re-derived from the published description (docs/references.md) and vectorised; no code is copied. The
reference implementation loops over pixels in Python (about 1.5 s per 640x480 frame); here the
fixed dot pattern's neighbourhoods are precomputed once per image size, so a frame costs a few
gathers and bincounts.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from render.depth.geometry import depth_to_disparity, disparity_to_depth
from render.depth.noise_field import correlated_normal
from render.depth.state import DepthState

#: Window of the validity filter, pixels (Handa et al. 2014: 9x9).
WINDOW = 9
#: Fraction of a window's dots that must be valid and agree: more than 1 / 1.2 (Handa 2014).
VALID_FRACTION = 1 / 1.2
#: Largest weighted disparity deviation from the window mean that still agrees, pixels (Handa).
INLIER_DISTANCE_PX = 0.1
#: Weight of a dot at distance r from the window centre: 1 / (1.44 r^2) (Handa 2014); the centre
#: itself is weighted 1 (assumption: the published weight is undefined at r = 0).
WEIGHT_SCALE = 1.44
#: A kept dot's disparity fills pixels within r^2 <= 9 of it, nearest dot first (Handa 2014).
FILL_RADIUS_SQ = 9


def lateral_jitter(state: DepthState, rng: np.random.Generator, sigma_px: float = 0.5,
                   edge_threshold_m: float = 0.05, window_px: int | list[int] = 1) -> None:
    """Stage: shift every pixel by a Gaussian offset and resample.

    Parameters
    ----------
    sigma_px : float
        Standard deviation of the shifts along each axis, pixels (Handa 2014: 0.5).
    edge_threshold_m : float
        Above this spread of neighbours, nearest instead of bilinear resampling (assumption:
        a structured-light camera does not produce mixed depths between surfaces).
    window_px : int or [width, height]
        Window over which the shifts are correlated (:mod:`render.depth.noise_field`; 1:
        independent per pixel, as Handa 2014).
    """
    shape = (state.intrinsics.height, state.intrinsics.width)
    du = correlated_normal(rng, shape, window_px)
    dv = correlated_normal(rng, shape, window_px)
    du *= np.float32(sigma_px)
    dv *= np.float32(sigma_px)
    state.shift(du, dv, edge_threshold_m)


def speckle_pattern(height: int, width: int, cell_px: int = 3, pattern_seed: int = 0) -> np.ndarray:
    """A pseudo-random IR dot pattern: one dot at a random place in every ``cell_px`` square.

    A jittered grid spreads dots evenly with no regular lattice, like the Kinect's diffractive
    pattern (density 1 / cell_px^2; 3 px cells give about 0.11 dots per pixel, assumption). The
    pattern is a property of the device, so it has its own seed, not the frame's.

    Returns
    -------
    (H, W) bool
    """
    return _speckle_pattern(int(height), int(width), int(cell_px), int(pattern_seed)).copy()


@lru_cache(maxsize=8)
def _speckle_pattern(height: int, width: int, cell_px: int, pattern_seed: int) -> np.ndarray:
    if cell_px < 1:
        raise ValueError(f"cell_px must be at least 1, got {cell_px}")
    rng = np.random.default_rng(pattern_seed)
    rows = np.arange(0, height, cell_px)
    cols = np.arange(0, width, cell_px)
    r = rows[:, None] + rng.integers(0, cell_px, (len(rows), len(cols)))
    c = cols[None, :] + rng.integers(0, cell_px, (len(rows), len(cols)))
    keep = (r < height) & (c < width)
    pattern = np.zeros((height, width), dtype=bool)
    pattern[r[keep], c[keep]] = True
    return pattern


@dataclass(frozen=True)
class _Neighbourhoods:
    """Precomputed structure of a dot pattern (per image size)."""

    dots: np.ndarray  # (N,) flat indices of dots whose whole window is inside the image
    pair_centre: np.ndarray  # (P,) index into dots
    pair_pixel: np.ndarray  # (P,) flat pixel index of a dot inside that window
    pair_weight: np.ndarray  # (P,) float32 weight of that dot
    n_dots: np.ndarray  # (N,) dots per window
    fill_candidates: np.ndarray  # (H*W, K) index into dots (N = none), nearest first


@lru_cache(maxsize=8)
def _neighbourhoods(height: int, width: int, cell_px: int, pattern_seed: int) -> _Neighbourhoods:
    pattern = _speckle_pattern(height, width, cell_px, pattern_seed)
    half = WINDOW // 2
    rr, cc = np.nonzero(pattern)
    inside = (rr >= half) & (rr < height - half) & (cc >= half) & (cc < width - half)
    rr, cc = rr[inside], cc[inside]
    n = len(rr)
    centres, pixels, weights = [], [], []
    for dy in range(-half, half + 1):  # 81 offsets, each vectorised over all dots
        for dx in range(-half, half + 1):
            hit = pattern[rr + dy, cc + dx]
            idx = np.nonzero(hit)[0]
            r2 = dy * dy + dx * dx
            centres.append(idx)
            pixels.append((rr[idx] + dy) * width + cc[idx] + dx)
            weights.append(np.full(len(idx), 1.0 if r2 == 0 else 1.0 / (WEIGHT_SCALE * r2)))
    pair_centre = np.concatenate(centres).astype(np.intp)
    dot_id = np.full(height * width, n, dtype=np.int32)
    dot_id[rr * width + cc] = np.arange(n, dtype=np.int32)
    offsets = sorted((dy * dy + dx * dx, dy, dx) for dy in range(-3, 4) for dx in range(-3, 4)
                     if dy * dy + dx * dx <= FILL_RADIUS_SQ)
    padded = np.pad(dot_id.reshape(height, width), 3, constant_values=n)
    cand = np.stack([padded[3 + dy:3 + dy + height, 3 + dx:3 + dx + width].ravel()
                     for _, dy, dx in offsets], axis=1)
    # Keep, per pixel, only the columns that can hold a dot: sort "none" to the end, stably.
    order = np.argsort(cand == n, axis=1, kind="stable")
    cand = np.take_along_axis(cand, order, axis=1)
    k = int(np.max(np.sum(cand < n, axis=1)))
    return _Neighbourhoods(
        dots=(rr * width + cc).astype(np.intp),
        pair_centre=pair_centre,
        pair_pixel=np.concatenate(pixels).astype(np.intp),
        pair_weight=np.concatenate(weights).astype(np.float32),
        n_dots=np.bincount(pair_centre, minlength=n),
        fill_candidates=np.ascontiguousarray(cand[:, :max(k, 1)]),
    )


def window_filter(disparity: np.ndarray, cell_px: int = 3, pattern_seed: int = 0) -> np.ndarray:
    """The 9x9 window validity filter of Handa 2014 over a speckle pattern.

    At each dot, the window's valid dots must be more than 1/1.2 of its dots, and as many must
    agree with the window's mean disparity (weighted deviation under 0.1 px); a dot that passes
    keeps its disparity and lends it to the pixels within r^2 <= 9, the nearest kept dot first.
    Everything else becomes invalid. The window mean is taken over the window's valid dots (the
    pixels the pattern lights), an estimate of the mean over all its pixels that costs one
    bincount instead of two box filters.

    Parameters
    ----------
    disparity : (H, W) float32, pixels (0 = none)

    Returns
    -------
    (H, W) float32, pixels (0 = none)
    """
    h, w = disparity.shape
    nb = _neighbourhoods(h, w, int(cell_px), int(pattern_seed))
    n = len(nb.dots)
    flat = np.ascontiguousarray(disparity, dtype=np.float32).ravel()
    q = flat.take(nb.pair_pixel)
    q_valid = q > 0
    n_valid = np.bincount(nb.pair_centre, weights=q_valid, minlength=n)
    sums = np.bincount(nb.pair_centre, weights=q, minlength=n)
    mean = np.divide(sums, n_valid, out=np.zeros_like(sums), where=n_valid > 0)
    deviation = np.abs(q - mean.astype(np.float32).take(nb.pair_centre))
    agree = q_valid & (deviation * nb.pair_weight < np.float32(INLIER_DISTANCE_PX))
    n_agree = np.bincount(nb.pair_centre, weights=agree, minlength=n)
    need = nb.n_dots * VALID_FRACTION
    centre_value = flat.take(nb.dots)
    kept = (n_valid > need) & (n_agree > need) & (centre_value > 0)
    return _fill(kept, centre_value, nb.fill_candidates).reshape(h, w)


def _fill(kept: np.ndarray, value: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """Each pixel takes the value of its nearest kept dot among ``candidates`` (nearest first;
    index ``len(kept)`` = none), or 0. Columns are tried one at a time on the pixels still
    unfilled, so a frame costs little more than one gather."""
    kept_ext = np.append(kept, False)
    value_ext = np.append(value, np.float32(0)).astype(np.float32)
    out = np.zeros(candidates.shape[0], dtype=np.float32)
    todo = np.arange(candidates.shape[0])
    for k in range(candidates.shape[1]):  # at most ~8 columns, each vectorised
        cand = candidates[todo, k] if k else candidates[:, 0]
        hit = kept_ext.take(cand)
        out[todo[hit]] = value_ext.take(cand[hit])
        todo = todo[~hit]
        if todo.size == 0:
            break
    return out


def dot_pattern_filter(state: DepthState, rng: np.random.Generator, cell_px: int = 3,
                       pattern_seed: int = 0) -> None:
    """Stage: the Handa 2014 window filter, applied in disparity (deterministic; ``rng``
    unused). Needs a device baseline; without one it does nothing."""
    b = state.device.baseline_m
    if b == 0:
        return
    f = state.disparity_focal_px
    disparity = window_filter(depth_to_disparity(state.depth, f, b), cell_px, pattern_seed)
    state.depth = disparity_to_depth(disparity, f, b)
