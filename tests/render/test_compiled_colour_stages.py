"""The compiled colour-stage kernels give the bits of the numpy and scipy expressions they
stand for (the bytes of a sensorised dataset must not depend on which computes them)."""

from __future__ import annotations

import types

import colour_demosaicing
import numpy as np
import pytest
from scipy.ndimage import correlate1d

from render.colour import cfa, foi2008
from render.colour.lut import _DECODE, linear_form, lookup_response, times_matrix


def bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a).view(np.uint32)


def numpy_times_matrix(rgb, matrix):
    m = np.asarray(matrix, dtype=rgb.dtype)
    out = rgb[..., 0:1] * m[0]
    out += rgb[..., 1:2] * m[1]
    out += rgb[..., 2:3] * m[2]
    return out


def test_times_matrix_gives_the_numpy_sum_in_its_order():
    rng = np.random.default_rng(0)
    rgb = (rng.standard_normal((61, 47, 3)) * 3).astype(np.float32)
    rgb[0, 0] = [np.nan, np.inf, -0.0]
    matrix = rng.standard_normal((3, 3)).astype(np.float32)
    for m in (matrix, matrix.T):  # contiguous or not
        got = times_matrix(rgb, m)
        assert got.dtype == np.float32 and got.shape == rgb.shape
        assert np.array_equal(bits(got), bits(numpy_times_matrix(rgb, m)))
    assert np.array_equal(times_matrix(rgb.astype(np.float64), matrix),  # other dtypes: numpy
                          numpy_times_matrix(rgb.astype(np.float64), matrix), equal_nan=True)


def test_linear_lookup_is_the_decoded_codes_times_the_matrix():
    codes = np.random.default_rng(1).integers(0, 256, (40, 30, 3), dtype=np.uint8)
    matrix = linear_form("FL2", "webcam_cmos")
    assert matrix is not None
    want = numpy_times_matrix(_DECODE[codes], matrix)
    assert np.array_equal(bits(lookup_response(codes, "FL2", "webcam_cmos")), bits(want))


@pytest.mark.parametrize("sigma_px", [0.75, 0.9, 2.0])
@pytest.mark.parametrize("shape", [(3, 48, 64), (1, 7, 9)])
def test_correlated_field_gives_scipy_correlate1d_bits(sigma_px, shape):
    radius = int(np.ceil(3 * sigma_px))
    kernel = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma_px) ** 2)
    kernel = (kernel / np.sqrt((kernel**2).sum())).astype(np.float32)
    planes = np.random.default_rng(2).standard_normal(shape, dtype=np.float32)
    want = correlate1d(correlate1d(planes, kernel, axis=2, mode="reflect"), kernel, axis=1,
                       mode="reflect")
    got = foi2008._correlate(planes, kernel[radius:].astype(np.float64))
    assert np.array_equal(bits(got), bits(want))


def numpy_noise(raw, mosaic, rng, full_well_e, read_noise_e, sites, correlation_px):
    fw = np.float32(full_well_e)
    electrons = np.maximum(raw, 0) * fw
    sigma = np.sqrt(electrons + np.float32(read_noise_e) ** 2)
    if not mosaic:
        sigma = sigma / np.sqrt(np.asarray(sites, dtype=np.float32))
    normal = foi2008._normal_field(rng, raw.shape, float(correlation_px))
    return np.clip((electrons + sigma * normal) / fw, 0, 1).astype(np.float32)


@pytest.mark.parametrize(("shape", "correlation_px"), [((40, 52, 3), 0.0), ((40, 52, 3), 0.9),
                                                        ((40, 52), 0.0)])
def test_sensor_noise_gives_the_numpy_expression_bits(shape, correlation_px):
    raw = np.random.default_rng(3).random(shape, dtype=np.float32) * 1.2 - 0.1
    mosaic = len(shape) == 2
    want = numpy_noise(raw, mosaic, np.random.default_rng(5), 4000.0, 8.0, (1, 2, 1), correlation_px)
    state = types.SimpleNamespace(cfa=raw.copy() if mosaic else None,
                                  linear=None if mosaic else raw.copy())
    foi2008.sensor_noise(state, np.random.default_rng(5), 4000.0, 8.0, (1, 2, 1), correlation_px)
    got = state.cfa if mosaic else state.linear
    assert got.shape == shape and np.array_equal(bits(got), bits(want))


@pytest.mark.parametrize("pattern", ["RGGB", "BGGR", "GRBG", "GBRG"])
@pytest.mark.parametrize("shape", [(40, 52), (7, 9)])
def test_malvar_demosaic_gives_colour_demosaicing_bits(pattern, shape):
    mosaic = np.random.default_rng(6).random(shape, dtype=np.float32)
    p = cfa._DEMOSAIC_PAD
    want = colour_demosaicing.demosaicing_CFA_Bayer_Malvar2004(np.pad(mosaic, p, mode="reflect"), pattern)
    want = np.clip(want[p:-p, p:-p], 0, None).astype(np.float32)
    got = cfa.demosaic_cfa(mosaic, pattern, "malvar2004")
    assert got.shape == shape + (3,) and np.array_equal(bits(got), bits(want))
