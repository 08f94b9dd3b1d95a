"""The compiled (numba) depth kernels against their numpy references, on random scenes.

Every compiled pass of the depth chain keeps a numpy reference next to it (``*_reference``);
these tests ask that both give the same result bit for bit, stage by stage and over whole
chains, on random scenes.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import render.depth.state as state_module
from render.depth import DEPTH_STAGES, DepthState
from render.depth.block_matching import correlation_window, correlation_window_reference
from render.depth.dropouts import (
    dark_dropout,
    dark_dropout_reference,
    grazing_dropout,
    grazing_dropout_reference,
    range_dropout,
    range_dropout_reference,
)
from render.depth.fankhauser2015 import tof_axial_noise, tof_axial_noise_reference
from render.depth.flying_pixels import flying_pixels, flying_pixels_reference
from render.depth.geometry import (
    angle_term,
    angle_term_image,
    incidence_angle,
    incidence_angle_reference,
)
from render.depth.ir_shadow import (
    ir_shadow,
    projector_shadow,
    projector_shadow_reference,
    rendered_projector_shadow,
)
from render.depth.nguyen2012 import (
    axial_noise,
    axial_noise_reference,
    lateral_noise,
    lateral_noise_reference,
)
from render.depth.noise_field import (
    correlated_normal,
    correlated_normal_at,
    correlated_normal_reference,
)
from render.depth.quantisation import (
    disparity_quantisation,
    disparity_quantisation_reference,
    millimetre_output,
    millimetre_output_reference,
)
from render.depth.resample import shift_resample, shift_resample_reference
from render.depth.state import DepthDevice
from render.sensors import get_sensor
from render.stages import run_chain, stage_rng
from sim.camera import Intrinsics

SMALL = Intrinsics(160, 120, 145.0, 145.0, 79.5, 59.5)
KINECT = get_sensor("kinect_v1")


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal shape, dtype and every bit (so -0.0 and 0.0 differ, NaN equals the same NaN)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def scene(seed: int, intrinsics: Intrinsics = SMALL) -> np.ndarray:
    """A random depth image, float32 metres: a tilted back wall from 0.3 to 9 m (past both
    range limits), boxes in front of it, rough patches, holes of single pixels and blocks."""
    rng = np.random.default_rng(seed)
    h, w = intrinsics.height, intrinsics.width
    v, u = np.mgrid[0:h, 0:w].astype(np.float64) * (160 / w)  # slopes as at 160 x 120
    z = rng.uniform(1.5, 5.0) + rng.uniform(-0.02, 0.02) * (u - 80) \
        + rng.uniform(0.0, 0.05) * (v - 60)
    for _ in range(6):
        r0, c0 = rng.integers(0, h - 8), rng.integers(0, w - 8)
        r1, c1 = r0 + rng.integers(4, h // 2), c0 + rng.integers(4, w // 2)
        z[r0:r1, c0:c1] = rng.uniform(0.3, 3.0) + rng.uniform(-0.003, 0.003) * u[r0:r1, c0:c1]
    rough = rng.random((h, w)) < 0.1
    z[rough] += rng.normal(0, 0.05, rough.sum())
    z = np.clip(z, 0.2, 9.0)
    z[rng.random((h, w)) < 0.03] = 0
    r0, c0 = rng.integers(0, h - 10), rng.integers(0, w - 10)
    z[r0:r0 + 10, c0:c0 + 10] = 0
    return z.astype(np.float32)


def state_of(depth: np.ndarray, intrinsics: Intrinsics = SMALL, sensor=KINECT,
             **extra) -> DepthState:
    # The small test image is the device's own camera (its disparity takes the image's f).
    device = dataclasses.replace(sensor.device, disparity_focal_px=None)
    return DepthState(depth, intrinsics, device,
                      enabled_stages=frozenset(s.name for s in sensor.depth_stages if s.enabled),
                      **extra)


@pytest.mark.parametrize("seed", range(4))
def test_incidence_angle_equals_reference(seed):
    z = scene(seed)
    assert same_bits(incidence_angle(z, SMALL), incidence_angle_reference(z, SMALL))
    noisy = np.random.default_rng(seed).normal(2.0, 0.5, z.shape).astype(np.float32)
    noisy[::7, ::5] = 0
    noisy[3, 3] = -1.0  # no data, as zero
    assert same_bits(incidence_angle(noisy, SMALL), incidence_angle_reference(noisy, SMALL))


def test_incidence_angle_on_views_and_thin_images():
    z = scene(7)
    view = z[:, ::-1]  # not contiguous
    assert same_bits(incidence_angle(view, SMALL), incidence_angle_reference(view, SMALL))
    for shape in ((1, 160), (120, 1), (2, 2)):
        part = np.ascontiguousarray(z[:shape[0], :shape[1]])
        assert same_bits(incidence_angle(part, SMALL), incidence_angle_reference(part, SMALL))


@pytest.mark.parametrize("scale, threshold", [(0.8, 0.05), (3.0, 0.02), (40.0, 1.0)])
def test_shift_resample_equals_reference(scale, threshold):
    # Shifts from sub-pixel to far outside the image (clipped at its border).
    rng = np.random.default_rng(1)
    z = scene(3)
    du = (rng.standard_normal(z.shape) * scale).astype(np.float32)
    dv = (rng.standard_normal(z.shape) * scale).astype(np.float32)
    assert same_bits(shift_resample(z, du, dv, threshold),
                     shift_resample_reference(z, du, dv, threshold))


def test_shift_resample_names_mismatched_shapes():
    z = scene(0)
    with pytest.raises(ValueError, match="du and dv"):
        shift_resample(z, np.zeros((3, 3), np.float32), np.zeros_like(z))


@pytest.mark.parametrize("shape, window", [((120, 160), [9, 7]), ((101, 37), 9),
                                           ((5, 3), [5, 4]), ((121, 161), [9, 1]),
                                           ((20, 30), [13, 6]), ((40, 50), 3), ((40, 50), 1)])
def test_correlated_normal_equals_reference(shape, window):
    a = correlated_normal(np.random.default_rng(5), shape, window)
    b = correlated_normal_reference(np.random.default_rng(5), shape, window)
    assert same_bits(a, b)


@pytest.mark.parametrize("window, count", [([9, 7], 30), ([9, 7], 5000), (3, 50), (1, 50)])
def test_correlated_normal_at_pixels_equals_the_whole_field(window, count):
    # Few pixels: the field evaluated at them alone; many: the whole field gathered.
    shape = (97, 133)
    index = np.sort(np.random.default_rng(2).choice(shape[0] * shape[1], count, replace=False))
    full = correlated_normal(np.random.default_rng(9), shape, window).ravel()[index]
    assert same_bits(correlated_normal_at(np.random.default_rng(9), shape, window, index), full)


def test_angle_term_image_equals_reference():
    theta = np.random.default_rng(0).uniform(0, np.pi / 2, (120, 160)).astype(np.float32)
    theta[0, :3] = (0.0, np.pi / 2, np.radians(85.0))
    assert same_bits(angle_term_image(theta), angle_term(theta))


def run_pair(fast, reference, depth, seed=0, intrinsics=SMALL, **params):
    """Depth after ``fast`` and after ``reference`` on two states of ``depth`` with the same
    generator seed."""
    out = []
    for fn in (fast, reference):
        state = state_of(depth, intrinsics)
        fn(state, np.random.default_rng(seed), **params)
        out.append(state.depth)
    return out


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("params", [{}, {"window_px": [9, 7]}, {"scale": 0.5},
                                    {"subtract_quantisation": False, "window_px": 3}])
def test_axial_noise_equals_reference(seed, params):
    assert same_bits(*run_pair(axial_noise, axial_noise_reference, scene(seed), seed, **params))


@pytest.mark.parametrize("window", [1, [9, 7]])
def test_lateral_noise_equals_reference(window):
    # The shifts (pending until the depth is read) and the resampled depth.
    states = []
    for fn in (lateral_noise, lateral_noise_reference):
        state = state_of(scene(4))
        fn(state, np.random.default_rng(3), window_px=window)
        states.append(state)
    (du, dv, t), (du_ref, dv_ref, t_ref) = states[0]._pending, states[1]._pending
    assert same_bits(du, du_ref) and same_bits(dv, dv_ref) and t == t_ref
    assert same_bits(states[0].depth, states[1].depth)


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("params", [
    {"min_m": 0.4, "max_m": 8.0, "fade_from_m": 3.5, "window_px": [9, 7]},
    {"min_m": 0.4, "max_m": 6.5, "fade_from_m": 2.0, "window_px": 1},
    {"min_m": 0.5, "max_m": 4.5},
    {"min_m": 0.2, "max_m": 9.0, "fade_from_m": 2.9, "window_px": [9, 7]},  # few at risk
])
def test_range_dropout_equals_reference(seed, params):
    fast, ref = run_pair(range_dropout, range_dropout_reference, scene(seed), seed, **params)
    assert same_bits(fast, ref)


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("params", [{}, {"window_px": [9, 7]},
                                    {"start_deg": 40.0, "end_deg": 60.0, "window_px": [9, 7]}])
def test_grazing_dropout_equals_reference(seed, params):
    assert same_bits(*run_pair(grazing_dropout, grazing_dropout_reference, scene(seed), seed,
                               **params))


@pytest.mark.parametrize("seed", range(3))
def test_dark_dropout_equals_reference(seed):
    reflectance = np.random.default_rng(seed).uniform(0, 0.2, (120, 160)).astype(np.float32)
    out = []
    for fn in (dark_dropout, dark_dropout_reference):
        state = state_of(scene(seed), ir_reflectance=reflectance)
        fn(state, np.random.default_rng(seed))
        out.append(state.depth)
    assert same_bits(*out)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("params", [{}, {"window_px": [4, 6]}, {"window_px": 9, "min_lit": 0.3},
                                    {"window_px": [2, 1], "min_lit": 0.5}])
def test_correlation_window_equals_reference(seed, params):
    depth = scene(seed)
    depth[np.random.default_rng(seed + 10).random(depth.shape) < 0.2 * seed] = 0  # up to 60%
    # Few holes (fills gathered per pixel) to most of the frame (running window sums).
    fast, ref = run_pair(correlation_window, correlation_window_reference, depth, **params)
    filled = (depth == 0) & (ref > 0)
    assert filled.any() and (ref == 0).any()
    assert same_bits(fast, ref)


@pytest.mark.parametrize("seed", range(3))
def test_quantisation_stages_equal_reference(seed):
    depth = scene(seed)
    assert same_bits(*run_pair(disparity_quantisation, disparity_quantisation_reference, depth))
    assert same_bits(*run_pair(millimetre_output, millimetre_output_reference, depth))


def test_quantisation_takes_the_devices_focal_length_on_another_image():
    # The Kinect v1's device (disparity focal 571 px) on the small image: the compiled and
    # reference passes agree, and the levels are the device's, not the image's (f 145).
    depth = scene(0)
    out = []
    for fn in (disparity_quantisation, disparity_quantisation_reference):
        state = DepthState(depth, SMALL, KINECT.device)
        fn(state, np.random.default_rng(0))
        out.append(state.depth)
    assert same_bits(*out)
    z = out[0][out[0] > 0]
    disparity = KINECT.device.disparity_focal_px * KINECT.device.baseline_m / z
    steps = disparity / KINECT.device.disparity_step_px
    assert np.abs(steps - np.rint(steps)).max() < 1e-3


@pytest.mark.parametrize("seed", range(3))
def test_ir_shadow_equals_rendered_projector_shadow(seed):
    depth = scene(seed)
    projector = scene(seed + 100)
    state = state_of(depth, projector_depth=projector)
    ir_shadow(state, np.random.default_rng(0))
    expected = depth.copy()
    expected[rendered_projector_shadow(depth, projector, SMALL.fx, KINECT.device.baseline_m)] = 0
    assert same_bits(state.depth, expected)
    assert np.count_nonzero(expected) < np.count_nonzero(depth)


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("tolerance", [0.25, 0.0, 3.0])
def test_projector_shadow_equals_reference(seed, tolerance):
    depth = scene(seed)
    fast = projector_shadow(depth, SMALL.fx, 0.075, tolerance)
    assert same_bits(fast, projector_shadow_reference(depth, SMALL.fx, 0.075, tolerance))
    assert fast.any()


@pytest.mark.parametrize("seed", range(3))
def test_flying_pixels_equal_reference(seed):
    fast, ref = run_pair(flying_pixels, flying_pixels_reference, scene(seed), seed)
    assert same_bits(fast, ref)
    assert np.count_nonzero(ref != scene(seed)) > 0  # some edge pixels did mix


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("params", [{}, {"window_px": 3}, {"scale": 0.7, "window_px": [9, 7]}])
def test_tof_axial_noise_equals_reference(seed, params):
    assert same_bits(*run_pair(tof_axial_noise, tof_axial_noise_reference, scene(seed), seed,
                               **params))


REFERENCE_STAGES = {**DEPTH_STAGES, "axial_noise": axial_noise_reference,
                    "lateral_noise": lateral_noise_reference,
                    "range_dropout": range_dropout_reference,
                    "grazing_dropout": grazing_dropout_reference,
                    "dark_dropout": dark_dropout_reference,
                    "correlation_window": correlation_window_reference,
                    "disparity_quantisation": disparity_quantisation_reference,
                    "millimetre_output": millimetre_output_reference,
                    "flying_pixels": flying_pixels_reference,
                    "tof_axial_noise": tof_axial_noise_reference}


def _ir_shadow_reference(state, rng, tolerance_px=0.25):
    f, b = state.intrinsics.fx, state.device.baseline_m
    if state.projector_depth is not None:
        shadow = rendered_projector_shadow(state.ideal, state.projector_depth, f,
                                           state.device.projector_x_m)
    elif state.device.projector_side == "left":
        shadow = projector_shadow_reference(state.depth[:, ::-1], f, b, tolerance_px)[:, ::-1]
    else:
        shadow = projector_shadow_reference(state.depth, f, b, tolerance_px)
    state.depth[shadow] = 0.0


@pytest.mark.parametrize("name, rendered_projector", [("kinect_v1", True), ("xtion", True),
                                                      ("kinect_v1", False), ("kinect_v2", False),
                                                      ("ycb_rig", True), ("xtion", False)])
def test_whole_depth_chain_equals_the_numpy_chain(name, rendered_projector, monkeypatch):
    # Every compiled pass swapped for its numpy reference, the shared angles and the lazy
    # resampling included: the same frame bit for bit at 640x480.
    sensor = get_sensor(name)
    k = sensor.depth_intrinsics
    depth = scene(21, k)
    # A stand-in for the projector's view; without it the shadow comes from the depth alone.
    projector = np.roll(depth, 8, axis=1) if rendered_projector else None
    reflectance = np.random.default_rng(3).uniform(0, 0.3, depth.shape).astype(np.float32)

    def chain(registry):
        state = state_of(depth, k, sensor, projector_depth=projector, ir_reflectance=reflectance)
        return run_chain(sensor.depth_stages, registry, state, 5, 0, "depth").depth

    fast = chain(DEPTH_STAGES)
    with monkeypatch.context() as m:
        m.setattr(state_module, "incidence_angle", incidence_angle_reference)
        m.setattr(state_module, "angle_term_image", angle_term)
        m.setattr(state_module, "shift_resample", shift_resample_reference)
        reference = chain({**REFERENCE_STAGES, "ir_shadow": _ir_shadow_reference})
    assert same_bits(fast, reference)
    assert 0.05 < np.mean(fast > 0) < 0.99  # a frame with data and with holes


def test_stage_generators_are_the_ones_the_chain_passes():
    # The compiled stages draw from the generator they are given and nothing else: two runs
    # of a stage with equal generators agree, with another seed they differ.
    depth = scene(2)
    a, b = run_pair(axial_noise, axial_noise, depth, seed=4)
    assert same_bits(a, b)
    other = state_of(depth)
    axial_noise(other, stage_rng(5, "x"))
    assert not np.array_equal(other.depth, a)


@pytest.mark.parametrize("focal", [np.float32(571.26), 571, None])
def test_a_disparity_focal_length_is_any_positive_real_or_none(focal):
    assert DepthDevice(disparity_focal_px=focal).disparity_focal_px == focal


@pytest.mark.parametrize("bad", [0.0, -5.0, float("nan"), float("inf"), True, "571"])
def test_a_bad_disparity_focal_length_is_refused_by_name(bad):
    with pytest.raises(ValueError, match="DepthDevice.disparity_focal_px must be a positive"):
        DepthDevice(disparity_focal_px=bad)
