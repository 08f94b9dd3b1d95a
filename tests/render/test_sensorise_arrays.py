"""render.sensorise: a sensor's chains on plain arrays, what it derives from one RGB-D frame
checked against ycbgap's own render of the same scene, and its refusals of bad input."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import trimesh
from PIL import Image

import render
from render.colour.pipeline import simulate_colour
from render.depth.derive import (
    depth_camera_and_projector_views,
    depth_camera_view,
    projector_depth,
    warp_depth,
)
from render.depth.geometry import incidence_angle
from render.depth.ir_shadow import projector_shadow, rendered_projector_shadow
from render.depth_png import kinect_v1_depth_chain
from render.lighting import studio
from render.registration import perturbed_extrinsic, register_depth, register_depth_reference
from render.renderer import SceneRenderer
from render.scene import RenderObject, RenderScene
from render.sensorise import sensorise
from render.sensors import get_sensor, simulate_depth
from render.views import near_infrared_reflectance, render_ideal, sensor_frame, shading_from_passes
from sim.camera import Intrinsics
from sim.scene import TableSpec
from sim.transforms import look_at, make_pose

K_SMALL = Intrinsics(160, 120, 150.0, 150.0, 79.5, 59.5)


def wall_with_box(k: Intrinsics = K_SMALL) -> np.ndarray:
    """A wall at 1.5 m with a box face at 1.0 m in front of it, (H, W) float32 metres."""
    depth = np.full((k.height, k.width), 1.5, np.float32)
    depth[k.height // 4:k.height // 2, k.width // 3:2 * k.width // 3] = 1.0
    return depth


def colour_image(k: Intrinsics = K_SMALL) -> np.ndarray:
    rng = np.random.default_rng(1)
    return rng.integers(30, 220, (k.height, k.width, 3), dtype=np.uint8)


# --- the API on plain arrays -------------------------------------------------------------


def test_same_inputs_and_seed_give_the_same_bytes_and_the_seed_is_recorded():
    depth, rgb = wall_with_box(), colour_image()
    a = sensorise(rgb, depth, K_SMALL.K, "kinect_v1", 7)
    b = sensorise(rgb.copy(), depth.copy(), K_SMALL.K.copy(), "kinect_v1", 7)
    c = sensorise(rgb, depth, K_SMALL.K, "kinect_v1", 8)
    assert a.rgb.tobytes() == b.rgb.tobytes() and a.depth_m.tobytes() == b.depth_m.tobytes()
    assert a.depth_m.tobytes() != c.depth_m.tobytes() and a.rgb.tobytes() != c.rgb.tobytes()
    assert a.metadata["seed"] == 7 and a.metadata["sensor"] == "kinect_v1"
    assert set(a.metadata["assumptions"]) == {
        "colour_camera", "depth_camera", "projector_depth", "normals", "ir_reflectance",
        "specularity", "colour_input"}
    assert a.metadata["depth_camera"] == "native" and a.metadata["registration"] == "ps1080"
    assert json.loads(json.dumps(a.metadata)) == a.metadata
    assert a.rgb.shape == (120, 160, 3) and a.rgb.dtype == np.uint8
    assert a.depth_m.dtype == np.float32 and a.valid.dtype == bool
    np.testing.assert_array_equal(a.valid, a.depth_m > 0)
    np.testing.assert_array_equal(a.K, K_SMALL.K)
    assert (a.width, a.height) == (160, 120) and a.depth_scale == 1.0


def _unaligned(array: np.ndarray) -> np.ndarray:
    """A copy of ``array`` whose data starts 4 bytes past a 64-byte boundary."""
    buffer = np.zeros(array.nbytes + 68, np.uint8)
    start = (-buffer.ctypes.data) % 64 + 4
    out = buffer[start:start + array.nbytes].view(array.dtype).reshape(array.shape)
    out[...] = array
    return out


def test_the_bytes_do_not_depend_on_where_the_arrays_lie_in_memory():
    depth, rgb = wall_with_box(), colour_image()
    a = sensorise(rgb, depth, K_SMALL.K, "kinect_v2", 5)
    b = sensorise(_unaligned(rgb), _unaligned(depth), K_SMALL.K, "kinect_v2", 5)
    assert a.rgb.tobytes() == b.rgb.tobytes() and a.depth_m.tobytes() == b.depth_m.tobytes()


@pytest.mark.parametrize("name", ["kinect_v1", "xtion", "kinect_v2"])
def test_each_sensor_measures_most_of_a_wall_in_range(name):
    out = sensorise(None, wall_with_box(), K_SMALL.K, name, 0)
    assert out.rgb is None and out.metadata["colour_space"] is None
    assert out.valid.mean() > 0.6
    both = out.valid
    assert np.median(np.abs(out.depth_m - wall_with_box())[both]) < 0.01
    assert out.depth_scale == get_sensor(name).depth_scale


def test_a_3x3_k_and_intrinsics_give_the_same_frame_on_every_entry_point():
    depth = wall_with_box()
    sensor = get_sensor("kinect_v1")
    by_k = sensorise(None, depth, K_SMALL.K, sensor, 3)
    by_intrinsics = sensorise(None, depth, K_SMALL, sensor, 3)
    assert by_k.depth_m.tobytes() == by_intrinsics.depth_m.tobytes()
    np.testing.assert_array_equal(simulate_depth(depth, K_SMALL.K.tolist(), sensor, 3),
                                  simulate_depth(depth, K_SMALL, sensor, 3))
    png = np.rint(depth * 1000).astype(np.uint16)
    np.testing.assert_array_equal(kinect_v1_depth_chain(png, K_SMALL.K, 3),
                                  kinect_v1_depth_chain(png, K_SMALL, 3))


def test_the_ideal_colour_camera_gives_the_image_back_from_srgb_or_linear_input():
    sensor = get_sensor("kinect_v1")
    ideal = sensor.switch(**{s.name: False for s in sensor.colour_stages})
    rgb = colour_image()
    out = sensorise(rgb, wall_with_box(), K_SMALL.K, ideal, 0)
    # up to the spectral round trip, as the native path's ideal camera
    # (tests/render/test_colour.py): under 1% of white in linear light
    assert np.mean(np.abs(out.rgb.astype(int) - rgb)) < 1.0
    decode = render.colour.srgb.srgb_decode
    assert np.abs(decode(out.rgb / 255) - decode(rgb / 255)).max() < 0.01
    linear = render.colour.srgb.srgb_decode(rgb / 255.0)
    from_linear = sensorise(linear, wall_with_box(), K_SMALL.K, ideal, 0, colour_space="linear")
    assert np.abs(from_linear.rgb.astype(int) - out.rgb).max() <= 1
    assert out.metadata["assumptions"]["colour_input"].startswith("the srgb image")


def test_linear_light_above_white_is_kept_for_the_exposure():
    sensor = get_sensor("kinect_v1").only("exposure")
    dim = np.full((120, 160, 3), 0.05, np.float32)
    bright = dim.copy()
    bright[:10] = 3.0  # a lamp: three times a white surface
    a = sensorise(dim, wall_with_box(), K_SMALL.K, sensor, 0, colour_space="linear")
    b = sensorise(bright, wall_with_box(), K_SMALL.K, sensor, 0, colour_space="linear")
    assert b.rgb[:10].min() == 255  # clipped by the camera, not by the input
    assert b.rgb[60].mean() < a.rgb[60].mean()  # the lamp pulls the automatic exposure down


def test_on_the_input_grid_the_projector_shadows_the_wall_beside_the_box():
    sensor = get_sensor("kinect_v1").only("ir_shadow")  # native_resolution off
    out = sensorise(None, wall_with_box(), K_SMALL.K, sensor, 0)
    assert out.metadata["depth_camera"] == "input" and out.metadata["registration"] is None
    rows = slice(35, 55)  # through the box (rows 30-59, columns 53-106)
    # the projector sits at +x: a strip f b (1/1.0 - 1/1.5) = 3.75 px wide left of the box
    hole = ~out.valid[rows, 48:53]
    assert hole[:, -3:].all() and out.valid[rows, :45].all() and out.valid[rows, 107:].all()


def test_on_the_input_grid_the_disparity_steps_take_the_input_cameras_focal_length():
    # native_resolution off: the depth camera is the input camera, the device built on it
    sensor = get_sensor("kinect_v1").only("disparity_quantisation")
    ramp = np.linspace(1.0, 2.0, K_SMALL.width, dtype=np.float32)[None].repeat(K_SMALL.height, 0)
    out = sensorise(None, ramp, K_SMALL.K, sensor, 0)
    steps = K_SMALL.fx * sensor.device.baseline_m / out.depth_m[out.valid] / 0.125
    assert np.abs(steps - np.rint(steps)).max() < 1e-3


def test_specularity_per_mask_drops_depth_on_that_object_only():
    depth = wall_with_box()
    mask = depth < 1.2
    sensor = get_sensor("kinect_v1").only("specular_dropout")
    # a tilted wall, so that incidence is away from normal everywhere
    tilted = depth * (1 + 0.4 * np.linspace(-1, 1, 160, dtype=np.float32))[None, :]
    none = sensorise(None, tilted, K_SMALL.K, sensor, 0)
    shiny = sensorise(None, tilted, K_SMALL.K, sensor, 0, masks=mask[None], specularity=[1.0])
    assert none.valid.all()
    assert (~shiny.valid[mask]).mean() > 0.3 and shiny.valid[~mask].all()
    assert shiny.metadata["assumptions"]["specularity"] == "given"


def test_dark_colour_drops_depth_through_the_derived_reflectance_unless_switched_off():
    rgb = np.full((120, 160, 3), 160, np.uint8)
    rgb[:, :40] = 2  # carbon black
    sensor = get_sensor("kinect_v1").only("native_resolution", "dark_dropout")
    dark = sensorise(rgb, wall_with_box(), K_SMALL.K, sensor, 0)
    off = sensorise(rgb, wall_with_box(), K_SMALL.K, sensor, 0, ir_reflectance=None)
    assert dark.valid[:, 5:35].mean() < 0.05 and dark.valid[:, 60:100].mean() > 0.9
    assert off.valid[:, 5:35].mean() > 0.9
    assert off.metadata["assumptions"]["ir_reflectance"].startswith("unknown")


def test_the_compiled_warp_is_the_software_registration():
    rng = np.random.default_rng(0)
    k = Intrinsics(320, 240, 262.5, 262.5, 159.5, 119.5)
    ramp = np.linspace(0.0, 0.3, 320, dtype=np.float32)[None, :]  # a slanted wall
    depth = wall_with_box(k) + ramp
    depth[rng.random(depth.shape) < 0.05] = 0
    for target, pose in ((get_sensor("kinect_v1").depth_intrinsics.scaled(320, 240),
                          np.linalg.inv(np.asarray(get_sensor("kinect_v1").depth_from_rgb))),
                         (k.scaled(160, 120), np.eye(4)),
                         (k, perturbed_extrinsic(np.eye(4), (0.01, 0.02, 0.03), (1, 2, 3)))):
        want = register_depth(depth, k, target, pose)
        got, values = warp_depth(depth, k, target, pose, values=depth[None] * 2, slope=False)
        # rounding apart only where two points tie in the z-buffer
        assert ((got > 0) == (want > 0)).mean() > 0.999
        assert (np.abs(got - want) < 1e-3).mean() > 0.999
        assert values.shape == (1,) + got.shape


@pytest.mark.parametrize("name", ["kinect_v1", "xtion"])
def test_both_views_in_one_pass_are_the_views_one_at_a_time(name):
    sensor = get_sensor(name)
    k = Intrinsics(320, 240, 262.5, 262.5, 159.5, 119.5)
    depth = wall_with_box(k) + np.linspace(0.0, 0.3, 320, dtype=np.float32)[None, :]
    depth[np.random.default_rng(3).random(depth.shape) < 0.05] = 0
    values = np.stack([depth * 2, depth - 1])
    kd, pose, px = sensor.depth_intrinsics, np.asarray(sensor.depth_from_rgb), sensor.device.projector_x_m
    view, carried, proj = depth_camera_and_projector_views(depth, k, kd, pose, px, values)
    want_view, want_carried = depth_camera_view(depth, k, kd, pose, values)
    assert np.array_equal(view, want_view) and np.array_equal(carried, want_carried)
    assert np.array_equal(proj, projector_depth(depth, k, kd, pose, px))
    assert (view > 0).mean() > 0.5 and (proj > 0).mean() > 0.5


@pytest.mark.parametrize("name", ["kinect_v1", "xtion", "kinect_v2"])
def test_the_compiled_block_registration_gives_the_numpy_pixels(name):
    sensor = get_sensor(name)
    kd, kc = sensor.depth_intrinsics, sensor.rgb_intrinsics
    rng = np.random.default_rng(2)
    depth = wall_with_box(kd) + rng.normal(0, 0.01, (kd.height, kd.width)).astype(np.float32)
    depth[rng.random(depth.shape) < 0.05] = 0
    depth[:, :40] = 0.3  # near enough that the row fill spans many pixels
    true = np.asarray(sensor.depth_from_rgb)
    for pose in (true, perturbed_extrinsic(true, (0.01, 0.003, 0.02), (1, 2, 3))):
        for method in ("ps1080", "openni2", "libfreenect2"):
            np.testing.assert_array_equal(register_depth(depth, kd, kc, pose, method),
                                          register_depth_reference(depth, kd, kc, pose, method))


def test_the_near_infrared_model_from_codes_is_the_model_on_decoded_channels():
    rng = np.random.default_rng(3)
    codes = rng.integers(0, 256, (200, 500, 3), dtype=np.uint8)
    codes[0, :256] = np.arange(256, dtype=np.uint8)[:, None]  # every grey
    linear = render.colour.srgb.srgb_decode(codes / np.float32(255))
    top, low = linear.max(axis=-1), linear.min(axis=-1)
    chroma = (top - low) / np.maximum(top, 1e-6)
    views = render.views
    trust = np.clip((top - views.NIR_CHROMA_FROM) / (views.NIR_CHROMA_FULL - views.NIR_CHROMA_FROM),
                    0.0, 1.0)
    want = np.clip(np.maximum(top, np.float32(views.NIR_DYE_SUBSTRATE) * chroma * trust), 0, 1)
    np.testing.assert_array_equal(near_infrared_reflectance(codes), want.astype(np.float32))
    np.testing.assert_array_equal(near_infrared_reflectance(codes),
                                  near_infrared_reflectance(codes.astype(np.float32)))


# --- bad input: one line naming the parameter --------------------------------------------


def _bad_cases():
    d, k, rgb = wall_with_box(), K_SMALL.K, colour_image()
    return {
        "unknown sensor": (dict(sensor="kinect_v3"), ValueError, "unknown sensor"),
        "sensor type": (dict(sensor=3), TypeError, "sensor"),
        "rgb size": (dict(rgb=rgb[:100]), ValueError, "rgb must have shape"),
        "rgb channels": (dict(rgb=rgb[..., :2]), ValueError, "rgb must have shape"),
        "masks size": (dict(masks=np.zeros((2, 120, 150), bool)), ValueError, "masks"),
        "K shape": (dict(K=np.eye(4)), ValueError, "K must be a 3x3"),
        "K type": (dict(K="525"), TypeError, "K must be"),
        "K centre": (dict(K=K_SMALL.scaled(640, 480).K), ValueError, "K: the principal point"),
        "K size": (dict(K=K_SMALL.scaled(320, 240)), ValueError, "K describes a 320x240 image"),
        "depth in millimetres": (dict(depth=np.rint(d * 1000).astype(np.uint16)), TypeError,
                                 "depth must be float metres"),
        "depth empty": (dict(depth=np.zeros_like(d)), ValueError, "depth has no valid pixel"),
        "depth beyond range": (dict(depth=d * 1000), ValueError,
                               "depth: every valid pixel lies outside kinect_v1's range"),
        "depth not an image": (dict(depth=d[0]), ValueError, "depth must be an \\(H, W\\)"),
        "colour space": (dict(colour_space="adobe"), ValueError, "colour_space"),
        "projector": (dict(projector="render"), ValueError, "projector must be one of"),
        "seed": (dict(seed=-1), ValueError, "seed"),
        "seed type": (dict(seed=1.5), TypeError, "seed"),
        "specularity per mask without masks": (dict(specularity=[0.5]), ValueError,
                                               "specularity"),
        "ir reflectance size": (dict(ir_reflectance=np.ones((10, 10))), ValueError,
                                "ir_reflectance"),
    }, dict(rgb=rgb, depth=d, K=k, sensor="kinect_v1", seed=0)


@pytest.mark.parametrize("case", sorted(_bad_cases()[0]))
def test_bad_input_is_refused_in_one_line_naming_the_parameter(case):
    cases, good = _bad_cases()
    change, error, message = cases[case]
    with pytest.raises(error, match=message) as info:
        sensorise(**{**good, **change})
    assert "\n" not in str(info.value)


# --- derivations against ycbgap's own render of the same scene ----------------------------


def _textured(mesh: trimesh.Trimesh, rgb) -> trimesh.Trimesh:
    uv = (mesh.vertices[:, :2] - mesh.vertices[:, :2].min(0)) / np.ptp(mesh.vertices[:, :2], 0)
    image = Image.fromarray(np.broadcast_to(np.array(rgb, np.uint8), (8, 8, 3)).copy())
    mesh.visual = trimesh.visual.TextureVisuals(uv=uv, image=image)
    return mesh


SIZE = (320, 240)
CAMERA = look_at((-0.5, -0.1, 0.45), (0.03, 0.02, 0.03))


def _small_sensor(name: str):
    sensor = get_sensor(name)
    return dataclasses.replace(sensor, rgb_intrinsics=Intrinsics(320, 240, 300.0, 300.0, 159.5, 119.5),
                               depth_intrinsics=sensor.depth_intrinsics.scaled(*SIZE))


@pytest.fixture(scope="module")
def ideal_views():
    box = _textured(trimesh.creation.box(extents=(0.06, 0.06, 0.12)), (200, 60, 40))
    ball = _textured(trimesh.creation.icosphere(subdivisions=3, radius=0.03), (3, 3, 3))
    objects = (RenderObject("003_cracker_box", 3, box, make_pose(np.eye(3), (0.0, 0.0, 0.06))),
               RenderObject("017_orange", 17, ball, make_pose(np.eye(3), (0.12, 0.08, 0.03))))
    table = TableSpec(size_m=(1.0, 0.8), texture=None, colour_rgb=(0.5, 0.5, 0.5))
    views = {}
    with SceneRenderer(RenderScene(objects, table, studio()), *SIZE) as r:
        for name in ("kinect_v1", "xtion"):
            sensor = _small_sensor(name)
            views[name] = (sensor, render_ideal(r, CAMERA, sensor, full_masks=False))
    return views


@pytest.mark.parametrize("name", ["kinect_v1", "xtion"])
def test_derived_depth_camera_view_is_its_render(ideal_views, name):
    sensor, ideal = ideal_views[name]
    rendered = ideal.depth_inputs.depth
    derived, _ = depth_camera_view(ideal.depth_ideal, ideal.rgb_intrinsics,
                                   sensor.depth_intrinsics,
                                   np.asarray(sensor.depth_from_rgb))
    both = (rendered > 0) & (derived > 0)
    assert both.sum() / (rendered > 0).sum() > 0.9  # the rest: outside the colour camera
    error = np.abs(derived - rendered)[both]
    assert np.median(error) < 1e-5 and (error < 0.005).mean() > 0.99  # apart at edges
    # incidence angles from the derived depth are those of the rendered depth
    k = sensor.depth_intrinsics
    theta = np.degrees(np.abs(incidence_angle(derived, k) - incidence_angle(rendered, k)))
    assert np.median(theta[both]) < 0.05 and np.percentile(theta[both], 90) < 0.5
    # without the surface's slope, the nearest point's own z: a slanted surface in fine
    # steps, normals tilted by a degree or two
    stairs, _ = depth_camera_view(ideal.depth_ideal, ideal.rgb_intrinsics, k,
                                  np.asarray(sensor.depth_from_rgb), slope=False)
    tilt = np.degrees(np.abs(incidence_angle(stairs, k) - incidence_angle(rendered, k)))
    assert np.median(tilt[both]) > 0.5


@pytest.mark.parametrize("name", ["kinect_v1", "xtion"])
def test_derived_projector_depth_and_shadow_are_their_render(ideal_views, name):
    sensor, ideal = ideal_views[name]
    k, px = sensor.depth_intrinsics, sensor.device.projector_x_m
    rendered = ideal.depth_inputs.projector_depth
    derived = projector_depth(ideal.depth_ideal, ideal.rgb_intrinsics, k,
                              np.asarray(sensor.depth_from_rgb), px)
    both = (rendered > 0) & (derived > 0)
    assert both.sum() / (rendered > 0).sum() > 0.85
    assert (np.abs(derived - rendered)[both] < 0.005).mean() > 0.95
    ir = ideal.depth_inputs.depth
    want = rendered_projector_shadow(ir, rendered, k.fx, px)
    got = rendered_projector_shadow(ir, derived, k.fx, px)
    assert want.sum() > 100  # the box shadows the table
    # shadows 3-6 px wide here; the warped silhouettes reach about half a pixel further
    assert (want & got).sum() / (want | got).sum() > 0.75
    # better than the depth camera's own z-buffer along rows (projector="rows")
    rows = projector_shadow(ir[:, ::-1] if px < 0 else ir, k.fx, abs(px))
    rows = rows[:, ::-1] if px < 0 else rows
    assert (want & got).sum() / (want | got).sum() > (want & rows).sum() / (want | rows).sum()
    by_rows = sensorise(None, ideal.depth_ideal, ideal.rgb_intrinsics.K, sensor, 0,
                        projector="rows")
    assert by_rows.metadata["assumptions"]["projector_depth"].startswith("the depth camera's")
    assert by_rows.valid.mean() > 0.5


def test_derived_reflectance_in_the_depth_camera_is_the_rendered_albedos(ideal_views):
    sensor, ideal = ideal_views["kinect_v1"]
    rendered = near_infrared_reflectance(ideal.depth_inputs.ir_albedo)
    depth, values = depth_camera_view(ideal.depth_ideal, ideal.rgb_intrinsics,
                                      sensor.depth_intrinsics, np.asarray(sensor.depth_from_rgb),
                                      near_infrared_reflectance(ideal.albedo)[None])
    both = (depth > 0) & (ideal.depth_inputs.depth > 0)
    assert (np.abs(values[0] - rendered)[both] < 0.02).mean() > 0.97
    assert (rendered[both] < 0.01).sum() > 20  # the black ball is in view


@pytest.mark.parametrize("name", ["kinect_v1", "xtion"])
def test_sensorised_ideal_render_agrees_with_the_native_sensor_path(ideal_views, name):
    sensor, ideal = ideal_views[name]
    native = sensor_frame(ideal, sensor, seed=4).depth_registered
    derived = sensorise(ideal.albedo, ideal.depth_ideal, ideal.rgb_intrinsics.K, sensor, 4)
    a, b = native > 0, derived.valid
    assert (a & b).sum() / (a | b).sum() > 0.95
    # the same noise streams: equal where both saw the same surface
    assert (np.abs(native - derived.depth_m)[a & b] < 0.0005).mean() > 0.97


@pytest.mark.parametrize("name", ["kinect_v1", "xtion"])
def test_the_colour_camera_on_the_lit_image_gives_the_native_colour_frame(ideal_views, name):
    sensor, ideal = ideal_views[name]
    shading = shading_from_passes(ideal.lit, ideal.albedo)
    assert (shading > 1).mean() < 1e-3  # the studio's even light: no radiance above white
    native = sensor_frame(ideal, sensor, seed=4).rgb
    linear = render.colour.srgb.srgb_decode(ideal.albedo / 255.0) * shading[..., None]
    ideal_camera = simulate_colour(ideal.albedo, shading, sensor.only(), 0)  # an sRGB image
    for space, image in (("linear", linear), ("srgb", ideal_camera)):
        out = sensorise(image, ideal.depth_ideal, ideal.rgb_intrinsics.K, sensor, 4,
                        colour_space=space)
        diff = np.abs(out.rgb.astype(int) - native)
        assert diff.mean() < 0.1 and np.percentile(diff, 99) <= 1, space
