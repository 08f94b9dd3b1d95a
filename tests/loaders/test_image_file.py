"""The image and mask reader every BOP reader uses, and the camera-matrix checks of
``Intrinsics.from_K`` and of recognition."""

from __future__ import annotations

import re

import imageio.v3 as iio
import numpy as np
import pytest

from recognition.cloud import check_intrinsics
from recognition.intrinsics import read_intrinsics
from render import image_file
from render.image_file import read_image, read_mask
from sim.camera import Intrinsics


def _mask(values=(0, 255), dtype=np.uint8) -> np.ndarray:
    mask = np.full((6, 8), values[0], dtype)
    mask[1:4, 2:6] = values[1]
    return mask


@pytest.mark.parametrize("values, dtype", [((0, 1), np.uint8), ((0, 255), np.uint8),
                                           ((0, 65535), np.uint16), ((0, 1), bool),
                                           ((0, 0), np.uint8), ((255, 255), np.uint8)])
def test_a_mask_reads_alike_in_every_binary_encoding(tmp_path, values, dtype):
    iio.imwrite(tmp_path / "m.png", _mask(values, dtype))
    got = read_mask(tmp_path / "m.png", (6, 8))
    assert got.dtype == bool
    np.testing.assert_array_equal(got, _mask(values, dtype) != 0)


def test_a_grey_mask_in_three_equal_channels_reads_as_one(tmp_path):
    iio.imwrite(tmp_path / "m.png", np.repeat(_mask()[..., None], 3, -1))
    np.testing.assert_array_equal(read_mask(tmp_path / "m.png", (6, 8)), _mask() > 0)


@pytest.mark.parametrize("image, shape, words", [
    (_mask((0, 1)) * np.arange(48, dtype=np.uint8).reshape(6, 8), (6, 8), "must be binary"),
    (_mask(), (8, 6), "mask is 8 x 6 pixels, its image is 6 x 8"),
    (np.dstack([_mask(), _mask() * 0, _mask()]), (6, 8), "one channel"),
])
def test_a_mask_that_is_none_is_a_named_error(tmp_path, image, shape, words):
    iio.imwrite(tmp_path / "m.png", image)
    with pytest.raises(ValueError, match=r"m\.png: .*" + re.escape(words)):
        read_mask(tmp_path / "m.png", shape)


def test_images_above_the_cap_are_refused_from_the_header(tmp_path, monkeypatch):
    iio.imwrite(tmp_path / "big.png", np.zeros((10, 20), np.uint8))
    assert read_image(tmp_path / "big.png").shape == (10, 20)
    monkeypatch.setattr(image_file, "MAX_IMAGE_PIXELS", 199)
    with pytest.raises(ValueError, match=r"big\.png: image of 20 x 10 pixels is larger than"):
        read_image(tmp_path / "big.png")


def test_what_is_no_image_file_is_a_named_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="none.png: no such file"):
        read_image(tmp_path / "none.png")
    (tmp_path / "dir.png").mkdir()
    with pytest.raises(ValueError, match="dir.png: not a regular file"):
        read_image(tmp_path / "dir.png")
    noise = np.random.default_rng(0).integers(0, 65535, (60, 80), dtype=np.uint16)
    iio.imwrite(tmp_path / "cut.png", noise)
    data = (tmp_path / "cut.png").read_bytes()
    (tmp_path / "cut.png").write_bytes(data[:len(data) // 2])
    with pytest.raises(ValueError, match=r"cut\.png: not a readable depth image"):
        read_image(tmp_path / "cut.png", "depth image")


GOOD = [[500.0, 0.0, 31.5], [0.0, 510.0, 23.5], [0.0, 0.0, 1.0]]


@pytest.mark.parametrize("name, pixels", [
    ("grey.png", np.arange(48, dtype=np.uint8).reshape(6, 8)),
    ("rgb.png", np.arange(144, dtype=np.uint8).reshape(6, 8, 3)),
    ("rgba.png", np.arange(192, dtype=np.uint8).reshape(6, 8, 4)),
    ("depth.png", (np.arange(48, dtype=np.uint16) * 1361).reshape(6, 8)),
    ("rgb.jpg", np.arange(144, dtype=np.uint8).reshape(6, 8, 3)),
    ("grey.jpg", np.arange(48, dtype=np.uint8).reshape(6, 8)),
    ("frames.png", np.arange(96, dtype=np.uint8).reshape(2, 6, 8))])  # animated: through imageio
def test_images_read_as_imageio_reads_them(tmp_path, name, pixels):
    path = tmp_path / name
    iio.imwrite(path, pixels, **({"is_batch": True} if name == "frames.png" else {}))
    want = iio.imread(path)
    got = read_image(path)
    assert got.dtype == want.dtype and got.flags.writeable
    np.testing.assert_array_equal(got, want)


def test_from_k_reads_a_pinhole_matrix():
    k = Intrinsics.from_K(GOOD, 64, 48)
    assert (k.fx, k.fy, k.cx, k.cy, k.width, k.height) == (500.0, 510.0, 31.5, 23.5, 64, 48)
    np.testing.assert_array_equal(k.K, GOOD)


@pytest.mark.parametrize("change, words", [
    (lambda K: K.T, "cam: the last row of a camera matrix must be [0, 0, 1]"),
    (lambda K: K + np.diag([0.0, 0.0, 1.0]), "cam: the last row"),
    (lambda K: K + [[0, 1.5, 0], [0, 0, 0], [0, 0, 0]], "cam: the camera matrix must have zero skew"),
    (lambda K: K * [[-1], [1], [1]], "cam: focal lengths must be positive"),
    (lambda K: K + [[0, 0, 40], [0, 0, 0], [0, 0, 0]], "cam: the principal point (71.5, 23.5)"),
    (lambda K: K + [[0, 0, 0], [0, 0, -24.1], [0, 0, 0]], "inside the 64 x 48 image"),
    (lambda K: K * np.nan, "cam must be a finite 3x3 matrix"),
    (lambda K: K[:2], "cam must be a finite 3x3 matrix"),
])
def test_from_k_refuses_what_is_no_pinhole_camera(change, words):
    with pytest.raises(ValueError, match=re.escape(words)):
        Intrinsics.from_K(change(np.array(GOOD)), 64, 48, source="cam")


def test_from_k_reads_rounding_in_the_skew_as_zero():
    K = np.array(GOOD)
    K[0, 1] = 1e-9
    assert Intrinsics.from_K(K, 64, 48).K[0, 1] == 0


def test_recognition_checks_the_same_as_from_k(tmp_path):
    """recognition keeps its own check (it imports nothing of sim)."""
    np.testing.assert_array_equal(check_intrinsics(GOOD, (64, 48)), GOOD)
    for K, size, words in [(np.array(GOOD).T, None, "last row must be [0, 0, 1]"),
                           (np.array(GOOD) + [[0, 2, 0], [0] * 3, [0] * 3], None, "zero skew"),
                           (GOOD, (30, 48), "principal point (31.5, 23.5)")]:
        with pytest.raises(ValueError, match=re.escape(words)):
            check_intrinsics(K, size)
    path = tmp_path / "open3d.json"
    column_major = np.array(GOOD).T.ravel().tolist()
    path.write_text(f'{{"width": 64, "height": 48, "intrinsic_matrix": {column_major}}}')
    np.testing.assert_array_equal(read_intrinsics(path)[0], GOOD)
    path.write_text(f'{{"width": 20, "height": 48, "intrinsic_matrix": {column_major}}}')
    with pytest.raises(ValueError, match=r"open3d\.json: .*inside the 20 x 48 image"):
        read_intrinsics(path)
