"""The BOP dataset format (Hodan et al., BOP: Benchmark for 6D Object Pose Estimation): the
one reader and writer of BOP scenes, their camera and ground-truth JSON, masks and depth PNGs.

Layout (path templates in :data:`PATHS`, docs/references.md, "BOP format"):
``<split>/<scene_id:06d>/rgb/<im:06d>.png``, ``depth/<im:06d>.png`` (uint16, millimetres =
value * depth_scale), ``mask/`` and ``mask_visib/`` (``<im:06d>_<gt:06d>.png``),
``scene_camera.json`` (cam_K, depth_scale, cam_R_w2c, cam_t_w2c in mm), ``scene_gt.json``
(obj_id, cam_R_m2c, cam_t_m2c in mm), ``scene_gt_info.json``, and ``models/models_info.json``
and ``camera.json`` at the dataset root. ``ycbgap_frames.json`` adds each frame's metadata
(seed, sensor, switches, class keys) beside the BOP files.

Writing: :func:`write_bop_scene` (JSON with sorted keys, atomically; the depth stored is the
depth registered to the colour camera, as BOP expects one camera per image),
:func:`models_info`, :func:`to_uint16_mm` (the depth PNG encoding).

Reading, three views of one format:

- :func:`read_bop_scene`: a scene ycbgap wrote, back as the Frames it was written from.
- :func:`load_bop_scene` / :func:`load_bop`: BOP datasets from elsewhere (real YCB-Video in
  BOP form, for instance): colour as ``rgb/`` PNG or JPEG (or ``gray/``), per-image
  ``depth_scale``, no world pose in the test splits (``cam_R_w2c`` absent: the camera is the
  world), and the full ``mask/`` folder possibly absent (visible masks only).

Every reader checks what it reads where it reads it, one line naming the file (and the
image and key) otherwise: the scene JSON files' schemas (:func:`_scene_json`,
:func:`_camera`, :func:`_ground_truth`), the camera matrix
(:meth:`sim.camera.Intrinsics.from_K`), the images (:mod:`render.image_file`: regular
files under a size cap, masks binary in any encoding and of their image's size), and one
mask per ground-truth entry (an image without entries has empty ground truth).
``scene_gt_info.json`` is written by :func:`write_bop_scene`; :func:`load_bop_scene` reads
its ``visib_fract`` (the share of each object visible) into ``metadata["visib_fract"]``.
- :func:`load_bop_frame`: one image as the plain arrays recognition takes (:class:`BopFrame`:
  NaN where the depth is invalid, the visible masks only).
- :class:`BopSceneFiles`: one image at a time as stored (:class:`BopImage`: colour and
  masks optional, the JSON entries kept), for tools that carry a scene over.
"""

from __future__ import annotations

import io
import logging
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import imageio.v3 as iio
import numba
import numpy as np

from render.frame import Frame
from render.image_file import read_image, read_mask
from sim.camera import Intrinsics
from sim.configfile import short_repr
from sim.serialize import atomic_write_bytes, read_json, write_json
from sim.transforms import invert

__all__ = ["PATHS", "BopFrame", "BopImage", "BopSceneFiles", "bop_image_ids", "from_uint16_mm",
           "load_bop", "load_bop_frame", "load_bop_scene", "models_info", "png_bytes",
           "read_bop_scene", "scene_path", "to_uint16_mm", "write_bop_scene"]

log = logging.getLogger(__name__)

PATHS = {
    "rgb": "rgb/{im:06d}.png",
    "depth": "depth/{im:06d}.png",
    "mask": "mask/{im:06d}_{gt:06d}.png",
    "mask_visib": "mask_visib/{im:06d}_{gt:06d}.png",
    "scene_camera": "scene_camera.json",
    "scene_gt": "scene_gt.json",
    "scene_gt_info": "scene_gt_info.json",
    "frames_meta": "ycbgap_frames.json",
    "models_info": "models/models_info.json",
    "camera": "camera.json",
}
#: Colour folders a BOP scene may hold (the first present is read).
COLOUR_DIRS = ("rgb", "gray")
#: Image file suffixes a BOP image may have, tried in this order.
SUFFIXES = (".png", ".jpg", ".jpeg", ".tif")


# ---- paths and encodings --------------------------------------------------------------------

def scene_path(root: str | os.PathLike, split: str = "test", scene_id: int = 0) -> Path:
    """Folder of scene ``scene_id`` of ``split`` in dataset ``root``:
    ``<root>/<split>/<scene_id:06d>`` (the preview is ``preview.png`` inside it)."""
    if not isinstance(split, str) or not split or "/" in split or split.startswith("."):
        raise ValueError(f"split must be a plain folder name such as 'test', got {split!r}")
    if isinstance(scene_id, bool) or not isinstance(scene_id, (int, np.integer)) or scene_id < 0:
        raise ValueError(f"scene_id must be a non-negative integer, got {scene_id!r}")
    return Path(root) / split / f"{int(scene_id):06d}"


def to_uint16_mm(depth_m: np.ndarray, depth_scale: float = 1.0) -> np.ndarray:
    """Metres to uint16 in units of ``depth_scale`` millimetres, 0 = none.

    Raises
    ------
    ValueError
        When a depth does not fit in uint16 (never clamped silently).
    """
    depth_m = np.asarray(depth_m, dtype=np.float64)
    units, top = _units(np.ascontiguousarray(depth_m).reshape(-1), float(depth_scale))
    if not top <= np.iinfo(np.uint16).max:
        raise ValueError(f"depth {top * depth_scale / 1000:.3f} m overflows uint16 with "
                         f"depth_scale {depth_scale} mm (max {65535 * depth_scale / 1000:.3f} m)")
    return units.reshape(depth_m.shape)


@numba.njit(cache=True, nogil=True)
def _units(depth_m, depth_scale):
    """(N,) uint16 ``rint(depth_m * 1000 / depth_scale)`` where ``depth_m`` > 0, else 0
    (float64, ties to even), and the largest unit (the uint16 values are meaningful only
    when it fits)."""
    out = np.zeros(depth_m.shape, dtype=np.uint16)
    top = 0.0
    for p in range(depth_m.shape[0]):
        x = depth_m[p]
        if x > 0:
            u = np.rint(x * 1000.0 / depth_scale)
            if not u <= top:
                top = u
            if u <= 65535.0:
                out[p] = np.uint16(u)
    return out, top


def from_uint16_mm(raw: np.ndarray, depth_scale: float = 1.0) -> np.ndarray:
    """A BOP depth image's stored units (``depth_scale`` millimetres each) as (H, W) float32
    metres (computed in float64, 0 stays 0)."""
    return (np.asarray(raw).astype(np.float64) * depth_scale / 1000).astype(np.float32)


def png_bytes(image: np.ndarray, compress_level: int | None = None) -> bytes:
    """The PNG file of an image (uint8 colour or mask, uint16 depth) as bytes.

    Parameters
    ----------
    image : (H, W) or (H, W, 3) array
    compress_level : int, optional
        zlib level 0-9 (Pillow's); default Pillow's own. Level 1 encodes a 640x480 frame's
        colour and depth several times faster, in files about a tenth larger.
    """
    buffer = io.BytesIO()
    options = {} if compress_level is None else {"compress_level": int(compress_level)}
    iio.imwrite(buffer, image, extension=".png", **options)
    return buffer.getvalue()


def _find_image(folder: Path, im: int) -> Path:
    """``<folder>/<im:06d>`` with the first of :data:`SUFFIXES` that exists (a name that
    exists but is no regular file, a FIFO say, is refused by :func:`read_image`)."""
    for suffix in SUFFIXES:
        path = folder / f"{im:06d}{suffix}"
        if path.exists():
            return path
    raise FileNotFoundError(f"no image {im:06d} ({'/'.join(SUFFIXES)}) in {folder}")


def _pose(rotation, translation_mm) -> np.ndarray:
    """(4, 4) pose in metres of a BOP rotation (9 numbers) and translation (mm)."""
    out = np.eye(4)
    out[:3, :3] = np.asarray(rotation, dtype=float).reshape(3, 3)
    out[:3, 3] = np.asarray(translation_mm, dtype=float) / 1000
    return out


# ---- checking what is read: the scene JSON files --------------------------------------------

#: Largest deviation of R R^T from the identity accepted in a stored rotation (BOP files
#: give rotations to 6 or more decimals: deviations near 1e-6).
ROTATION_TOLERANCE = 1e-3


def _scene_json(path: Path, required: bool = True) -> dict[int, object]:
    """Image id -> entry of a scene JSON file (``scene_camera``, ``scene_gt``,
    ``scene_gt_info``), read from a regular file; {} when absent and not ``required``.

    Raises
    ------
    FileNotFoundError
        When a ``required`` file is absent.
    ValueError
        Naming the file: not valid JSON, not a mapping, or a key that is not an image id.
    """
    if not path.exists() and not required:
        return {}
    if not path.is_file():
        raise (ValueError(f"{path}: not a regular file") if path.exists()
               else FileNotFoundError(f"missing BOP file {path}"))
    data = read_json(path)
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping of image ids to entries, got a JSON "
                         f"{type(data).__name__}")
    out: dict[int, object] = {}
    for key, entry in data.items():
        if not (key.isascii() and key.isdigit()) or int(key) in out:
            raise ValueError(f"{path}: key {key!r} is not an image id (a non-negative integer, "
                             "once)")
        out[int(key)] = entry
    return out


def _mapping(entry, where: str, holds: str) -> dict:
    if not isinstance(entry, dict):
        raise ValueError(f"{where}: expected a mapping with {holds}, got a JSON "
                         f"{type(entry).__name__}: {entry!r:.60}")
    return entry


def _numbers(entry: dict, key: str, size: int, where: str) -> np.ndarray:
    """``entry[key]`` as ``size`` float64 numbers; ValueError naming ``where`` and ``key``
    when absent, not numbers, not finite or of another count."""
    value = entry.get(key)
    try:
        array = np.asarray(value)
    except ValueError:  # ragged lists
        array = np.zeros(0, object)
    if array.dtype.kind not in "iuf" or array.size != size or not np.all(np.isfinite(array)):
        raise ValueError(f"{where}: {key} must be {size} numbers (finite), got {value!r:.80}")
    return array.astype(np.float64).ravel()


def _rotation(entry: dict, key: str, where: str) -> np.ndarray:
    """(3, 3) rotation ``entry[key]`` (9 numbers, row by row); ValueError unless it is one
    (orthonormal within :data:`ROTATION_TOLERANCE`, determinant +1)."""
    R = _numbers(entry, key, 9, where).reshape(3, 3)
    if np.abs(R @ R.T - np.eye(3)).max() > ROTATION_TOLERANCE or np.linalg.det(R) < 0:
        raise ValueError(f"{where}: {key} must be a rotation matrix (orthonormal, determinant "
                         f"+1, row by row), got {R.ravel().tolist()!r:.80}")
    return R


def _camera(entry, path: Path, im: int, size: tuple[int, int]) -> tuple[
        Intrinsics, float, np.ndarray | None]:
    """One ``scene_camera.json`` entry checked: the intrinsics of the ``size`` = (W, H)
    image, ``depth_scale`` (mm per stored unit, default 1) and world_from_camera (None when
    ``cam_R_w2c``/``cam_t_w2c`` are absent: a test split's camera is the world)."""
    where = f"{path}: image {im}"
    entry = _mapping(entry, where, "cam_K")
    K = _numbers(entry, "cam_K", 9, where).reshape(3, 3)
    intrinsics = Intrinsics.from_K(K, *size, source=f"{where}: cam_K")
    scale = _numbers(entry, "depth_scale", 1, where)[0] if "depth_scale" in entry else 1.0
    if not scale > 0:
        raise ValueError(f"{where}: depth_scale must be a positive number (millimetres per "
                         f"depth unit), got {scale!r}")
    given = [key for key in ("cam_R_w2c", "cam_t_w2c") if key in entry]
    if len(given) == 1:
        raise ValueError(f"{where}: cam_R_w2c and cam_t_w2c come together, got only {given[0]}")
    w2c = _pose(_rotation(entry, "cam_R_w2c", where), _numbers(entry, "cam_t_w2c", 3, where)) \
        if given else None
    return intrinsics, float(scale), None if w2c is None else invert(w2c)


def _ground_truth(entries, path: Path, im: int) -> tuple[tuple[int, ...], np.ndarray]:
    """One image's ``scene_gt.json`` list checked: the obj_ids and the (N, 4, 4)
    camera_from_object poses in metres; an entry with neither ``cam_R_m2c`` nor
    ``cam_t_m2c`` (a dataset labelled with masks only) has a NaN pose."""
    where = f"{path}: image {im}"
    if not isinstance(entries, list):
        raise ValueError(f"{where}: expected a list of ground-truth entries, got a JSON "
                         f"{type(entries).__name__}")
    ids, poses = [], np.zeros((len(entries), 4, 4))
    for gt, entry in enumerate(entries):
        at = f"{where}, entry {gt}"
        entry = _mapping(entry, at, "obj_id, cam_R_m2c and cam_t_m2c")
        value = entry.get("obj_id")
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not value == int(value) or value < 0:
            raise ValueError(f"{at}: obj_id must be a non-negative integer, got {value!r:.40}")
        ids.append(int(value))
        if "cam_R_m2c" not in entry and "cam_t_m2c" not in entry:
            poses[gt] = np.nan
            continue
        poses[gt] = _pose(_rotation(entry, "cam_R_m2c", at), _numbers(entry, "cam_t_m2c", 3, at))
    return tuple(ids), poses


# ---- checking what is read: the images ------------------------------------------------------

def _colour(folder: Path, im: int) -> np.ndarray:
    """(H, W, 3) uint8 colour image ``im`` of ``folder`` (grey repeated to three channels)."""
    path = _find_image(folder, im)
    rgb = read_image(path, "colour image")
    if rgb.ndim == 2:
        rgb = np.repeat(rgb[..., None], 3, -1)
    if rgb.ndim != 3 or rgb.shape[2] < 3 or rgb.dtype != np.uint8:
        raise ValueError(f"{path}: a colour image must be 8-bit grey, RGB or RGBA, got "
                         f"{rgb.dtype} with shape {rgb.shape}")
    return rgb[..., :3]


def _depth_raw(folder: Path, im: int, shape: tuple[int, int] | None) -> np.ndarray:
    """(H, W) stored depth units of image ``im`` (a single-channel integer PNG of the colour
    image's size ``shape``; any size when ``shape`` is None: a scene without colour)."""
    path = _find_image(folder, im)
    raw = read_image(path, "depth image")
    if raw.ndim != 2 or raw.dtype.kind not in "ui":
        raise ValueError(f"{path}: a depth image must be one channel of integers (uint16), "
                         f"got {raw.dtype} with shape {raw.shape}")
    if shape is not None and raw.shape != shape:
        raise ValueError(f"{path}: depth is {raw.shape[1]} x {raw.shape[0]} pixels, the colour "
                         f"image is {shape[1]} x {shape[0]}")
    return raw


def _check_masks_complete(paths: list[Path], kind: str) -> bool:
    """Whether an image's ground-truth masks of ``kind`` exist: True when all do, False when
    none does; ValueError when only some do (scoring without the missing ones would silently
    drop objects)."""
    missing = [p for p in paths if not p.exists()]
    if missing and len(missing) < len(paths):
        raise ValueError(f"{missing[0]}: ground-truth mask missing ({len(missing)} of "
                         f"{len(paths)} {kind} masks of this image absent): the frame would "
                         "score without those objects; restore it or delete the image's masks")
    return not missing


def _gt_masks(scene_dir: Path, im: int, count: int, shape: tuple[int, int]) -> tuple[
        np.ndarray | None, np.ndarray | None]:
    """(count, H, W) bool ``mask`` and ``mask_visib`` of image ``im``, one per ground-truth
    entry; a kind whose files are all absent is None (real data often has visible masks
    only). ValueError when some masks of a kind are missing, when an entry has no mask of
    either kind, or when a mask is not binary or not of the image's ``shape``."""
    out = _optional_masks(scene_dir, im, count, shape)
    if out[0] is None and out[1] is None:
        raise ValueError(f"{scene_dir / PATHS['mask_visib'].format(im=im, gt=0)}: ground-truth "
                         f"mask missing (image {im} has {count} entries in scene_gt.json and "
                         "no mask/ or mask_visib/ file for any): every object would score as "
                         "missed; restore the masks, or remove the entries from scene_gt.json")
    return out[0], out[1]


def _optional_masks(scene_dir: Path, im: int, count: int, shape: tuple[int, int]) -> tuple[
        np.ndarray | None, np.ndarray | None]:
    """(count, H, W) bool ``mask`` and ``mask_visib`` of image ``im``, a kind whose files are
    all absent None (see :func:`_gt_masks`)."""
    out = []
    for kind in ("mask", "mask_visib"):
        paths = [scene_dir / PATHS[kind].format(im=im, gt=gt) for gt in range(count)]
        present = _check_masks_complete(paths, kind)
        out.append(np.stack([read_mask(p, shape) for p in paths]) if present and paths
                   else np.zeros((0, *shape), bool) if present else None)
    return out[0], out[1]


# ---- writing --------------------------------------------------------------------------------

def _bbox(mask: np.ndarray) -> list[int]:
    """BOP bbox [x, y, width, height] of a mask; [-1, -1, -1, -1] when empty."""
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        return [-1, -1, -1, -1]
    return [int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1),
            int(ys.max() - ys.min() + 1)]


def _gt_info(frame: Frame) -> list[dict]:
    valid = frame.depth_registered > 0
    out = []
    for full, visib in zip(frame.masks, frame.masks_visib, strict=True):
        n_all, n_visib = int(full.sum()), int(visib.sum())
        out.append({"bbox_obj": _bbox(full), "bbox_visib": _bbox(visib),
                    "px_count_all": n_all, "px_count_visib": n_visib,
                    "px_count_valid": int((full & valid).sum()),
                    "visib_fract": float(n_visib / n_all) if n_all else 0.0})
    return out


def _image_ids(image_ids: Sequence[int] | None, count: int) -> list[int]:
    """The image ids of ``count`` frames to write: 0, 1, ... or ``image_ids`` checked."""
    if image_ids is None:
        return list(range(count))
    ids = list(image_ids)
    if len(ids) != count or len(set(ids)) != count or not all(
            isinstance(i, (int, np.integer)) and not isinstance(i, bool) and i >= 0 for i in ids):
        raise ValueError(f"image_ids must be {count} distinct non-negative integers (one per "
                         f"frame), got {short_repr(ids)}")
    return [int(i) for i in ids]


def write_bop_scene(frames: list[Frame], root: str | os.PathLike, split: str = "test",
                    scene_id: int = 0, depth_scale: float = 1.0,
                    models: dict[int, dict] | None = None,
                    image_ids: Sequence[int] | None = None) -> Path:
    """Write ``frames`` as BOP scene ``scene_id`` of ``split`` under dataset ``root``.

    Parameters
    ----------
    frames : list of Frame
    root : path
        Dataset root.
    depth_scale : float
        Millimetres per stored depth unit (1.0: mm; 0.1: 100 micrometres).
    models : dict, optional
        ``models_info.json`` content (obj_id -> info in mm); merged into an existing file.
    image_ids : sequence of int, optional
        The image id of each frame, distinct non-negative integers (default 0, 1, ...): a
        scene that pairs with another one image by image keeps that scene's ids.

    Returns
    -------
    Path of the scene folder.

    Raises
    ------
    ValueError
        When a depth overflows uint16 at ``depth_scale`` (never clamped).
    """
    if not frames:
        raise ValueError("frames must hold at least one frame, got none")
    for im, frame in enumerate(frames):
        if frame.masks is None or frame.masks_visib is None:
            raise ValueError(f"frames[{im}] must carry both masks and masks_visib (a BOP scene "
                             "stores both), got None")
    ids = _image_ids(image_ids, len(frames))
    scene_dir = scene_path(root, split, scene_id)
    cams, gts, infos, metas = {}, {}, {}, {}
    for im, frame in zip(ids, frames, strict=True):
        depth = to_uint16_mm(frame.depth_registered, depth_scale)
        atomic_write_bytes(scene_dir / PATHS["rgb"].format(im=im), png_bytes(frame.rgb))
        atomic_write_bytes(scene_dir / PATHS["depth"].format(im=im), png_bytes(depth))
        for gt, (full, visib) in enumerate(zip(frame.masks, frame.masks_visib, strict=True)):
            for kind, mask in (("mask", full), ("mask_visib", visib)):
                atomic_write_bytes(scene_dir / PATHS[kind].format(im=im, gt=gt),
                                   png_bytes(mask.astype(np.uint8) * 255))
        w2c = invert(frame.world_from_camera)
        cams[str(im)] = {"cam_K": frame.rgb_intrinsics.K.ravel().tolist(),
                         "depth_scale": float(depth_scale),
                         "cam_R_w2c": w2c[:3, :3].ravel().tolist(),
                         "cam_t_w2c": (w2c[:3, 3] * 1000).tolist(),
                         "width": frame.rgb_intrinsics.width,
                         "height": frame.rgb_intrinsics.height}
        gts[str(im)] = [{"obj_id": int(oid), "cam_R_m2c": pose[:3, :3].ravel().tolist(),
                         "cam_t_m2c": (pose[:3, 3] * 1000).tolist()}
                        for oid, pose in zip(frame.obj_ids, frame.camera_from_object,
                                             strict=True)]
        infos[str(im)] = _gt_info(frame)
        metas[str(im)] = {**frame.metadata, "object_keys": list(frame.object_keys),
                          "depth_intrinsics": frame.depth_intrinsics,
                          "rgb_from_depth": frame.rgb_from_depth.tolist()}
    write_json(scene_dir / PATHS["scene_camera"], cams)
    write_json(scene_dir / PATHS["scene_gt"], gts)
    write_json(scene_dir / PATHS["scene_gt_info"], infos)
    write_json(scene_dir / PATHS["frames_meta"], metas)
    k = frames[0].rgb_intrinsics
    write_json(Path(root) / PATHS["camera"], {
        "cx": k.cx, "cy": k.cy, "fx": k.fx, "fy": k.fy, "width": k.width, "height": k.height,
        "depth_scale": float(depth_scale)})
    if models is not None:
        path = Path(root) / PATHS["models_info"]
        existing = read_json(path) if path.exists() else {}
        write_json(path, {**existing, **{str(k): v for k, v in models.items()}})
    return scene_dir


def models_info(objects) -> dict[int, dict]:
    """BOP ``models_info`` (mm) of render objects: diameter (largest vertex distance, from the
    convex hull) and the bounding box."""
    out = {}
    for obj in objects:
        if obj.obj_id in out:
            continue
        vertices = np.asarray(obj.mesh.vertices) * 1000
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        hull = np.asarray(obj.mesh.convex_hull.vertices) * 1000
        diff = hull[:, None, :] - hull[None, :, :]
        diameter = float(np.sqrt((diff**2).sum(-1)).max()) if len(hull) < 4000 else float(
            np.linalg.norm(hi - lo))
        out[int(obj.obj_id)] = {"diameter": diameter, "min_x": float(lo[0]),
                                "min_y": float(lo[1]), "min_z": float(lo[2]),
                                "size_x": float(hi[0] - lo[0]), "size_y": float(hi[1] - lo[1]),
                                "size_z": float(hi[2] - lo[2])}
    return out


# ---- reading what ycbgap wrote --------------------------------------------------------------

def _scene_files(scene_dir: Path) -> tuple[Path, dict, Path, dict]:
    """``scene_camera.json`` (required) and ``scene_gt.json`` (absent: no ground truth) of a
    scene folder: (camera path, cameras, ground-truth path, ground truth)."""
    camera_path, gt_path = scene_dir / PATHS["scene_camera"], scene_dir / PATHS["scene_gt"]
    return (camera_path, _scene_json(camera_path), gt_path,
            _scene_json(gt_path, required=False))


def _read_frame(scene_dir: Path, colour_dir: Path, im: int, cams: tuple[Path, dict],
                gts: tuple[Path, dict], keys: tuple[str, ...], metadata: dict) -> Frame:
    """Image ``im`` of a BOP scene as a Frame, every file it reads checked (see
    :func:`load_bop_scene`)."""
    rgb = _colour(colour_dir, im)
    h, w = rgb.shape[:2]
    raw = _depth_raw(scene_dir / "depth", im, (h, w))
    k, depth_scale, world_from_camera = _camera(cams[1][im], cams[0], im, (w, h))
    depth = from_uint16_mm(raw, depth_scale)
    obj_ids, poses = _ground_truth(gts[1].get(im, []), gts[0], im)
    masks, visib = _gt_masks(scene_dir, im, len(obj_ids), (h, w))
    return Frame(rgb=rgb, depth=depth, rgb_intrinsics=k, depth_intrinsics=k,
                 world_from_camera=np.eye(4) if world_from_camera is None else world_from_camera,
                 rgb_from_depth=np.eye(4), depth_registered=depth, obj_ids=obj_ids,
                 object_keys=keys if len(keys) == len(obj_ids) else (),
                 camera_from_object=poses, masks=masks, masks_visib=visib,
                 metadata={**metadata, "masks": masks is not None})


def _visibility(entries, path: Path, im: int, count: int) -> list[float] | None:
    """The ``visib_fract`` of image ``im``'s entries in ``scene_gt_info.json``, one per
    ground-truth object, each a number in [0, 1]; None when no entry gives one (the file may
    hold only boxes and pixel counts); ValueError naming the file otherwise."""
    where = f"{path}: image {im}"
    if not isinstance(entries, list) or len(entries) != count:
        raise ValueError(f"{where}: expected a list of {count} entries (one per scene_gt.json "
                         f"entry), got {short_repr(entries)}")
    infos = [_mapping(entry, f"{where}, entry {i}", "the object's info")
             for i, entry in enumerate(entries)]
    if not any("visib_fract" in info for info in infos):
        return None
    fractions = []
    for i, info in enumerate(infos):
        value = info.get("visib_fract")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= 1:
            raise ValueError(f"{where}, entry {i}: visib_fract must be a number in [0, 1], "
                             f"got {short_repr(value)}")
        fractions.append(float(value))
    return fractions


def _colour_dir(scene_dir: Path) -> Path:
    found = next((scene_dir / d for d in COLOUR_DIRS if (scene_dir / d).is_dir()), None)
    if found is None:
        raise FileNotFoundError(f"{scene_dir}: no colour folder (one of {COLOUR_DIRS})")
    return found


def read_bop_scene(scene_dir: str | os.PathLike) -> list[Frame]:
    """Load a BOP scene folder ycbgap wrote back as Frames (depth registered to the colour
    camera, so the depth camera is the colour camera; ``depth_ideal`` is None). Every file
    is checked as :func:`load_bop_scene` checks it; ValueError naming the file otherwise."""
    scene_dir = Path(scene_dir)
    files = _scene_files(scene_dir)
    cams, gts = files[:2], files[2:]
    metas = _scene_json(scene_dir / PATHS["frames_meta"], required=False)
    frames = []
    for im in sorted(cams[1]):
        meta = dict(_mapping(metas.get(im, {}), f"{scene_dir / PATHS['frames_meta']}: image "
                                                f"{im}", "the frame's metadata"))
        keys = tuple(meta.pop("object_keys", ()))
        meta.pop("depth_intrinsics", None)
        meta.pop("rgb_from_depth", None)
        frame = _read_frame(scene_dir, scene_dir / "rgb", im, cams, gts, keys, {})
        frames.append(replace(frame, metadata=meta))
    return frames


# ---- reading BOP datasets from elsewhere ----------------------------------------------------

def load_bop_scene(scene_dir: str | os.PathLike,
                   image_ids: Sequence[int] | None = None) -> Iterator[Frame]:
    """Frames of one BOP scene folder (``<split>/<scene_id:06d>``), image ids ascending.

    Parameters
    ----------
    scene_dir : path
    image_ids : sequence of int, optional
        Images to keep (default: every one in ``scene_camera.json``).

    Yields
    ------
    Frame
        Depth in metres registered to the colour camera; ground-truth poses in the camera
        frame (NaN for an entry without ``cam_R_m2c`` and ``cam_t_m2c``);
        ``world_from_camera`` from ``cam_R_w2c``/``cam_t_w2c`` or the identity. Class
        keys come from ``ycbgap_frames.json`` when ycbgap wrote the scene. ``masks`` is None
        when the scene has no ``mask/`` files (visible masks only); ``metadata["masks"]``
        says whether it has them.

    Raises
    ------
    ValueError
        One line naming the file (and the image and key): a scene JSON entry of the wrong
        form (:func:`_camera`, :func:`_ground_truth`), a camera matrix that is not a pinhole
        one inside the image (:meth:`sim.camera.Intrinsics.from_K`), an image that is not a
        regular file, not decodable or above :data:`render.image_file.MAX_IMAGE_PIXELS`, a
        mask that is not binary or not of the image's size, or a ground-truth entry without
        its mask file. An image without ground-truth entries (or a scene without
        ``scene_gt.json``) is a frame with empty ground truth.
    """
    scene_dir = Path(scene_dir)
    files = _scene_files(scene_dir)
    cams, gts = files[:2], files[2:]
    meta_path = scene_dir / PATHS["frames_meta"]
    metas = _scene_json(meta_path, required=False)
    info_path = scene_dir / PATHS["scene_gt_info"]
    infos = _scene_json(info_path, required=False)
    colour_dir = _colour_dir(scene_dir)
    keep = None if image_ids is None else {int(i) for i in image_ids}
    for im in sorted(cams[1]):
        if keep is not None and im not in keep:
            continue
        meta = _mapping(metas.get(im, {}), f"{meta_path}: image {im}", "the frame's metadata")
        frame = _read_frame(scene_dir, colour_dir, im, cams, gts,
                            tuple(meta.get("object_keys", ())),
                            {"source": "bop", "scene": scene_dir.name, "view": f"{im:06d}",
                             "image_id": im})
        visible = _visibility(infos[im], info_path, im, len(frame.obj_ids)) if im in infos else None
        if visible is not None:
            frame = replace(frame, metadata={**frame.metadata, "visib_fract": visible})
        yield frame


def load_bop(root: str | os.PathLike, split: str = "test",
             scene_ids: Sequence[int] | None = None) -> Iterator[Frame]:
    """Frames of every scene of ``<root>/<split>`` (scene ids ascending), see :func:`load_bop_scene`."""
    base = Path(root) / split
    if not base.is_dir():
        raise FileNotFoundError(f"no split folder {base}")
    keep = None if scene_ids is None else {int(s) for s in scene_ids}
    for scene_dir in sorted(p for p in base.iterdir() if p.is_dir() and p.name.isdigit()):
        if keep is None or int(scene_dir.name) in keep:
            log.info("BOP scene %s", scene_dir)
            yield from load_bop_scene(scene_dir)


# ---- one image as plain arrays (for recognition) --------------------------------------------

@dataclass
class BopFrame:
    """One image of a BOP scene as plain arrays.

    Attributes
    ----------
    rgb : (H, W, 3) uint8
    depth : (H, W) float32
        Metres, NaN where the sensor gave none.
    K : (3, 3) float
    gt_masks : list of (H, W) bool
        Visible masks (``mask_visib``), one per ground-truth instance; empty when the scene
        has no masks.
    obj_ids : list of int
        BOP object ids of ``gt_masks``.
    camera_pose : (4, 4) float or None
        world_from_camera, None when the scene gives no world pose.
    im_id : int
    """

    rgb: np.ndarray
    depth: np.ndarray
    K: np.ndarray
    gt_masks: list
    obj_ids: list
    camera_pose: np.ndarray | None
    im_id: int


def bop_image_ids(scene_dir: str | os.PathLike) -> list[int]:
    """The image ids listed in ``scene_camera.json``, sorted."""
    return sorted(_scene_json(Path(scene_dir) / PATHS["scene_camera"]))


def load_bop_frame(scene_dir: str | os.PathLike, im_id: int | None = None) -> BopFrame:
    """Load image ``im_id`` (default: the first) of a BOP scene folder.

    Colour from ``rgb/`` (grey images repeated to three channels), depth from ``depth/`` at
    the image's ``depth_scale``, the visible masks of ``scene_gt.json``'s instances (the
    full ``mask/`` ones when the scene has no ``mask_visib/``), and the world pose when
    ``cam_R_w2c`` and ``cam_t_w2c`` are given. Every file is checked as
    :func:`load_bop_scene` checks it.
    """
    scene = Path(scene_dir)
    camera_path, cams, gt_path, gts = _scene_files(scene)
    if im_id is None:
        if not cams:
            raise ValueError(f"{camera_path}: lists no image")
        im_id = min(cams)
    if int(im_id) not in cams:
        raise ValueError(f"image id {im_id} not in {camera_path}")
    frame = _read_frame(scene, scene / "rgb", int(im_id), (camera_path, cams), (gt_path, gts),
                        (), {})
    depth = frame.depth.copy()
    depth[depth <= 0] = np.nan
    masks = frame.masks_visib if frame.masks_visib is not None else frame.masks
    pose = frame.world_from_camera.copy() if "cam_R_w2c" in cams[int(im_id)] else None
    return BopFrame(frame.rgb.copy(), depth, frame.rgb_intrinsics.K, list(masks),
                    list(frame.obj_ids), pose, int(im_id))


# ---- one image as stored, for tools that carry a scene over ---------------------------------

@dataclass
class BopImage:
    """One image of a BOP scene as stored: colour and masks optional, the JSON entries kept.

    Attributes
    ----------
    im_id : int
    rgb : (H, W, 3) uint8 or None
        None when the scene has no colour folder.
    depth : (H, W) float32
        Metres, 0 = no data.
    intrinsics : Intrinsics
    depth_scale : float
        Millimetres per stored depth unit, as ``scene_camera.json`` gives it (default 1).
    camera : dict
        The image's ``scene_camera.json`` entry as stored.
    gt : list of dict
        Its ``scene_gt.json`` entries as stored (checked; empty without the file).
    masks, masks_visib : (N, H, W) bool or None
        One per ``gt`` entry; None when the scene has no files of that kind.
    files : list of Path
        Every image file read (colour, depth, masks).
    """

    im_id: int
    rgb: np.ndarray | None
    depth: np.ndarray
    intrinsics: Intrinsics
    depth_scale: float
    camera: dict
    gt: list
    masks: np.ndarray | None
    masks_visib: np.ndarray | None
    files: list


class BopSceneFiles:
    """One BOP scene folder: its ``scene_camera.json`` and ``scene_gt.json`` parsed once,
    its images read one at a time (:meth:`read`), every file checked as
    :func:`load_bop_scene` checks it. Unlike a :class:`render.frame.Frame`, an image may
    lack colour (no ``rgb/`` or ``gray/`` folder) and its ground truth may lack masks
    (BlenderProc's ``train_pbr`` sets without ``mask/`` and ``mask_visib/``).

    Parameters
    ----------
    scene_dir : path
        ``<split>/<scene_id:06d>``.
    """

    def __init__(self, scene_dir: str | os.PathLike) -> None:
        self.scene_dir = Path(scene_dir)
        self.camera_path, self.cameras, self.gt_path, self.gts = _scene_files(self.scene_dir)
        self.colour_dir = next((self.scene_dir / d for d in COLOUR_DIRS
                                if (self.scene_dir / d).is_dir()), None)

    @property
    def image_ids(self) -> list[int]:
        """The image ids ``scene_camera.json`` lists, ascending."""
        return sorted(self.cameras)

    def read(self, im: int) -> BopImage:
        """Image ``im``: colour (when the scene has it), depth of the colour image's size,
        the camera entry and the ground truth with the masks present.

        Raises
        ------
        ValueError, FileNotFoundError
            One line naming the file: an image id ``scene_camera.json`` does not list, a
            missing or unreadable image, a depth image of another size than the colour
            image, a camera or ground-truth entry of the wrong form, masks only partly
            present or of the wrong size.
        """
        if im not in self.cameras:
            raise ValueError(f"{self.camera_path}: lists no image {im}")
        files = []
        rgb = None
        if self.colour_dir is not None:
            files.append(_find_image(self.colour_dir, im))
            rgb = _colour(self.colour_dir, im)
        files.append(_find_image(self.scene_dir / "depth", im))
        raw = _depth_raw(self.scene_dir / "depth", im, None if rgb is None else rgb.shape[:2])
        h, w = raw.shape
        k, depth_scale, _ = _camera(self.cameras[im], self.camera_path, im, (w, h))
        entries = self.gts.get(im, [])
        _ground_truth(entries, self.gt_path, im)
        masks, visib = _optional_masks(self.scene_dir, im, len(entries), (h, w))
        for kind, present in (("mask", masks), ("mask_visib", visib)):
            if present is not None:
                files += [self.scene_dir / PATHS[kind].format(im=im, gt=gt)
                          for gt in range(len(entries))]
        return BopImage(im, rgb, from_uint16_mm(raw, depth_scale), k, depth_scale,
                        dict(self.cameras[im]), list(entries), masks, visib, files)
