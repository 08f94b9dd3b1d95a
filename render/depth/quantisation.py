"""Disparity and depth quantisation."""

from __future__ import annotations

import numba
import numpy as np

from render.depth.geometry import depth_to_disparity, disparity_to_depth
from render.depth.state import DepthState


def disparity_quantisation(state: DepthState, rng: np.random.Generator) -> None:
    """Stage: round disparity f b / z to the device's step (Kinect v1: 1/8 px, Handa 2014 /
    Khoshelham and Elberink 2012) and convert back (deterministic; ``rng`` unused). One
    compiled pass, the float32 arithmetic of :func:`disparity_quantisation_reference`."""
    step = np.float32(state.device.disparity_step_px)
    b = state.device.baseline_m
    if step == 0 or b == 0:
        return
    fb = np.float32(state.disparity_fb)
    state.depth = _quantised(np.ascontiguousarray(state.depth), fb, step)


def disparity_quantisation_reference(state: DepthState, rng: np.random.Generator) -> None:
    """:func:`disparity_quantisation` in numpy alone (the reference the compiled pass is
    tested against)."""
    step = np.float32(state.device.disparity_step_px)
    b = state.device.baseline_m
    if step == 0 or b == 0:
        return
    f = state.disparity_focal_px
    disparity = depth_to_disparity(state.depth, f, b)
    disparity = np.round(disparity / step) * step
    state.depth = disparity_to_depth(disparity, f, b)


@numba.njit(cache=True, nogil=True)
def _quantised(z, fb, step):
    """f b / (round(f b / z / step) * step) per pixel, 0 where z <= 0 or the rounded
    disparity is 0 (round half to even, as numpy's), (H, W) float32."""
    h, w = z.shape
    out = np.empty((h, w), dtype=np.float32)
    for i in range(h):
        for j in range(w):
            d = np.rint(fb / z[i, j] / step) * step if z[i, j] > 0 else np.float32(0)
            out[i, j] = fb / d if d > 0 else np.float32(0)
    return out


def millimetre_output(state: DepthState, rng: np.random.Generator) -> None:
    """Stage: round depth to whole millimetres, as the devices' uint16 millimetre streams do
    (OpenNI / Kinect SDK depth format); deterministic. One compiled pass, the float32
    arithmetic of :func:`millimetre_output_reference`."""
    state.depth = _millimetres(np.ascontiguousarray(state.depth, dtype=np.float32))


def millimetre_output_reference(state: DepthState, rng: np.random.Generator) -> None:
    """:func:`millimetre_output` in numpy alone (the reference the compiled pass is tested
    against)."""
    state.depth = (np.round(state.depth * np.float32(1000)) / np.float32(1000)).astype(np.float32)


@numba.njit(cache=True, nogil=True)
def _millimetres(z):
    """round(z * 1000) / 1000 per pixel in float32 (round half to even), (H, W) float32."""
    h, w = z.shape
    out = np.empty((h, w), dtype=np.float32)
    thousand = np.float32(1000)
    for i in range(h):
        for j in range(w):
            out[i, j] = np.rint(z[i, j] * thousand) / thousand
    return out
