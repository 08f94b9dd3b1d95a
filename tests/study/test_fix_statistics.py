"""Colour fixes take their image statistics on every second pixel, whatever the input dtype,
and one set of statistics serves every fix of an image."""

import numpy as np
import pytest

from benchmarks.study.fixes import _METHODS, ColourFix, image_statistics

STATS_METHODS = ["grey_world", "white_patch_p99", "shades_of_grey", "grey_edge", "comprehensive",
                 "hist_eq"]


@pytest.mark.parametrize("method", STATS_METHODS)
@pytest.mark.parametrize("dtype", [np.uint8, np.float32])
def test_statistics_are_those_of_the_float64_image_subsampled(method, dtype):
    rng = np.random.default_rng(3)
    image = (rng.random((61, 80, 3)) * 230 + 10).astype(dtype)
    colours = rng.random((300, 3)) * 255
    fix = ColourFix(method).fit()
    expected = _METHODS[method](fix, colours, np.asarray(image, dtype=np.float64)[::2, ::2])
    np.testing.assert_array_equal(fix.transform_colours(colours, image), expected)
    stats = image_statistics(image)
    np.testing.assert_array_equal(fix.transform_colours(colours, stats=stats), expected)


def test_shared_statistics_are_left_as_they_were():
    image = (np.random.default_rng(4).random((40, 50, 3)) * 255).astype(np.uint8)
    stats = image_statistics(image)
    before = stats.copy()
    colours = np.random.default_rng(5).random((100, 3)) * 255
    for method in STATS_METHODS:
        ColourFix(method).fit().transform_colours(colours, stats=stats)
    np.testing.assert_array_equal(stats, before)
    assert not stats.flags.writeable


def test_a_fix_without_statistics_never_reads_the_image():
    # an image no statistic could be taken from: only a fix that reads it would refuse it
    colours = np.random.default_rng(0).random((10, 3)) * 255
    out = ColourFix("none").fit().transform_colours(colours, np.zeros((4, 4)))
    np.testing.assert_array_equal(out, colours)


def test_an_image_of_the_wrong_shape_is_refused():
    with pytest.raises(ValueError, match=r"\(H, W, 3\)"):
        ColourFix("grey_world").fit().transform_colours(np.ones((3, 3)), np.zeros((4, 4)))
