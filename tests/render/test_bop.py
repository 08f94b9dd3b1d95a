"""BOP writer and readers: round trip, sorted JSON, no silent depth overflow, one frame as
plain arrays, preview."""

from __future__ import annotations

import json

import numpy as np
import pytest

from render.bop import (
    PATHS,
    bop_image_ids,
    from_uint16_mm,
    load_bop_frame,
    read_bop_scene,
    to_uint16_mm,
    write_bop_scene,
)
from render.frame import Frame
from render.preview import NO_DATA, preview_image, write_preview
from sim.camera import Intrinsics
from sim.transforms import look_at, make_pose

K = Intrinsics(64, 48, 60.0, 60.0, 31.5, 23.5)


def synthetic_frame(seed: int, far: float = 1.2) -> Frame:
    rng = np.random.default_rng(seed)
    depth = np.full((48, 64), far, np.float32)
    depth[10:30, 20:40] = 0.8123
    depth[:, :5] = 0
    masks = np.zeros((2, 48, 64), bool)
    masks[0, 10:30, 20:40] = True
    masks[1, 25:40, 30:50] = True
    visib = masks.copy()
    visib[1, 25:30, 30:40] = False
    poses = np.stack([make_pose(np.eye(3), (0.01, 0.02, 0.8)),
                      make_pose(look_at((0, 0, 0), (1, 1, 1))[:3, :3], (-0.05, 0.03, 1.0))])
    return Frame(rgb=rng.integers(0, 256, (48, 64, 3), dtype=np.uint8), depth=depth,
                 rgb_intrinsics=K, depth_intrinsics=K,
                 world_from_camera=look_at((0.3, -0.4, 0.9), (0, 0, 0)), rgb_from_depth=np.eye(4),
                 depth_registered=depth, obj_ids=(3, 17), object_keys=("003_a", "017_b"),
                 camera_from_object=poses, masks=masks, masks_visib=visib,
                 metadata={"seed": seed, "sensor": "kinect_v1"})


@pytest.mark.parametrize("depth_scale", [1.0, 0.1])
def test_bop_round_trip(tmp_path, depth_scale):
    frames = [synthetic_frame(0), synthetic_frame(1)]
    scene_dir = write_bop_scene(frames, tmp_path, split="test", scene_id=4,
                                depth_scale=depth_scale, models={3: {"diameter": 100.0}})
    assert scene_dir == tmp_path / "test" / "000004"
    assert (scene_dir / PATHS["mask_visib"].format(im=1, gt=1)).exists()
    back = read_bop_scene(scene_dir)
    assert len(back) == 2
    for a, b in zip(frames, back, strict=True):
        np.testing.assert_array_equal(a.rgb, b.rgb)
        np.testing.assert_allclose(b.depth_registered, a.depth_registered,
                                   atol=depth_scale / 2000 + 1e-7)
        np.testing.assert_array_equal(a.masks, b.masks)
        np.testing.assert_array_equal(a.masks_visib, b.masks_visib)
        np.testing.assert_allclose(b.camera_from_object, a.camera_from_object, atol=1e-9)
        np.testing.assert_allclose(b.world_from_camera, a.world_from_camera, atol=1e-9)
        np.testing.assert_allclose(b.rgb_intrinsics.K, a.rgb_intrinsics.K)
        assert b.obj_ids == a.obj_ids and b.object_keys == a.object_keys
        assert b.metadata["seed"] == a.metadata["seed"]
    info = json.loads((scene_dir / "scene_gt_info.json").read_text())
    assert info["0"][1]["px_count_visib"] == frames[0].masks_visib[1].sum()
    assert info["0"][0]["bbox_obj"] == [20, 10, 20, 20]
    for name in ("scene_camera", "scene_gt", "scene_gt_info"):
        text = (scene_dir / PATHS[name]).read_text()
        assert text == json.dumps(json.loads(text), sort_keys=True, indent=2) + "\n"
    assert info["0"][0]["px_count_valid"] == frames[0].masks[0].sum()  # all measured
    camera = json.loads((tmp_path / PATHS["camera"]).read_text())
    assert camera["fx"] == 60.0 and camera["width"] == 64
    models = json.loads((tmp_path / PATHS["models_info"]).read_text())
    assert models["3"]["diameter"] == 100.0


def test_a_scene_keeps_the_image_ids_it_is_given(tmp_path):
    """A scene that pairs with another image by image (a twin of a real scene) keeps that
    scene's image ids; ids that cannot be written are refused before any file is."""
    frames = [synthetic_frame(0), synthetic_frame(1)]
    scene_dir = write_bop_scene(frames, tmp_path, image_ids=[3, 17])
    assert bop_image_ids(scene_dir) == [3, 17]
    assert (scene_dir / PATHS["mask_visib"].format(im=17, gt=1)).exists()
    back = read_bop_scene(scene_dir)
    np.testing.assert_array_equal(back[1].rgb, frames[1].rgb)
    for bad in ([3], [3, 3], [3, -1], [3, True]):
        with pytest.raises(ValueError, match="image_ids must be 2 distinct non-negative"):
            write_bop_scene(frames, tmp_path / "bad", image_ids=bad)
    assert not (tmp_path / "bad").exists()


def test_depth_overflow_is_an_error_not_a_clamp(tmp_path):
    with pytest.raises(ValueError, match="overflows uint16"):
        write_bop_scene([synthetic_frame(0, far=7.0)], tmp_path, depth_scale=0.1)
    write_bop_scene([synthetic_frame(0, far=7.0)], tmp_path, depth_scale=1.0)  # fits in mm


def test_depth_png_units_both_ways():
    depth = np.array([[0.0, 0.8123], [1.5, 6.5535]], np.float32)
    stored = to_uint16_mm(depth, 0.1)
    assert stored.dtype == np.uint16 and stored.tolist() == [[0, 8123], [15000, 65535]]
    back = from_uint16_mm(stored, 0.1)
    assert back.dtype == np.float32
    np.testing.assert_allclose(back, depth, atol=1e-7)


def test_one_frame_as_plain_arrays(tmp_path):
    """load_bop_frame reads what the writer wrote: NaN where no depth, the visible masks,
    the world pose."""
    frame = synthetic_frame(0)
    scene_dir = write_bop_scene([frame], tmp_path, depth_scale=1.0)
    fr = load_bop_frame(scene_dir)
    assert fr.im_id == 0 and fr.obj_ids == [3, 17] and bop_image_ids(scene_dir) == [0]
    np.testing.assert_array_equal(fr.rgb, frame.rgb)
    np.testing.assert_array_equal(np.stack(fr.gt_masks), frame.masks_visib)
    assert np.isnan(fr.depth[:, :5]).all()
    np.testing.assert_allclose(fr.depth[10:30, 20:40], 0.812, atol=1e-7)  # stored in mm
    np.testing.assert_allclose(fr.camera_pose, frame.world_from_camera, atol=1e-9)
    np.testing.assert_allclose(fr.K, K.K)
    with pytest.raises(ValueError, match="image id 5 not in"):
        load_bop_frame(scene_dir, 5)
    (scene_dir / PATHS["mask_visib"].format(im=0, gt=1)).unlink()
    with pytest.raises(ValueError, match="000000_000001.png: ground-truth mask missing"):
        load_bop_frame(scene_dir)
    (scene_dir / PATHS["mask_visib"].format(im=0, gt=0)).unlink()
    np.testing.assert_array_equal(np.stack(load_bop_frame(scene_dir).gt_masks), frame.masks)
    for gt in (0, 1):  # no mask of either kind for a ground-truth entry: an error
        (scene_dir / PATHS["mask"].format(im=0, gt=gt)).unlink()
    with pytest.raises(ValueError, match="000000_000000.png: ground-truth mask missing"):
        load_bop_frame(scene_dir)


def test_preview_shows_colour_depth_and_masks(tmp_path):
    frames = [synthetic_frame(0), synthetic_frame(1)]
    image = preview_image(frames, row_height=48)
    assert image.shape[0] == 2 * (48 + 4)
    depth_panel = image[:48, 64 + 4:128 + 4]
    assert np.all(depth_panel[:, :5] == NO_DATA)  # no data is visible as such
    path = write_preview(frames, tmp_path / "preview.png")
    assert path.stat().st_size > 1000


@pytest.mark.parametrize("depth_scale", [1.0, 0.1, 0.25])
def test_uint16_units_are_the_rounded_numpy_units(depth_scale):
    depth = (np.random.default_rng(4).random((48, 64)) * 6 - 1).astype(np.float32)
    depth[0, :6] = [np.nan, -np.inf, 0.0, -0.0, 0.0005, 0.0015]  # none, none, ..., ties to even
    depth = np.minimum(depth, 6.0 * depth_scale)
    units = np.where(depth.astype(np.float64) > 0, depth.astype(np.float64) * 1000.0 / depth_scale, 0.0)
    np.testing.assert_array_equal(to_uint16_mm(depth, depth_scale), np.rint(units).astype(np.uint16))
    assert to_uint16_mm(np.zeros((0, 3))).shape == (0, 3)
    with pytest.raises(ValueError, match="depth 67.500 m overflows uint16"):  # the largest named
        to_uint16_mm(np.array([[1.0, 66.0, 67.5, np.inf * 0]]))
