"""The compiled grid statistical outlier filter against open3d's and a kd-tree."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial import cKDTree

import recognition.segmentation as seg_mod
from benchmarks.bench.recognition.synthetic import random_scene, synthetic_frame
from recognition.outliers import cell_size, knn_distance_sums, sor_keep, sor_passes
from recognition.segmentation import denoise, segment


def _clouds():
    rng = np.random.default_rng(0)
    surface = rng.uniform(-0.1, 0.1, (3000, 2))
    yield "surface", np.c_[surface[:, 0], 0.002 * rng.normal(size=3000), surface[:, 1]]
    yield "blob+far", np.vstack([rng.normal(0, 0.01, (800, 3)), rng.uniform(-1, 1, (20, 3))])
    yield "anisotropic", rng.normal(size=(2000, 3)) * [1.0, 0.01, 3.0]
    grid = np.stack(np.meshgrid(*[np.arange(12) * 0.01] * 3), -1).reshape(-1, 3)
    yield "lattice ties", grid  # many equal distances
    dup = rng.normal(size=(300, 3))
    yield "duplicates", np.vstack([dup, dup[:150], dup[:20]])
    yield "tiny", rng.normal(size=(12, 3))


@pytest.mark.parametrize("k", [1, 8, 11, 75])
def test_grid_keeps_what_open3d_keeps(k):
    for name, pts in _clouds():
        if k >= len(pts):
            continue
        ref = denoise(pts, k, 1.0, "open3d")
        for h in (None, 0.003, 0.05, 10.0):  # the cell size changes the speed only
            got = sor_keep(pts, k, 1.0, h)
            assert np.array_equal(got, ref), (name, k, h, int((got != ref).sum()))
        assert np.array_equal(denoise(pts, k, 1.0, "grid"), ref)


def test_distance_sums_match_a_kd_tree():
    for name, pts in _clouds():
        k = min(75, len(pts) - 1)
        d, _ = cKDTree(pts).query(pts, k=k + 1)
        np.testing.assert_allclose(knn_distance_sums(pts, k), d[:, 1:].sum(1), rtol=1e-12,
                                   atol=1e-15, err_msg=name)
    assert knn_distance_sums(np.zeros((0, 3)), 5).shape == (0,)
    assert knn_distance_sums(np.zeros((1, 3)), 5).tolist() == [0.0]


def test_cell_size_is_positive_and_bounded():
    pts = np.random.default_rng(1).uniform(-5, 5, (1000, 3))
    h = cell_size(pts, 75)
    assert h > 0 and np.prod(np.ceil(10 / h) + 1) <= 2.1e6
    assert cell_size(np.zeros((5, 3)), 75) == 1.0


def test_sor_keep_refuses_bad_k():
    with pytest.raises(ValueError, match="k < N"):
        sor_keep(np.zeros((5, 3)), 5, 1.0)


def test_bench_frames_same_kept_sets_both_passes(synth_params):
    """On the bench's frames, the grid's two passes with one search keep the points that two
    open3d passes keep, in the faithful and the fast settings, and the segmentations are
    the same."""
    kept = {"open3d": [], "grid": []}
    real_denoise, real_passes = seg_mod.denoise, seg_mod.sor_passes

    def spy_denoise(points, neighbours, std_ratio, backend):
        ok = real_denoise(points, neighbours, std_ratio, backend)
        kept[backend].append((len(points), int(ok.sum())))
        return ok

    def spy_passes(points, k, std_ratio, passes):
        ok, done = real_passes(points, k, std_ratio, passes)
        kept["grid"].append((len(points), int(ok.sum()), done))
        return ok, done

    rng = np.random.default_rng(0)
    frames = [synthetic_frame(random_scene(rng, 5), noise_m=0.001, seed=i) for i in range(2)]
    fast = seg_mod.SegmentationParams.fast(box_centre=synth_params.box_centre,
                                           box_size=synth_params.box_size)
    try:
        seg_mod.denoise, seg_mod.sor_passes = spy_denoise, spy_passes
        for base in (synth_params, fast):
            for f in frames:
                out = {}
                for backend in ("open3d", "grid"):
                    p = dataclasses.replace(base, denoise_backend=backend)
                    out[backend] = segment(f.rgb, f.depth, f.K, p, seed=0)
                a, b = out["open3d"].objects, out["grid"].objects
                assert len(a) == len(b) == 5
                for x, y in zip(a, b, strict=True):
                    assert np.array_equal(x.pixels, y.pixels) and np.array_equal(x.mask, y.mask)
                    assert np.array_equal(x.points, y.points)
    finally:
        seg_mod.denoise, seg_mod.sor_passes = real_denoise, real_passes
    # every run: open3d's two passes, then the grid's single call doing both
    assert len(kept["open3d"]) == 8 and len(kept["grid"]) == 4
    for i, (n, left, done) in enumerate(kept["grid"]):
        (n1, k1), (n2, k2) = kept["open3d"][2 * i: 2 * i + 2]
        assert (n, done) == (n1, 2) and n2 == k1 and left == k2 < k1 < n


@pytest.mark.parametrize("k,spare", [(8, None), (75, None), (75, 0), (75, 3), (11, 40)])
def test_passes_with_one_search_keep_what_repeated_filters_keep(k, spare):
    """Reused neighbour lists (re-searched where a list runs short) give exactly the kept
    set of independent open3d passes, whatever the spare (0: every point searched again)."""
    for name, pts in _clouds():
        if k >= len(pts) - 1:
            continue
        for passes in (1, 2, 3):
            ref = np.ones(len(pts), dtype=bool)
            for _ in range(passes):
                sub = np.flatnonzero(ref)
                if k >= len(sub):
                    break
                ok = denoise(pts[sub], k, 1.0, "open3d")
                ref = np.zeros(len(pts), dtype=bool)
                ref[sub[ok]] = True
            got, done = sor_passes(pts, k, 1.0, passes, spare=spare)
            assert np.array_equal(got, ref), (name, k, spare, passes)
            assert done <= passes
