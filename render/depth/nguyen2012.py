"""Kinect v1 noise after Nguyen, Izadi and Lovell 2012, "Modeling Kinect sensor noise for
improved 3D reconstruction and tracking" (3DIMPVT): axial and lateral standard deviations as
functions of depth and of the angle between surface normal and viewing ray."""

from __future__ import annotations

import numba
import numpy as np

from render.depth.geometry import angle_term
from render.depth.noise_field import correlated_normal, correlated_normal_reference
from render.depth.state import DepthState


def axial_sigma_from_term(z: np.ndarray, term: np.ndarray) -> np.ndarray:
    """:func:`axial_sigma` given the angle term (:func:`angle_term`) instead of theta."""
    z = np.asarray(z, dtype=np.float32)
    term = np.asarray(term, dtype=np.float32)
    if z.ndim == 0 or np.broadcast_shapes(z.shape, term.shape) != z.shape:
        safe = np.maximum(z, np.float32(1e-6))
        return (0.0012 + 0.0019 * (z - 0.4) ** 2 + 0.0001 / np.sqrt(safe) * term**2).astype(
            np.float32)
    sigma = z - np.float32(0.4)  # in place, the same operations in the same order
    sigma *= sigma
    sigma *= np.float32(0.0019)
    sigma += np.float32(0.0012)
    angular = np.maximum(z, np.float32(1e-6))
    np.sqrt(angular, out=angular)
    np.divide(np.float32(0.0001), angular, out=angular)
    angular *= np.square(term, dtype=np.float32)
    sigma += angular
    return sigma


def axial_sigma(z: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Axial noise, metres: 0.0012 + 0.0019 (z - 0.4)^2 + 0.0001 / sqrt(z) * theta^2 /
    (pi/2 - theta)^2 (Nguyen et al. 2012, eq. for sigma_z; z in metres, theta in radians).

    Parameters
    ----------
    z : array, metres (> 0)
    theta : array, radians, broadcastable with ``z``
    """
    return axial_sigma_from_term(z, angle_term(theta))


def lateral_sigma_px(theta: np.ndarray) -> np.ndarray:
    """Lateral noise, pixels: 0.8 + 0.035 theta / (pi/2 - theta) (Nguyen et al. 2012)."""
    return lateral_sigma_from_term(angle_term(theta))


def lateral_sigma_from_term(term: np.ndarray) -> np.ndarray:
    """:func:`lateral_sigma_px` given the angle term (:func:`angle_term`)."""
    sigma = term * np.float32(0.035)
    sigma += np.float32(0.8)
    return sigma


def axial_noise(state: DepthState, rng: np.random.Generator, scale: float = 1.0,
                subtract_quantisation: bool = True, window_px: int | list[int] = 1) -> None:
    """Stage: add zero-mean Gaussian noise with the Nguyen 2012 axial sigma.

    Parameters
    ----------
    scale : float
        Multiplier of sigma (1 for a Kinect v1; smaller for a quieter device, assumption).
    window_px : int or [width, height]
        Window over which the noise is correlated (:mod:`render.depth.noise_field`; 1: white).
        Nguyen et al. report the per-pixel sigma, which the window leaves unchanged.
    subtract_quantisation : bool
        Nguyen et al. measured the quantised output. When the disparity quantisation stage also
        runs, the Gaussian gets the variance left after the quantisation's own q^2 / 12
        (uniform quantiser; q the depth step of one disparity quantum), so the total matches
        the published curve.
    """
    z = state.depth
    step = state.device.disparity_step_px
    quantised = (subtract_quantisation and step > 0 and state.device.baseline_m > 0
                 and "disparity_quantisation" in state.enabled_stages)
    q = step / state.disparity_fb if quantised else 0.0
    term = state.angle_term
    noise = correlated_normal(rng, z.shape, window_px)
    state.depth = _add_axial_noise(np.ascontiguousarray(z), term, noise, np.float32(scale),
                                   scale != 1, np.float32(q), quantised)


def axial_noise_reference(state: DepthState, rng: np.random.Generator, scale: float = 1.0,
                          subtract_quantisation: bool = True,
                          window_px: int | list[int] = 1) -> None:
    """:func:`axial_noise` in numpy alone (the reference the compiled pass is tested
    against): the same draws and float32 operations, so the same depth bit for bit."""
    z = state.depth
    valid = z > 0
    sigma = axial_sigma_from_term(z, state.angle_term)
    if scale != 1:
        sigma *= np.float32(scale)
    step = state.device.disparity_step_px
    if (subtract_quantisation and step > 0 and state.device.baseline_m > 0
            and "disparity_quantisation" in state.enabled_stages):
        q = z * z
        q *= np.float32(step / state.disparity_fb)
        q *= q
        q /= np.float32(12)
        sigma *= sigma
        sigma -= q
        np.maximum(sigma, np.float32(0), out=sigma)
        np.sqrt(sigma, out=sigma)
    noise = correlated_normal_reference(rng, z.shape, window_px)
    noise *= sigma
    noise += z
    np.maximum(noise, np.float32(1e-4), out=noise)
    noise[~valid] = 0
    state.depth = noise


@numba.njit(cache=True, nogil=True)
def _add_axial_noise(z, term, noise, scale, scaled, q_per_z2, quantised):
    """z + sigma * noise per pixel (at least 0.1 mm; 0 where z <= 0), written into ``noise``:
    the float32 operations of :func:`axial_noise_reference` in the same order, one pass.
    ``q_per_z2`` is the depth step of one disparity quantum per z^2."""
    h, w = z.shape
    for i in range(h):
        for j in range(w):
            d = z[i, j]
            if not d > 0:
                noise[i, j] = np.float32(0)
                continue
            sigma = d - np.float32(0.4)
            sigma = sigma * sigma * np.float32(0.0019) + np.float32(0.0012)
            t = term[i, j]
            sigma = sigma + np.float32(0.0001) / np.sqrt(max(d, np.float32(1e-6))) * (t * t)
            if scaled:
                sigma = sigma * scale
            if quantised:
                q = d * d * q_per_z2
                q = q * q / np.float32(12)
                sigma = np.sqrt(max(sigma * sigma - q, np.float32(0)))
            noise[i, j] = max(noise[i, j] * sigma + d, np.float32(1e-4))
    return noise


def lateral_noise(state: DepthState, rng: np.random.Generator,
                  edge_threshold_m: float = 0.05, window_px: int | list[int] = 1) -> None:
    """Stage: Gaussian pixel shifts with the Nguyen 2012 lateral sigma (grows with the angle),
    resampled as in :func:`render.depth.handa2014.lateral_jitter`; ``window_px`` correlates
    the shifts of neighbouring pixels (:mod:`render.depth.noise_field`; 1: independent)."""
    shape = (state.intrinsics.height, state.intrinsics.width)
    du = correlated_normal(rng, shape, window_px)
    dv = correlated_normal(rng, shape, window_px)
    _times_lateral_sigma(du, dv, state.angle_term)
    state.shift(du, dv, edge_threshold_m)


def lateral_noise_reference(state: DepthState, rng: np.random.Generator,
                            edge_threshold_m: float = 0.05,
                            window_px: int | list[int] = 1) -> None:
    """:func:`lateral_noise` in numpy alone (the reference the compiled pass is tested
    against; the same draws and shifts bit for bit)."""
    shape = (state.intrinsics.height, state.intrinsics.width)
    sigma = lateral_sigma_from_term(state.angle_term)
    du = correlated_normal_reference(rng, shape, window_px)
    dv = correlated_normal_reference(rng, shape, window_px)
    du *= sigma
    dv *= sigma
    state.shift(du, dv, edge_threshold_m)


@numba.njit(cache=True, nogil=True)
def _times_lateral_sigma(du, dv, term):
    """Multiply ``du`` and ``dv`` (H, W) float32 in place by :func:`lateral_sigma_from_term`
    of ``term`` (the same float32 operations)."""
    h, w = term.shape
    for i in range(h):
        for j in range(w):
            sigma = term[i, j] * np.float32(0.035) + np.float32(0.8)
            du[i, j] *= sigma
            dv[i, j] *= sigma
