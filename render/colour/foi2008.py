"""Raw sensor noise after Foi, Trimeche, Katkovnik and Egiazarian 2008, "Practical
Poissonian-Gaussian noise modeling and fitting for single-image raw-data" (IEEE TIP 17):
signal-dependent shot noise and signal-independent read noise, in the heteroscedastic
Gaussian approximation."""

from __future__ import annotations

import numba
import numpy as np

from render.colour.state import ColourState


def sensor_noise(state: ColourState, rng: np.random.Generator, full_well_e: float = 10000.0,
                 read_noise_e: float = 5.0, sites: tuple[float, float, float] = (1, 1, 1),
                 correlation_px: float = 0.0) -> None:
    """Stage: Poisson-Gaussian raw noise (Foi et al. 2008, heteroscedastic Gaussian
    approximation): a signal of s electrons gets standard deviation sqrt(s + read^2); raw 1
    is a full well, where the sensor saturates. Applied to the mosaic when there is one.

    Without a mosaic, ``sites`` gives how many photosites each output value of R, G, B
    averages (a 2x2 Bayer quad binned to one RGB pixel: 1, 2, 1), dividing that channel's
    variance; ``correlation_px`` > 0 correlates the noise over neighbouring pixels (a
    Gaussian of that standard deviation, per-pixel variance kept), as a camera's scaler and
    noise reduction leave it. Both apply to the noise only, not to the image.
    """
    fw = np.float32(full_well_e)
    raw = state.cfa if state.cfa is not None else state.linear
    channels = 1 if raw.ndim == 2 else raw.shape[-1]
    scale = np.ones(channels, np.float32)
    if state.cfa is None:
        sites = np.asarray(sites, dtype=np.float32)
        if sites.shape != (3,) or not np.all(sites >= 1):
            raise ValueError(f"sensor_noise sites must be three numbers >= 1, got {sites.tolist()}")
        scale = np.sqrt(sites)
    normal = _normal_field(rng, raw.shape, float(correlation_px))
    flat = np.ascontiguousarray(raw, dtype=np.float32).reshape(-1, channels)
    noisy = _noisy(flat, normal.reshape(-1, channels), fw, np.float32(read_noise_e) ** 2,
                   scale, state.cfa is None).reshape(raw.shape)
    if state.cfa is not None:
        state.cfa = noisy
    else:
        state.linear = noisy


@numba.njit(cache=True, nogil=True)
def _noisy(raw, normal, fw, read2, scale, divide):
    """The noisy raw values (N, C) float32 of raw values (N, C) float32 and unit normal draws
    (N, C): electrons ``e = max(raw, 0) * fw``, standard deviation ``sqrt(e + read2)``
    (divided by ``scale`` per channel when ``divide``), the result clipped to [0, 1];
    float32 throughout, each operation rounded (the order of numpy's expression)."""
    out = np.empty(raw.shape, dtype=np.float32)
    zero, one = np.float32(0), np.float32(1)
    for p in range(raw.shape[0]):
        for c in range(raw.shape[1]):
            x = raw[p, c]
            if x < zero:
                x = zero
            e = x * fw
            sigma = np.sqrt(e + read2)
            if divide:
                sigma = sigma / scale[c]
            v = (e + sigma * normal[p, c]) / fw
            if v < zero:
                v = zero
            elif v > one:
                v = one
            out[p, c] = v
    return out


def _normal_field(rng: np.random.Generator, shape: tuple[int, ...],
                  sigma_px: float) -> np.ndarray:
    """Unit-variance Gaussian noise of ``shape`` (H, W[, C]) float32, correlated over rows and
    columns by a Gaussian of ``sigma_px`` (0: white). The 1-D kernel (radius 3 sigma) has unit
    L2 norm, so the separable 2-D filter keeps the variance at 1; channels are filtered as
    contiguous planes (:func:`_correlate`)."""
    if sigma_px <= 0:
        return rng.standard_normal(shape, dtype=np.float32)
    radius = int(np.ceil(3 * sigma_px))
    kernel = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma_px) ** 2)
    kernel = (kernel / np.sqrt((kernel**2).sum())).astype(np.float32)
    planes = rng.standard_normal((int(np.prod(shape[2:])),) + tuple(shape[:2]), dtype=np.float32)
    field = _correlate(planes, kernel[radius:].astype(np.float64))
    return np.moveaxis(field, 0, -1).reshape(shape)


@numba.njit(cache=True, nogil=True)
def _correlate(planes, half):
    """``planes`` (C, H, W) float32 correlated with a symmetric kernel along rows, then along
    columns, each pass rounded to float32 (as scipy.ndimage.correlate1d with mode "reflect"
    does it: sums in float64, the centre first, then the pairs of samples from the outermost
    in; borders mirrored, the edge sample repeated). ``half`` (r + 1,) float64: the centre
    weight and the weights 1..r pixels out."""
    c, h, w = planes.shape
    r = half.shape[0] - 1
    rows = np.empty((c, h, w), dtype=np.float32)
    line = np.empty(w + 2 * r, dtype=np.float64)
    acc = np.empty(w, dtype=np.float64)
    for k in range(c):
        for i in range(h):
            _mirrored(planes[k, i, :], line, r)
            for j in range(w):
                acc[j] = line[j + r] * half[0]
            for d in range(r, 0, -1):
                for j in range(w):
                    acc[j] += (line[j + r - d] + line[j + r + d]) * half[d]
            for j in range(w):
                rows[k, i, j] = np.float32(acc[j])
    out = np.empty((c, h, w), dtype=np.float32)
    for k in range(c):
        for i in range(h):  # whole rows at a time: the sums of every column at once
            for j in range(w):
                acc[j] = np.float64(rows[k, i, j]) * half[0]
            for d in range(r, 0, -1):
                above, below = _mirror(i - d, h), _mirror(i + d, h)
                for j in range(w):
                    acc[j] += (np.float64(rows[k, above, j]) + np.float64(rows[k, below, j])) * half[d]
            for j in range(w):
                out[k, i, j] = np.float32(acc[j])
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def _mirror(m, n):
    """Index ``m`` of a line of ``n`` samples mirrored at its ends (``-1`` is 0, ``n`` is
    ``n - 1``; |m| < 2 n)."""
    if m < 0:
        return -1 - m
    if m >= n:
        return 2 * n - 1 - m
    return m


@numba.njit(cache=True, nogil=True, inline="always")
def _mirrored(values, line, r):
    """``values`` (n,) into ``line`` (n + 2 r,) float64 with r samples mirrored each side
    (``d c b a | a b c d | d c b a``; r <= n)."""
    n = values.shape[0]
    for m in range(n):
        line[m + r] = values[m]
    for m in range(r):
        line[r - 1 - m] = values[m]
        line[n + r + m] = values[n - 1 - m]
