"""The fast PNG encoder: standard files any reader decodes to the same pixels."""

from __future__ import annotations

import zlib

import imageio.v3 as iio
import numpy as np
import pytest

from render.bop import png_bytes
from render.png import fast_png_bytes


@pytest.mark.parametrize("shape,dtype", [((48, 64), np.uint8), ((48, 64), np.uint16),
                                         ((48, 64, 3), np.uint8), ((1, 1, 3), np.uint8),
                                         ((5, 1), np.uint16)])
def test_round_trip_through_imageio(shape, dtype):
    rng = np.random.default_rng(0)
    image = rng.integers(0, np.iinfo(dtype).max, size=shape, endpoint=True).astype(dtype)
    decoded = iio.imread(fast_png_bytes(image), extension=".png")
    assert decoded.dtype == image.dtype and np.array_equal(decoded, image)


def test_a_noisy_colour_frame_stays_near_pillows_size():
    # A sensor's colour: smooth shading under a few codes of noise.
    y, x = np.mgrid[0:240, 0:320]
    noise = np.random.default_rng(0).normal(0, 2, (240, 320, 3))
    image = np.clip(np.stack([x / 2, y / 2, (x + y) / 4], axis=-1) + noise, 0, 255).astype(np.uint8)
    assert len(fast_png_bytes(image)) < 1.1 * len(png_bytes(image, 1))


@pytest.mark.parametrize("bad", [np.zeros((4, 4), np.float32), np.zeros((4, 4, 4), np.uint8),
                                 np.zeros((0, 4), np.uint8), np.zeros(4, np.uint8)])
def test_other_images_are_refused_by_name(bad):
    with pytest.raises(ValueError, match="image must be"):
        fast_png_bytes(bad)


def test_grey_images_are_deflated_at_zlibs_default_strategy():
    image = np.random.default_rng(1).integers(0, 65535, size=(12, 16), endpoint=True).astype(np.uint16)
    rows = image.astype(">u2").view(np.uint8).reshape(12, -1)
    raw = np.concatenate([np.zeros((12, 1), np.uint8), rows], axis=1).tobytes()  # filter None
    assert zlib.compress(raw, 1) in fast_png_bytes(image)


def test_colour_is_deflated_with_runs_only():
    image = np.random.default_rng(2).integers(0, 255, size=(12, 16, 3), endpoint=True).astype(np.uint8)
    rows = image.reshape(12, -1)
    raw = np.concatenate([np.ones((12, 1), np.uint8), rows[:, :3], rows[:, 3:] - rows[:, :-3]], axis=1)
    deflate = zlib.compressobj(1, zlib.DEFLATED, zlib.MAX_WBITS, 8, zlib.Z_RLE)
    assert deflate.compress(raw.tobytes()) + deflate.flush() in fast_png_bytes(image)
