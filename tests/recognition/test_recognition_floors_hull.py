"""Mask completion's floor test: the convex hull of a cluster's grid cells."""

import numpy as np
import pytest

from recognition.completion.floors import _in_hull, _in_hull_reference


@pytest.mark.parametrize("seed", range(20))
def test_in_hull_is_the_hull_of_the_cells_corners(seed):
    rng = np.random.default_rng(seed)
    cells = np.unique(rng.integers(0, 40, size=(int(rng.integers(1, 300)), 2)), axis=0)
    origin = rng.integers(-50, 50, size=2)
    xz = (origin + rng.uniform(-5, 45, size=(2000, 2))) * 0.01
    got = _in_hull(xz, cells, origin, 0.01)
    assert got.any() and not got.all()
    np.testing.assert_array_equal(got, _in_hull_reference(xz, cells, origin, 0.01))


def test_one_cell_is_its_square():
    xz = np.array([[0.105, 0.205], [0.095, 0.205], [0.115, 0.215], [0.1099, 0.2001]])
    np.testing.assert_array_equal(_in_hull(xz, np.array([[0, 0]]), np.array([10, 20]), 0.01),
                                  [True, False, False, True])


def test_no_cells_hold_nothing():
    assert not _in_hull(np.zeros((3, 2)), np.zeros((0, 2), dtype=int), np.zeros(2), 0.01).any()


def test_a_solid_block_of_cells_holds_its_square():
    # cells on a regular grid: corners co-circular, the case that made a triangulation slow
    cells = np.argwhere(np.ones((20, 20), dtype=bool))
    xz = np.random.default_rng(0).uniform(-0.02, 0.22, size=(500, 2))
    inside = np.all((xz >= 0) & (xz <= 0.2), axis=1)
    np.testing.assert_array_equal(_in_hull(xz, cells, np.zeros(2, dtype=int), 0.01), inside)
