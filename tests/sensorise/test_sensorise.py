"""``ycbgap sensorise`` on small frames made in code: BlenderProc's ``train_pbr`` layout
through each sensor, ``--verify``, the same bytes whatever the worker count, resuming, and
TUM and ``.npz`` inputs. The per-frame transform is a stand-in on the existing depth chain
(``sensorise_standin``), passed through the run's ``transform`` parameter."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
from sensorise_standin import (
    FAIL_ENV,
    K,
    box_mask,
    colour,
    failing_sensorise,
    make_npz,
    make_train_pbr,
    make_tum,
    scene_depth,
    standin_sensorise,
)

from benchmarks.cli import main
from benchmarks.sensorise import frame_seed, read_manifest, sensorise_dataset, verify
from benchmarks.sensorise.writer import resample_masks
from render.bop import from_uint16_mm
from render.sensors import get_sensor

SCENE = "train_pbr/000000"


def tree(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


@pytest.fixture(scope="module")
def train_pbr(tmp_path_factory) -> Path:
    return make_train_pbr(tmp_path_factory.mktemp("in") / "bop", frames=3)


@pytest.fixture(scope="module")
def reference(train_pbr, tmp_path_factory) -> Path:
    """The train_pbr set through the Kinect v1 with one worker."""
    out = tmp_path_factory.mktemp("ref") / "kinect_v1"
    summary = sensorise_dataset(train_pbr, out, "kinect_v1", seed=7, transform=standin_sensorise)
    assert summary.generated == 3 and summary.complete
    return out


@pytest.mark.parametrize("sensor", ["kinect_v1", "xtion", "kinect_v2"])
def test_train_pbr_through_each_sensor(sensor, train_pbr, tmp_path, capsys):
    out = tmp_path / sensor
    summary = sensorise_dataset(train_pbr, out, sensor, seed=7, transform=standin_sensorise)
    assert (summary.generated, summary.skipped, summary.count) == (3, 0, 3)
    scene = out / SCENE
    config = get_sensor(sensor)
    cams = json.loads((scene / "scene_camera.json").read_text())
    given = json.loads((train_pbr / SCENE / "scene_gt.json").read_text())
    assert json.loads((scene / "scene_gt.json").read_text()) == given  # ground truth carried over
    for im in range(3):
        cam = cams[str(im)]
        assert cam["depth_scale"] == config.depth_scale and cam["cam_K"] == K.ravel().tolist()
        assert (cam["width"], cam["height"]) == (64, 48) and "cam_R_w2c" in cam
        raw = iio.imread(scene / "depth" / f"{im:06d}.png")
        valid = iio.imread(scene / "valid" / f"{im:06d}.png") > 0
        assert raw.dtype == np.uint16 and raw.shape == (48, 64)
        np.testing.assert_array_equal(valid, raw > 0)
        depth = from_uint16_mm(raw, config.depth_scale)
        # the sensor's depth of the frame, at the sensor's depth scale
        given_depth = from_uint16_mm(iio.imread(train_pbr / SCENE / "depth" / f"{im:06d}.png"), 0.1)
        expected = standin_sensorise(None, given_depth, K, sensor,
                                     frame_seed(7, f"{SCENE}/{im:06d}")).depth_m
        assert np.abs(depth - expected).max() <= config.depth_scale / 1000 / 2 + 1e-6
        assert 0.5 < valid.mean()
        np.testing.assert_array_equal(iio.imread(scene / "mask_visib" / f"{im:06d}_000000.png") > 0,
                                      box_mask(im))
        assert iio.imread(scene / "rgb" / f"{im:06d}.png").shape == (48, 64, 3)
    assert not (out / ".partial").exists()
    assert verify(out).good
    assert main(["sensorise", "--out", str(out), "--verify"]) == 0
    assert "3 of 3 frame(s) match the manifest" in capsys.readouterr().out


def test_another_worker_count_gives_the_same_bytes(train_pbr, reference, tmp_path):
    out = tmp_path / "two"
    summary = sensorise_dataset(train_pbr, out, "kinect_v1", seed=7, workers=2,
                                transform=standin_sensorise)
    assert summary.generated == 3
    assert tree(out) == tree(reference)
    again = sensorise_dataset(train_pbr, out, "kinect_v1", seed=7, workers=2,
                              transform=standin_sensorise)
    assert (again.generated, again.skipped) == (0, 3)  # a rerun skips every frame
    assert tree(out) == tree(reference)


def test_a_frame_gets_its_seed_from_its_name_not_its_place(train_pbr, reference, tmp_path):
    """A scene that lists only image 2 gives image 2 the same bytes as the whole scene does."""
    single = tmp_path / "single"
    shutil.copytree(train_pbr, single)
    cams_path = single / SCENE / "scene_camera.json"
    cams = json.loads(cams_path.read_text())
    cams_path.write_text(json.dumps({"2": cams["2"]}))
    out = tmp_path / "out"
    sensorise_dataset(single, out, "kinect_v1", seed=7, transform=standin_sensorise)
    for name in ("depth/000002.png", "valid/000002.png", "rgb/000002.png",
                 "ycbgap_sensorise/000002.json"):
        assert (out / SCENE / name).read_bytes() == (reference / SCENE / name).read_bytes()
    other = tmp_path / "other-seed"
    sensorise_dataset(single, other, "kinect_v1", seed=8, transform=standin_sensorise)
    assert (other / SCENE / "depth/000002.png").read_bytes() != \
        (reference / SCENE / "depth/000002.png").read_bytes()


def test_resume_after_a_run_stopped_part_way(train_pbr, reference, tmp_path, monkeypatch):
    marker = tmp_path / "fail.npy"
    # the depth of frame 2 as read: the frame the failing transform refuses
    np.save(marker, from_uint16_mm(iio.imread(train_pbr / SCENE / "depth" / "000002.png"), 0.1))
    monkeypatch.setenv(FAIL_ENV, str(marker))
    out = tmp_path / "resumed"
    with pytest.raises(ValueError, match="planted failure"):
        sensorise_dataset(train_pbr, out, "kinect_v1", seed=7, transform=failing_sensorise)
    # only whole frames: 0 and 1 with every file, nothing of frame 2, no temporary files
    assert not (out / ".partial").exists()
    assert sorted(read_manifest(out)["frames"]) == [f"{SCENE}/000000", f"{SCENE}/000001"]
    assert not list((out / SCENE).rglob("000002*"))
    for name, data in tree(out).items():
        if name.startswith(SCENE) and Path(name).name.startswith("0000"):  # a frame's file
            assert data == (reference / name).read_bytes(), name
    report = verify(out)
    assert len(report.ok) == 2 and not report.corrupt and not report.good
    assert main(["sensorise", "--out", str(out), "--verify"]) == 1
    monkeypatch.delenv(FAIL_ENV)
    summary = sensorise_dataset(train_pbr, out, "kinect_v1", seed=7, transform=failing_sensorise)
    assert (summary.generated, summary.skipped) == (1, 2)
    assert {k: v for k, v in tree(out).items() if k != "manifest.json"} == \
        {k: v for k, v in tree(reference).items() if k != "manifest.json"}
    # a manifest lost with the run (killed before it was written) is rebuilt from the frames
    (out / "manifest.json").unlink()
    (out / SCENE / "depth" / "000001.png").unlink()
    (out / SCENE / "ycbgap_sensorise" / "000001.json").unlink()  # frame 1 never finished
    summary = sensorise_dataset(train_pbr, out, "kinect_v1", seed=7, transform=failing_sensorise)
    assert (summary.generated, summary.skipped) == (1, 2)
    manifest, ref = read_manifest(out), read_manifest(reference)
    assert manifest["frames"] == ref["frames"]


def test_verify_finds_a_changed_frame(reference, tmp_path, capsys):
    out = tmp_path / "copy"
    shutil.copytree(reference, out)
    path = out / SCENE / "depth" / "000001.png"
    raw = iio.imread(path)
    raw[0, 0] += 1
    iio.imwrite(path, raw, extension=".png")
    report = verify(out)
    assert report.corrupt == (f"{SCENE}/000001",) and not report.good
    assert main(["sensorise", "--out", str(out), "--verify"]) == 1
    assert f"corrupt: 1 frame(s): {SCENE}/000001" in capsys.readouterr().out


def test_another_sensor_into_the_same_out_is_refused(train_pbr, reference, tmp_path):
    out = tmp_path / "copy"
    shutil.copytree(reference, out)
    before = tree(out)
    with pytest.raises(ValueError, match="holds frames of another run"):
        sensorise_dataset(train_pbr, out, "xtion", seed=7, transform=standin_sensorise)
    assert tree(out) == before


def test_a_tum_folder(tmp_path):
    root = make_tum(tmp_path / "tum", frames=2)
    out = tmp_path / "out"
    summary = sensorise_dataset(root, out, "kinect_v2", seed=1, transform=standin_sensorise)
    assert summary.generated == 2 and verify(out).good
    scene = out / "train" / "000000"
    meta = json.loads((scene / "ycbgap_frames.json").read_text())
    assert [meta[str(i)]["key"] for i in range(2)] == ["1305031102.000000", "1305031102.100000"]
    depth = from_uint16_mm(iio.imread(scene / "depth" / "000001.png"), 1.0)
    valid = depth > 0
    # TUM's 5000 units per metre read as metres: the Kinect v2's depth near the input's
    assert np.median(np.abs(depth[valid] - scene_depth(1)[valid])) < 0.02
    np.testing.assert_array_equal(iio.imread(scene / "rgb" / "000000.png"), colour(0))
    assert not (scene / "scene_gt.json").exists()  # no ground truth in, none out


def test_npz_frames(tmp_path):
    root = make_npz(tmp_path / "npz", frames=2)
    out = tmp_path / "out"
    summary = sensorise_dataset(root, out, "xtion", seed=1, transform=standin_sensorise)
    assert summary.generated == 2 and verify(out).good
    scene = out / "train" / "000000"
    assert (scene / "rgb" / "000000.png").is_file()
    assert not (scene / "rgb" / "000001.png").exists()  # the second has no colour: depth alone
    cams = json.loads((scene / "scene_camera.json").read_text())
    assert cams["1"]["depth_scale"] == 0.1
    # one .npz file alone
    single = tmp_path / "single"
    assert sensorise_dataset(root / "frame_000.npz", single, "xtion", seed=1,
                             transform=standin_sensorise).generated == 1
    assert (single / "train" / "000000" / "depth" / "000000.png").read_bytes() == \
        (scene / "depth" / "000000.png").read_bytes()


def test_npy_triples(tmp_path):
    root = tmp_path / "npy"
    root.mkdir()
    np.save(root / "a_depth.npy", scene_depth(0).astype(np.float32))
    np.save(root / "a_rgb.npy", colour(0))
    np.save(root / "K.npy", K)
    out = tmp_path / "out"
    assert sensorise_dataset(root, out, "kinect_v1", transform=standin_sensorise).generated == 1
    assert verify(out).good


@pytest.mark.slow
def test_ray_gives_the_same_bytes(train_pbr, reference, tmp_path):
    ray = pytest.importorskip("ray")
    here = Path(__file__).resolve()
    path = os.pathsep.join([str(here.parents[2]), str(here.parent),
                            os.environ.get("PYTHONPATH", "")])
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"PYTHONPATH": path}})
    try:
        out = tmp_path / "ray"
        summary = sensorise_dataset(train_pbr, out, "kinect_v1", seed=7, backend="ray",
                                    transform=standin_sensorise)
        assert summary.generated == 3
    finally:
        ray.shutdown()
    assert tree(out) == tree(reference)


def test_masks_follow_a_sensor_image_of_another_size():
    """A transform that returns another grid (the sensor's own resolution) gets the masks
    resampled to it: the same rays, nearest pixel."""
    mask = box_mask(0)[None]
    assert resample_masks(mask, K, K, (48, 64)) is mask
    half = np.diag([0.5, 0.5, 1.0]) @ K
    half[:2, 2] = (K[:2, 2] + 0.5) / 2 - 0.5  # pixel centres of a half-size image
    small = resample_masks(mask, K, half, (24, 32))
    assert small.shape == (1, 24, 32)
    np.testing.assert_array_equal(small[0], mask[0][::2, ::2] | mask[0][1::2, 1::2])


def test_the_command_runs_render_sensorise(train_pbr, tmp_path, capsys):
    out = tmp_path / "out"
    args = ["sensorise", "--in", str(train_pbr), "--sensor", "kinect_v1", "--out", str(out),
            "--no-progress", "--verify"]
    assert main(args) == 0
    assert "3 of 3 frame(s) match the manifest" in capsys.readouterr().out
    assert read_manifest(out)["config"]["transform"] == "render.sensorise"


def test_train_pbr_without_masks_or_colour(tmp_path):
    """Masks and colour are optional: ground truth without masks is carried over as it is,
    and a scene without rgb/ is sensorised as depth alone."""
    root = make_train_pbr(tmp_path / "in", frames=2, masks=False)
    shutil.rmtree(root / SCENE / "rgb")
    out = tmp_path / "out"
    assert sensorise_dataset(root, out, "xtion", transform=standin_sensorise).generated == 2
    scene = out / SCENE
    assert not (scene / "rgb").exists() and not (scene / "mask").exists()
    assert (scene / "depth" / "000001.png").is_file() and (scene / "valid" / "000001.png").is_file()
    assert json.loads((scene / "scene_gt.json").read_text()) == \
        json.loads((root / SCENE / "scene_gt.json").read_text())
    assert verify(out).good
