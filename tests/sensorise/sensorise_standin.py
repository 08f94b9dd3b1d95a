"""A small deterministic stand-in for ``render.sensorise`` (the sensor's depth chain from
``render.sensors.simulate_depth``, the colour passed through), and small input datasets
made in code: BlenderProc's ``train_pbr`` layout, a TUM folder and ``.npz`` files.

Module-level functions only: the stand-in travels to spawned workers by name.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import imageio.v3 as iio
import numpy as np

from render.sensors import get_sensor, simulate_depth
from sim.camera import Intrinsics

W, H = 64, 48
K = np.array([[60.0, 0.0, 31.5], [0.0, 60.0, 23.5], [0.0, 0.0, 1.0]])
#: A frame key the failing stand-in refuses (set in the environment, read in each worker).
FAIL_ENV = "YCBGAP_TEST_SENSORISE_FAIL"
#: Seconds the slow stand-in waits per frame (set in the environment).
SLEEP_ENV = "YCBGAP_TEST_SENSORISE_SLEEP"


@dataclass
class StandInFrame:
    rgb: np.ndarray | None
    depth_m: np.ndarray
    valid: np.ndarray
    K: np.ndarray
    width: int
    height: int
    metadata: dict = field(default_factory=dict)


def standin_sensorise(rgb, depth, K, sensor, seed, *, masks=None, colour_space="srgb"):
    """``render.sensorise``'s contract on ``simulate_depth``: the sensor's depth chain on
    the frame's own grid, colour unchanged."""
    config = get_sensor(sensor)
    h, w = depth.shape
    out = simulate_depth(np.asarray(depth, np.float32), Intrinsics.from_K(K, w, h), config, seed)
    out = np.asarray(out, np.float32)
    return StandInFrame(None if rgb is None else np.asarray(rgb), out, out > 0, np.asarray(K),
                        w, h, {"sensor": config.name, "seed": int(seed), "stand_in": True})


def failing_sensorise(rgb, depth, K, sensor, seed, *, masks=None, colour_space="srgb"):
    """The stand-in, except that it raises on depth equal to a frame saved beside the
    environment's marker (used to stop a run part way)."""
    marker = os.environ.get(FAIL_ENV)
    if marker and np.array_equal(np.load(marker), depth):
        raise ValueError("planted failure on this frame")
    return standin_sensorise(rgb, depth, K, sensor, seed, masks=masks)


def slow_sensorise(rgb, depth, K, sensor, seed, *, masks=None, colour_space="srgb"):
    """The stand-in after waiting :data:`SLEEP_ENV` seconds (so a run can be killed part way)."""
    time.sleep(float(os.environ.get(SLEEP_ENV, "0")))
    return standin_sensorise(rgb, depth, K, sensor, seed, masks=masks)


def scene_depth(i: int) -> np.ndarray:
    """(H, W) metres: a tilted plane at 1.0-1.4 m and a box 0.2 m nearer, moved per frame."""
    v, u = np.mgrid[0:H, 0:W]
    depth = 1.0 + 0.4 * v / H + 0.02 * i
    depth[10:30, 10 + 3 * i:30 + 3 * i] -= 0.2
    return depth


def box_mask(i: int) -> np.ndarray:
    mask = np.zeros((H, W), bool)
    mask[10:30, 10 + 3 * i:30 + 3 * i] = True
    return mask


def colour(i: int) -> np.ndarray:
    rng = np.random.default_rng(i)
    return rng.integers(0, 255, (H, W, 3), dtype=np.uint8)


def make_train_pbr(root: Path, frames: int = 3, depth_scale: float = 0.1, masks: bool = True,
                   gt: bool = True, depth: bool = True, depth_size: tuple[int, int] = (H, W),
                   depth_m=None) -> Path:
    """BlenderProc's BOP ``train_pbr`` layout: ``<root>/train_pbr/000000/`` with JPEG colour,
    uint16 depth at ``depth_scale`` mm per unit, ``scene_camera.json``, ``scene_gt.json``
    and ``mask/``, ``mask_visib/``. Returns the dataset root."""
    scene = root / "train_pbr" / "000000"
    for d in ("rgb", "depth", "mask", "mask_visib"):
        (scene / d).mkdir(parents=True, exist_ok=True)
    cams, gts = {}, {}
    for i in range(frames):
        iio.imwrite(scene / "rgb" / f"{i:06d}.jpg", colour(i), extension=".jpg")
        z = scene_depth(i) if depth_m is None else np.full((H, W), float(depth_m))
        if depth:
            raw = np.rint(z * 1000 / depth_scale).astype(np.uint16)
            raw = raw[:depth_size[0], :depth_size[1]] if depth_size != (H, W) else raw
            iio.imwrite(scene / "depth" / f"{i:06d}.png", raw, extension=".png")
        if masks:
            for kind in ("mask", "mask_visib"):
                iio.imwrite(scene / kind / f"{i:06d}_000000.png",
                            box_mask(i).astype(np.uint8) * 255, extension=".png")
        cams[str(i)] = {"cam_K": K.ravel().tolist(), "depth_scale": depth_scale,
                        "cam_R_w2c": np.eye(3).ravel().tolist(), "cam_t_w2c": [0.0, 0.0, 0.0]}
        gts[str(i)] = [{"obj_id": 3, "cam_R_m2c": np.eye(3).ravel().tolist(),
                        "cam_t_m2c": [0.0, 0.0, 800.0 + 20 * i]}]
    if not depth:
        (scene / "depth").rmdir()
    if not masks:
        (scene / "mask").rmdir()
        (scene / "mask_visib").rmdir()
    (scene / "scene_camera.json").write_text(json.dumps(cams))
    if gt:
        (scene / "scene_gt.json").write_text(json.dumps(gts))
    return root


def make_tum(root: Path, frames: int = 2) -> Path:
    """A TUM RGB-D folder (rgb.txt, depth.txt, depth at 5000 units per metre) with an
    Open3D-style intrinsics file."""
    (root / "rgb").mkdir(parents=True)
    (root / "depth").mkdir()
    rgb_lines, depth_lines = ["# colour"], ["# depth"]
    for i in range(frames):
        stamp = 1305031102.0 + 0.1 * i
        iio.imwrite(root / "rgb" / f"{stamp:.6f}.png", colour(i), extension=".png")
        raw = np.rint(scene_depth(i) * 5000).astype(np.uint16)
        iio.imwrite(root / "depth" / f"{stamp + 0.005:.6f}.png", raw, extension=".png")
        rgb_lines.append(f"{stamp:.6f} rgb/{stamp:.6f}.png")
        depth_lines.append(f"{stamp + 0.005:.6f} depth/{stamp + 0.005:.6f}.png")
    (root / "rgb.txt").write_text("\n".join(rgb_lines) + "\n")
    (root / "depth.txt").write_text("\n".join(depth_lines) + "\n")
    (root / "intrinsic.json").write_text(json.dumps(
        {"width": W, "height": H, "fx": K[0, 0], "fy": K[1, 1], "cx": K[0, 2], "cy": K[1, 2]}))
    return root


def make_npz(root: Path, frames: int = 2) -> Path:
    """``.npz`` frames: ``depth`` (metres), ``K`` and, on all but the last, ``rgb``."""
    root.mkdir(parents=True)
    for i in range(frames):
        arrays = {"depth": scene_depth(i).astype(np.float32), "K": K}
        if i < frames - 1:
            arrays["rgb"] = colour(i)
        np.savez(root / f"frame_{i:03d}.npz", **arrays)
    return root
