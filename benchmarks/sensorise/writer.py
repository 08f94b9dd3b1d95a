"""Writing a sensorised frame into the output BOP set, whole or not at all, and the scene
files gathered from the frames.

One frame of ``<out>/<split>/<scene:06d>/`` is ``rgb/<im:06d>.png`` (the sensor's colour,
when the input has colour), ``depth/<im:06d>.png`` (uint16 in units of the sensor's
``depth_scale`` millimetres), ``valid/<im:06d>.png`` (255 where the new depth is valid),
the carried-over ``mask/`` and ``mask_visib/`` files and ``ycbgap_sensorise/<im:06d>.json``
(its camera entry, ground truth, seed and the transform's metadata). The files are written
under ``<out>/.partial/`` and renamed into place, that JSON last: a frame is done when its
JSON is there. :func:`gather_scene` writes ``scene_camera.json``, ``scene_gt.json`` (when
the input has ground truth) and ``ycbgap_frames.json`` from the frames' JSON files.
"""

from __future__ import annotations

import os
import shutil
import uuid
from pathlib import Path

import numpy as np

from benchmarks.dataset.hashing import hash_contents, hash_files
from render.bop import PATHS, scene_path, to_uint16_mm
from render.png import fast_png_bytes
from sim.serialize import dumps, read_json, write_json

from .readers import FrameRef, InputFrame

PARTIAL = ".partial"
#: zlib level of the PNGs written (1: the fastest that compresses; encoding at the default
#: level cost several times the sensor chains on a 640x480 frame).
PNG_LEVEL = 1
#: Each frame's own record, inside its scene folder.
FRAME_JSON = "ycbgap_sensorise/{im:06d}.json"
VALID = "valid/{im:06d}.png"


def frame_json_path(out: Path, split: str, scene_id: int, im_id: int) -> Path:
    return scene_path(out, split, scene_id) / FRAME_JSON.format(im=im_id)


def resample_masks(masks: np.ndarray | None, k_in: np.ndarray, k_out: np.ndarray,
                   shape: tuple[int, int]) -> np.ndarray | None:
    """Masks (N, H, W) of a camera ``k_in`` seen by a camera ``k_out`` at the same place with
    an image of ``shape`` (nearest pixel; unchanged when both cameras are one)."""
    if masks is None:
        return None
    if masks.shape[1:] == tuple(shape) and np.allclose(k_in, k_out):
        return masks
    h, w = shape
    v, u = np.mgrid[0:h, 0:w]
    rays = np.linalg.inv(k_out) @ np.stack([u.ravel(), v.ravel(), np.ones(h * w)])
    pix = k_in @ rays
    x, y = np.rint(pix[0] / pix[2]).astype(int), np.rint(pix[1] / pix[2]).astype(int)
    inside = (x >= 0) & (x < masks.shape[2]) & (y >= 0) & (y < masks.shape[1])
    out = np.zeros((len(masks), h * w), bool)
    out[:, inside] = masks[:, y[inside], x[inside]]
    return out.reshape(len(masks), h, w)


def _checked(sensed, shape_in: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The transform's depth, validity and K, checked against its width and height."""
    h, w = int(sensed.height), int(sensed.width)
    depth = np.asarray(sensed.depth_m, dtype=np.float32)
    valid = np.asarray(sensed.valid, dtype=bool)
    k = np.asarray(sensed.K, dtype=np.float64)
    if depth.shape != (h, w) or valid.shape != (h, w) or k.shape != (3, 3):
        raise RuntimeError(f"the transform returned depth {depth.shape}, valid {valid.shape} "
                           f"and K {k.shape} for a {w} x {h} frame (input {shape_in})")
    if sensed.rgb is not None and np.asarray(sensed.rgb).shape != (h, w, 3):
        raise RuntimeError(f"the transform returned colour {np.asarray(sensed.rgb).shape} for a "
                           f"{w} x {h} frame")
    return depth, valid, k


def _png(image: np.ndarray) -> bytes:
    return fast_png_bytes(image, PNG_LEVEL)


def frame_files(ref: FrameRef, frame: InputFrame, sensed, depth_scale: float,
                seed: int) -> dict[str, bytes]:
    """The files of one sensorised frame, by path relative to its scene folder."""
    depth, valid, k = _checked(sensed, frame.depth.shape)
    shape = depth.shape
    im = ref.im_id
    files = {PATHS["depth"].format(im=im): _png(to_uint16_mm(depth, depth_scale)),
             VALID.format(im=im): _png((valid & (depth > 0)).astype(np.uint8) * 255)}
    if sensed.rgb is not None:
        files[PATHS["rgb"].format(im=im)] = _png(np.asarray(sensed.rgb, dtype=np.uint8))
    for kind, masks in (("mask", frame.masks), ("mask_visib", frame.masks_visib)):
        moved = resample_masks(masks, frame.K, k, shape)
        for gt, mask in enumerate(() if moved is None else moved):
            files[PATHS[kind].format(im=im, gt=gt)] = _png(mask.astype(np.uint8) * 255)
    camera = {"cam_K": k.ravel().tolist(), "depth_scale": float(depth_scale),
              "width": int(shape[1]), "height": int(shape[0]), **frame.camera}
    record = {"key": ref.key, "seed": int(seed), "files": sorted(files), "camera": camera,
              "gt": frame.gt, "metadata": sensed.metadata}
    files[FRAME_JSON.format(im=im)] = dumps(record).encode("utf-8")
    return files


def write_frame(out: Path, ref: FrameRef, files: dict[str, bytes]) -> tuple[str, int, int]:
    """Write one frame's files into place (through ``<out>/.partial/``, its JSON last).

    Returns
    -------
    (content hash, number of files, bytes) of the frame's files
    """
    scene = scene_path(out, ref.split, ref.scene_id)
    tmp = out / PARTIAL / f"{ref.split}-{ref.scene_id:06d}-{ref.im_id:06d}-{uuid.uuid4().hex[:12]}"
    last = FRAME_JSON.format(im=ref.im_id)
    try:
        for name, data in files.items():
            (tmp / name).parent.mkdir(parents=True, exist_ok=True)
            (tmp / name).write_bytes(data)
        digest = hash_contents(files)  # the bytes just written
        for name in sorted(files, key=lambda n: n == last):
            (scene / name).parent.mkdir(parents=True, exist_ok=True)
            os.replace(tmp / name, scene / name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return digest


def frame_hash(scene: Path, im_id: int) -> tuple[str, int, int]:
    """Re-hash a written frame from the files its JSON lists."""
    path = scene / FRAME_JSON.format(im=im_id)
    listed = read_json(path).get("files")
    if not isinstance(listed, list):
        raise ValueError(f"{path}: files must list the frame's files")
    return hash_files(scene, [*listed, FRAME_JSON.format(im=im_id)])


def done_frames(scene: Path) -> list[int]:
    """Image ids of the frames whole in a scene folder (their JSON is there)."""
    folder = scene / Path(FRAME_JSON).parent
    if not folder.is_dir():
        return []
    return sorted(int(p.stem) for p in folder.glob("*.json") if p.stem.isdigit())


def scene_documents(scene: Path) -> dict[str, dict]:
    """``scene_camera.json``, ``scene_gt.json`` (when the frames carry ground truth) and
    ``ycbgap_frames.json`` of a scene folder, gathered from its frames' JSON files."""
    cams, gts, metas = {}, {}, {}
    has_gt = False
    for im in done_frames(scene):
        record = read_json(scene / FRAME_JSON.format(im=im))
        cams[str(im)] = record["camera"]
        if record.get("gt") is not None:
            has_gt = True
            gts[str(im)] = record["gt"]
        metas[str(im)] = {"key": record["key"], "seed": record["seed"], **record["metadata"]}
    out = {PATHS["scene_camera"]: cams, PATHS["frames_meta"]: metas}
    if has_gt:
        out[PATHS["scene_gt"]] = gts
    return out


def gather_scene(scene: Path) -> None:
    """Write a scene folder's BOP JSON files from its frames (atomically, each)."""
    for name, document in scene_documents(scene).items():
        write_json(scene / name, document)


def write_root_camera(out: Path, scene: Path) -> None:
    """The dataset's ``camera.json`` from the first frame of ``scene``."""
    frames = done_frames(scene)
    if not frames:
        return
    cam = read_json(scene / FRAME_JSON.format(im=frames[0]))["camera"]
    k = cam["cam_K"]
    write_json(out / PATHS["camera"], {
        "cx": k[2], "cy": k[5], "fx": k[0], "fy": k[4], "width": cam["width"],
        "height": cam["height"], "depth_scale": cam["depth_scale"]})
