"""The Kinect v1 and v2 depth chains against the signatures of real frames (docs/references.md, "Real
structured-light frames"; definitions and ranges in :mod:`benchmarks.realism.signatures`).

Each test renders a simple synthetic depth map (raycast boxes: a room, a step edge, boxes
before a wall) through a chain and asserts a signature, not the code path.
"""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.realism.signatures import REAL_RANGES, depth_signatures
from render.bop import to_uint16_mm
from render.depth_png import kinect_v1_depth_chain
from render.registration import perturbed_extrinsic, register_depth
from render.sensors import KINECT_V1_DEPTH_FOCAL_PX, get_sensor, simulate_depth
from sim.camera import Intrinsics

KINECT = get_sensor("kinect_v1")
K1 = KINECT.depth_intrinsics
#: The TUM fr1 colour camera (the real frame in shared/real/tum_fr1 is registered to it).
TUM = Intrinsics(640, 480, 517.3, 516.5, 318.6, 255.3)


def raycast_boxes(k: Intrinsics, boxes, pitch_deg: float = 0.0) -> np.ndarray:
    """z-depth of axis-aligned boxes ``(lo, hi, inside)`` (OpenCV world: x right, y down, z
    forward) seen from the origin pitched down by ``pitch_deg``; ``inside`` boxes are seen
    from within (a room). (H, W) float32, metres."""
    a = np.radians(pitch_deg)
    rot = np.array([[1, 0, 0], [0, np.cos(a), np.sin(a)], [0, -np.sin(a), np.cos(a)]])
    v, u = np.mgrid[0:k.height, 0:k.width].astype(np.float64)
    rays = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones_like(u)], -1) @ rot.T
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / rays
        best = np.full(u.shape, np.inf)
        for lo, hi, inside in boxes:
            t1, t2 = np.asarray(lo) * inv, np.asarray(hi) * inv
            near = np.nanmax(np.minimum(t1, t2), -1)
            far = np.nanmin(np.maximum(t1, t2), -1)
            hit = np.where(far > 0, far, np.inf) if inside else np.where(
                (far >= near) & (near > 0), near, np.inf)
            best = np.minimum(best, hit)
    best[~np.isfinite(best)] = 0
    return best.astype(np.float32)


def room(k: Intrinsics) -> np.ndarray:
    """A room seen from 1.1 m above its floor: walls at x -2.0 / +2.2 m, back wall at 5 m, a
    table with two boxes, a cabinet, a chest and a far table."""
    return raycast_boxes(k, [
        ((-2.0, -1.6, -1.0), (2.2, 1.1, 5.0), True),
        ((-0.6, 0.35, 1.2), (0.6, 0.4, 2.0), False),
        ((-0.3, 0.05, 1.4), (-0.05, 0.35, 1.6), False),
        ((0.15, -0.1, 1.5), (0.3, 0.35, 1.65), False),
        ((-1.6, -0.5, 3.0), (-0.9, 1.1, 3.6), False),
        ((1.0, 0.2, 2.4), (1.6, 1.1, 2.8), False),
        ((-0.5, 0.3, 2.6), (0.4, 0.4, 3.2), False),
    ], pitch_deg=12.0)


def boxes_before_wall(k: Intrinsics, wall_m: float = 2.5, seed: int = 1) -> np.ndarray:
    """Twelve fronto-parallel boxes at 0.9-1.8 m before a wall: a table-top's depth edges."""
    z = np.full((k.height, k.width), wall_m, dtype=np.float32)
    rng = np.random.default_rng(seed)
    for _ in range(12):
        r, c = rng.integers(40, 380), rng.integers(40, 560)
        h, w = rng.integers(40, 100), rng.integers(20, 70)
        z[r:r + h, c:c + w] = np.minimum(z[r:r + h, c:c + w], rng.uniform(0.9, 1.8))
    return z


def registered(depth: np.ndarray, sensor=KINECT, error: bool = True) -> np.ndarray:
    """``depth`` (the sensor's depth camera) registered to its colour camera as the device
    does, through the extrinsic it believes (with the sensor's registration error)."""
    truth = np.asarray(sensor.depth_from_rgb, dtype=float)
    believed = truth
    if error:
        p = sensor.stage("registration_error").params
        believed = perturbed_extrinsic(truth, p["translation_m"], p["rotation_deg"])
    return register_depth(depth, sensor.depth_intrinsics, sensor.rgb_intrinsics, believed,
                          method=sensor.device.registration)


def signatures(depth: np.ndarray, k: Intrinsics) -> dict[str, float]:
    return depth_signatures(depth, k.fx, k.fy, k.cx, k.cy, projector_side="right")


def assert_in_real_range(sig: dict[str, float], *names: str) -> None:
    for name in names:
        r = REAL_RANGES[name]
        assert r.contains(sig[name]), (
            f"{name} = {sig[name]:.3f}, real range {r.low}-{r.high} +- {r.tol}")


@pytest.fixture(scope="module")
def room_frame():
    ideal = room(K1)
    depth = simulate_depth(ideal, K1, KINECT, seed=0)
    return ideal, depth, registered(depth)


def test_registered_depth_keeps_the_disparity_levels(room_frame):
    # The device registers with a slightly wrong extrinsic and still stores the IR camera's
    # z: its levels survive (real C 342-351). Recomputing z through the extrinsic, as a point
    # cloud reprojection does, fills every millimetre instead.
    _, depth, reg = room_frame
    sig = signatures(reg, KINECT.rgb_intrinsics)
    assert_in_real_range(sig, "C", "gap_2.0_2.25_mm", "gap_3.0_3.5_mm")
    truth = np.asarray(KINECT.depth_from_rgb, dtype=float)
    believed = perturbed_extrinsic(truth, (0.002, 0.001, 0.0), (0.0, 0.2, 0.0))
    software = register_depth(depth, K1, KINECT.rgb_intrinsics, believed, method="software")
    assert signatures(software, KINECT.rgb_intrinsics)["C"] > 900


def test_noise_grain_matches_real_frames(room_frame):
    # Noise correlated over the block matcher's window: autocorrelation of high-passed depth
    # at lags 1/3/5 px (real 0.75/0.41/0.19), constant-depth runs (real 12.8 px), and the
    # 9x9 plane residual the correlation leaves (real 5.8-12.1 mm at 2-3 m).
    sig = signatures(room_frame[2], KINECT.rgb_intrinsics)
    assert_in_real_range(sig, "acf_1", "acf_3", "acf_5", "run_px", "sd9_2.0_mm", "sd9_2.5_mm",
                         "sd9_3.0_mm")


def test_white_noise_would_fail_the_grain_signature():
    # The same chain with the noise drawn independently per pixel misses the real grain,
    # so the grain test above measures the correlation, not the scene.
    white = KINECT.with_params("axial_noise", window_px=1).with_params("lateral_noise",
                                                                       window_px=1)
    depth = simulate_depth(room(K1), K1, white, seed=0)
    sig = signatures(registered(depth, white), KINECT.rgb_intrinsics)
    assert not REAL_RANGES["acf_3"].contains(sig["acf_3"])
    assert not REAL_RANGES["run_px"].contains(sig["run_px"])


def test_holes_sit_on_the_projector_shadow_side():
    # In the IR camera's image (as NYU raw stores it: 0.97 shadow side / 0.26 other side),
    # holes sit on the shadow side of edges; the other side at most 30% of edges.
    depth = simulate_depth(boxes_before_wall(K1), K1, KINECT, seed=3)
    sig = signatures(depth, K1)
    assert_in_real_range(sig, "hole_shadow_side", "missing_edge")
    assert sig["hole_other_side"] <= 0.30


def test_range_continues_past_4m_with_growing_noise(room_frame):
    # Real frames keep 1.6-23% of their valid pixels beyond 4 m; the noise keeps growing.
    ideal, depth, reg = room_frame
    assert_in_real_range(signatures(reg, KINECT.rgb_intrinsics), "beyond_4m")
    valid = depth > 0
    far, mid = valid & (ideal > 4.5), valid & (ideal > 2.4) & (ideal < 3.0)
    assert far.sum() > 1000
    assert (depth[far] > 4.0).all() or np.mean(depth[far] > 4.0) > 0.95
    err_far = np.std(depth[far] - ideal[far])
    err_mid = np.std(depth[mid] - ideal[mid])
    assert err_far > 2 * err_mid
    # The share kept falls with distance (the projector's return weakens).
    kept = [np.mean(valid[(ideal > a) & (ideal < a + 0.25)]) for a in (3.0, 4.25, 4.75)]
    assert kept[0] > kept[1] > kept[2] > 0


def test_png_chain_of_a_registered_frame_runs_in_the_depth_camera(tmp_path):
    # Given a registered frame's colour intrinsics (TUM fr1, f 517), the chain quantises in
    # the IR camera (C = 571 * 0.075 * 8 = 343, real 342) and registers back.
    png = to_uint16_mm(room(TUM))
    out = kinect_v1_depth_chain(png, TUM, seed=0, registered=True) / 1000.0
    sig = signatures(out, TUM)
    assert_in_real_range(sig, "C", "acf_1", "acf_3", "acf_5")


def test_png_chain_keeps_the_devices_levels_on_another_cameras_image():
    # Run on the colour intrinsics as if they were the depth camera's, the levels are still
    # the device's (its firmware's f b / s, 571 * 0.075 * 8 = 343): quantising with the
    # image's f gave 517 * 0.6 = 310, outside the real frames' 342-351.
    png = to_uint16_mm(room(TUM))
    naive = kinect_v1_depth_chain(png, TUM, seed=0) / 1000.0
    assert signatures(naive, TUM)["C"] == pytest.approx(KINECT_V1_DEPTH_FOCAL_PX * 0.075 * 8,
                                                        rel=0.01)
    assert_in_real_range(signatures(naive, TUM), "C")


def test_png_chain_narrows_shadows_for_registration():
    # A box 1 m before a wall at 2 m: the projector's shadow is f b (1/1 - 1/2) = 19.4 px wide
    # at the colour camera's f; registration to a colour camera between the IR camera and the
    # projector narrows it (real registered frames: 0.8 times that width).
    z = np.full((TUM.height, TUM.width), 2.0, dtype=np.float32)
    z[180:300, 300:400] = 1.0
    out = kinect_v1_depth_chain(to_uint16_mm(z), TUM, seed=1, registered=True)
    rows = out[200:280]
    left_of_box = rows[:, 250:300] == 0  # the shadow falls left of the box
    width = np.median(left_of_box.sum(axis=1))
    predicted = TUM.fx * 0.075 * (1 / 1.0 - 1 / 2.0)
    assert 0.6 < width / predicted < 1.0
    assert np.mean(rows[:, 400:430] == 0) < 0.4  # the other side: the registration's gap only


def test_kinect_v2_noise_correlated_over_its_bilateral_window_and_z_kept():
    sensor = get_sensor("kinect_v2")
    k2 = sensor.depth_intrinsics
    wall = np.full((k2.height, k2.width), 2.0, dtype=np.float32)
    out = simulate_depth(wall, k2, sensor.only("tof_axial_noise"), seed=2)
    n = out[20:-20, 20:-20] - 2.0
    n -= n.mean()
    lag = [float(np.mean(n[:, :-k] * n[:, k:]) / np.var(n)) for k in (1, 2, 3)]
    assert lag[0] == pytest.approx(2 / 3, abs=0.05) and lag[1] == pytest.approx(1 / 3, abs=0.05)
    assert abs(lag[2]) < 0.05  # a 3-px window: no correlation beyond it
    # Registration (libfreenect2's bigdepth) stores the depth camera's z, with no holes
    # between the 3x-upsampled pixels.
    reg = registered(out, sensor)
    inside = reg[300:800, 600:1300]
    assert np.mean(inside > 0) > 0.99
    assert set(np.unique(inside[inside > 0])) <= set(np.unique(out[out > 0]))


def test_structured_light_chain_has_no_hard_cut_at_4m():
    wall = np.full((K1.height, K1.width), 4.6, dtype=np.float32)
    out = simulate_depth(wall, K1, KINECT, seed=4)
    assert 0.05 < np.mean(out > 0) < 0.95


def test_registration_fills_the_strip_beside_an_edge_with_the_foreground():
    # A box 1 m before a wall at 2 m in the IR camera, registered to a colour camera 2.5 cm
    # towards the projector: the colour camera sees a strip of wall right of the box that the
    # IR camera does not, fc t (1/1 - 1/2) = 6.6 px wide. Real registered frames (TUM fr1)
    # keep that side filled, with the foreground's depth running past its colour edge up to
    # the background (render.registration.ROW_SPAN_FILL); a hole there would make the other
    # side of 7-12 px steps holed at 100% of edges, where TUM has 38%.
    z = np.full((K1.height, K1.width), 2.0, dtype=np.float32)
    z[180:300, 300:400] = 1.0
    rgb = KINECT.rgb_intrinsics
    out = registered(z, error=False)
    t = -KINECT.depth_from_rgb[0][3]  # the colour camera sits at +t in the IR camera's frame
    x_right = (400 - K1.cx) / K1.fx * 1.0  # the box's right face, IR pixel 399's outer side
    u_edge = rgb.fx * (x_right - t) / 1.0 + rgb.cx
    strip = rgb.fx * t * (1 / 1.0 - 1 / 2.0)
    rows = out[200:260]
    assert np.all(rows[:, 300:420] > 0), "a hole beside the box's non-shadow side"
    box_right = np.array([np.flatnonzero(r == 1.0)[-1] for r in rows]) + 1
    assert np.median(box_right - u_edge) == pytest.approx(strip, abs=1.5)


def test_holes_beside_edges_after_registration_match_real_registered_frames():
    # Twelve boxes before a wall through the Kinect v1 chain and its registration (with its
    # registration error): the other side of edges at most 30% holed (TUM 0.23), the shadow
    # side in the real range, the edge band's missing share in the real range.
    depth = simulate_depth(boxes_before_wall(K1), K1, KINECT, seed=3)
    sig = signatures(registered(depth), KINECT.rgb_intrinsics)
    assert_in_real_range(sig, "hole_shadow_side", "hole_other_side", "missing_edge")
