"""The RGB-D datasets ``ycbgap sensorise`` reads, listed without opening an image and read
one frame at a time.

Layouts (:func:`open_input` tells them apart):

- **BOP**: a scene folder (``scene_camera.json``), a split folder (scene folders with digit
  names) or a dataset root (split folders; ``models/`` is skipped), BlenderProc's
  ``train_pbr`` layout included: colour in ``rgb/`` (or ``gray/``) as JPEG or PNG, optional
  (a scene without it is sensorised as depth alone); ``depth/<im:06d>.png`` uint16 in units
  of the image's ``depth_scale`` millimetres (``scene_camera.json``; BlenderProc writes 0.1);
  ``cam_K`` per image; ``scene_gt.json``, ``mask/`` and ``mask_visib/`` optional and carried
  over. Read by :class:`render.bop.BopSceneFiles`.
- **TUM RGB-D / Open3D folders**: read by :class:`render.loaders.RgbdFolder` (TUM's
  5000 depth units per metre, Open3D's intrinsics JSON); a TUM folder without an intrinsics
  file takes its camera from ``--intrinsics fx,fy,cx,cy`` or from its name
  (``rgbd_dataset_freiburg1_*``: fr1, :func:`benchmarks.realism.frames.known_intrinsics`).
- **NumPy**: ``.npz`` files (a folder of them, or one), one frame each, with the keys
  ``depth`` ((H, W) float, metres, 0 or NaN = none), ``K`` ((3, 3) pinhole matrix) and,
  optionally, ``rgb`` ((H, W, 3) uint8); or ``.npy`` triples ``<name>_depth.npy``,
  ``<name>_K.npy`` (or one ``K.npy`` for the folder) and optionally ``<name>_rgb.npy``.

Every frame has an identity (:attr:`FrameRef.key`: the BOP ``<split>/<scene>/<image>``, the
TUM time stamp, the file's name) that seeds it, and a place in the output BOP set (split,
scene id, image id: the BOP ones kept; the others' frames are images ``0, 1, ...`` of scene
0 of split :data:`FLAT_SPLIT`, in listing order).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from benchmarks.realism.frames import known_intrinsics
from render.bop import BopSceneFiles
from render.image_file import require_regular_file
from render.loaders import RgbdFolder, rgbd_folder_size
from render.loaders.rgbd_folder import COLOUR_DIRS as RGBD_COLOUR_DIRS
from render.loaders.rgbd_folder import INTRINSICS_FILES
from sim.camera import Intrinsics

#: The output split of inputs that have none (TUM, Open3D and NumPy frames).
FLAT_SPLIT = "train"
#: Kinds of input :func:`open_input` reads.
KINDS = ("bop", "rgbd_folder", "npz", "npy")


@dataclass(frozen=True)
class FrameRef:
    """One input frame, not yet read: what identifies it and where its output goes (plain
    data: it travels to the workers).

    Attributes
    ----------
    key : str
        The frame's identity in its dataset (seeds the frame).
    split : str
    scene_id, im_id : int
        Its output scene and image ids.
    location : tuple of str
        Where the reader finds it (the scene folder, a file, a frame name).
    """

    key: str
    split: str
    scene_id: int
    im_id: int
    location: tuple

    @property
    def out_key(self) -> str:
        """``<split>/<scene_id:06d>/<im_id:06d>``: the frame's name in the output."""
        return f"{self.split}/{self.scene_id:06d}/{self.im_id:06d}"


@dataclass
class InputFrame:
    """One frame as read.

    Attributes
    ----------
    rgb : (H, W, 3) uint8 or None
    depth : (H, W) float32
        Metres, 0 = no data.
    K : (3, 3) float64
    camera : dict
        What of the input's camera entry travels to the output (``cam_R_w2c``,
        ``cam_t_w2c``).
    gt : list of dict or None
        BOP ``scene_gt.json`` entries; None when the input has no ground truth file.
    masks, masks_visib : (N, H, W) bool or None
    where : str
        The depth file, for messages.
    units : str
        What set the depth units, for messages.
    """

    rgb: np.ndarray | None
    depth: np.ndarray
    K: np.ndarray
    where: str
    units: str
    camera: dict = field(default_factory=dict)
    gt: list | None = None
    masks: np.ndarray | None = None
    masks_visib: np.ndarray | None = None


class BopInput:
    """A BOP scene, split or dataset root (see the module docstring)."""

    kind = "bop"

    def __init__(self, root: Path, scenes: list[tuple[str, Path]]) -> None:
        self.root = root
        self.scenes = scenes
        self._open: tuple[str, BopSceneFiles] | None = None
        for _, scene in scenes:
            if not (scene / "depth").is_dir():
                raise ValueError(f"{scene}: no depth/ folder: ycbgap sensorise needs a depth "
                                 "image per frame (BOP: depth/<im:06d>.png, in units of the "
                                 "image's depth_scale in scene_camera.json)")

    def _scene(self, scene: str) -> BopSceneFiles:
        if self._open is None or self._open[0] != scene:
            self._open = (scene, BopSceneFiles(scene))  # one scene's JSON parsed at a time
        return self._open[1]

    def refs(self) -> Iterator[FrameRef]:
        for split, scene in self.scenes:
            scene_id = int(scene.name) if scene.name.isdigit() else 0
            for im in self._scene(str(scene)).image_ids:
                yield FrameRef(f"{split}/{scene_id:06d}/{im:06d}", split, scene_id, im,
                               (str(scene),))

    def firsts(self) -> Iterator[FrameRef]:
        """The first frame of each scene (the ones checked before any work)."""
        seen = set()
        for ref in self.refs():
            if ref.location not in seen:
                seen.add(ref.location)
                yield ref

    def read(self, ref: FrameRef) -> InputFrame:
        scenes = self._scene(ref.location[0])
        image = scenes.read(ref.im_id)
        camera = {k: image.camera[k] for k in ("cam_R_w2c", "cam_t_w2c") if k in image.camera}
        gt = image.gt if scenes.gt_path.exists() else None
        depth_file = image.files[0 if image.rgb is None else 1]
        return InputFrame(image.rgb, image.depth, image.intrinsics.K, str(depth_file),
                          f"read at depth_scale {image.depth_scale:g} mm per unit from "
                          f"{scenes.camera_path}, image {ref.im_id}: check depth_scale",
                          camera, gt, image.masks, image.masks_visib)


class RgbdFolderInput:
    """A TUM RGB-D or Open3D folder (:func:`render.loaders.load_rgbd_folder`)."""

    kind = "rgbd_folder"

    def __init__(self, root: Path, intrinsics: tuple | None) -> None:
        self.root = root
        k = None
        if intrinsics is not None:
            k = Intrinsics(*rgbd_folder_size(root), *intrinsics)
        elif not any((root / f).is_file() for f in INTRINSICS_FILES):
            known = known_intrinsics(root)
            if known is None:
                raise ValueError(f"{root}: no intrinsics file (one of {INTRINSICS_FILES}) and no "
                                 "TUM sequence name: pass --intrinsics fx,fy,cx,cy")
            k = known[0]
        self.folder = RgbdFolder(root, intrinsics=k)  # listed once
        if not self.folder.pairs:
            raise ValueError(f"{root}: no colour/depth pairs")

    def refs(self) -> Iterator[FrameRef]:
        for im, name in enumerate(self.folder.names):
            yield FrameRef(name, FLAT_SPLIT, 0, im, (name,))

    def firsts(self) -> Iterator[FrameRef]:
        yield next(self.refs())

    def read(self, ref: FrameRef) -> InputFrame:
        frame = self.folder.read(ref.location[0])
        return InputFrame(np.asarray(frame.rgb), np.asarray(frame.depth, np.float32),
                          frame.rgb_intrinsics.K, f"{self.root}: frame {ref.key}",
                          f"read at {self.folder.scale:g} depth units per metre, "
                          f"{self.folder.source}")


class NumpyInput:
    """``.npz`` files or ``.npy`` triples (see the module docstring)."""

    def __init__(self, root: Path, kind: str, files: list[Path]) -> None:
        self.root, self.kind, self.files = root, kind, files
        if not files:
            raise ValueError(f"{root}: no .npz file and no <name>_depth.npy file")

    def refs(self) -> Iterator[FrameRef]:
        for im, path in enumerate(self.files):
            name = path.stem if self.kind == "npz" else path.name[:-len("_depth.npy")]
            yield FrameRef(name, FLAT_SPLIT, 0, im, (str(path),))

    def firsts(self) -> Iterator[FrameRef]:
        yield next(self.refs())

    def read(self, ref: FrameRef) -> InputFrame:
        path = Path(ref.location[0])
        if self.kind == "npz":
            arrays = _npz(path)
        else:
            arrays = _npy(path, ref.key)
        depth = _depth_array(arrays["depth"], f"{path}: depth")
        h, w = depth.shape
        k = Intrinsics.from_K(_k_array(arrays["K"], f"{path}: K"), w, h, source=f"{path}: K").K
        rgb = arrays.get("rgb")
        if rgb is not None:
            rgb = np.asarray(rgb)
            if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
                raise ValueError(f"{path}: rgb must be (H, W, 3) uint8, got {rgb.dtype} with "
                                 f"shape {rgb.shape}")
            if rgb.shape[:2] != depth.shape:
                raise ValueError(f"{path}: rgb is {rgb.shape[1]} x {rgb.shape[0]} pixels, depth "
                                 f"is {w} x {h}: colour and depth must share one grid")
        return InputFrame(rgb, depth, k, str(path), "read as metres")


def _npz(path: Path) -> dict:
    require_regular_file(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files if key in ("rgb", "depth", "K")}
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not a readable .npz file ({exc})") from None
    missing = [key for key in ("depth", "K") if key not in arrays]
    if missing:
        raise ValueError(f"{path}: missing key(s) {missing}; expected depth (H, W) metres, "
                         "K (3, 3) and optionally rgb (H, W, 3) uint8")
    return arrays


def _npy(depth_path: Path, name: str) -> dict:
    folder = depth_path.parent
    k_path = next((p for p in (folder / f"{name}_K.npy", folder / "K.npy") if p.is_file()), None)
    if k_path is None:
        raise ValueError(f"{depth_path}: no {name}_K.npy and no K.npy beside it (the (3, 3) "
                         "camera matrix)")
    arrays = {"depth": _load_npy(depth_path), "K": _load_npy(k_path)}
    rgb_path = folder / f"{name}_rgb.npy"
    if rgb_path.is_file():
        arrays["rgb"] = _load_npy(rgb_path)
    return arrays


def _load_npy(path: Path) -> np.ndarray:
    require_regular_file(path)
    try:
        return np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not a readable .npy file ({exc})") from None


def _depth_array(value, where: str) -> np.ndarray:
    depth = np.asarray(value)
    if depth.ndim != 2 or depth.dtype.kind != "f":
        raise ValueError(f"{where} must be (H, W) floats in metres, got {depth.dtype} with "
                         f"shape {depth.shape}")
    depth = np.where(np.isfinite(depth) & (depth > 0), depth, 0.0)
    return depth.astype(np.float32)


def _k_array(value, where: str) -> np.ndarray:
    k = np.asarray(value)
    if k.shape != (3, 3) or k.dtype.kind not in "iuf":
        raise ValueError(f"{where} must be a (3, 3) camera matrix, got {k.dtype} with shape "
                         f"{k.shape}")
    return k.astype(np.float64)


# ---- telling the layouts apart --------------------------------------------------------------

def _scene_folders(folder: Path) -> list[Path]:
    return [p for p in sorted(folder.iterdir())
            if p.is_dir() and p.name.isdigit() and (p / "scene_camera.json").is_file()]


def _bop_scenes(root: Path) -> list[tuple[str, Path]] | None:
    """(split, scene folder) of each scene a BOP scene, split or root holds; None when
    ``root`` is none of them."""
    if (root / "scene_camera.json").is_file():
        return [(root.parent.name or FLAT_SPLIT, root)]
    scenes = _scene_folders(root)
    if scenes:
        return [(root.name, s) for s in scenes]
    found = [(split.name, s) for split in sorted(root.iterdir())
             if split.is_dir() and split.name != "models" for s in _scene_folders(split)]
    return found or None


def _npy_files(root: Path) -> list[Path]:
    return sorted(p for p in root.glob("*_depth.npy") if p.is_file())


def open_input(path: str | os.PathLike, intrinsics: tuple | None = None):
    """The dataset at ``path`` (see the module docstring), listed, no image opened.

    Parameters
    ----------
    path : path
        A BOP scene, split or root; a TUM or Open3D folder; a folder of ``.npz`` files or
        ``.npy`` triples; one ``.npz`` file.
    intrinsics : (fx, fy, cx, cy), optional
        For a TUM folder without an intrinsics file (``--intrinsics``).

    Returns
    -------
    BopInput, RgbdFolderInput or NumpyInput
        With ``kind``, ``refs()`` (every frame), ``firsts()`` (the frames checked before
        any work) and ``read(ref)``.

    Raises
    ------
    ValueError
        One line naming ``path``: nothing there, a layout none of these, a BOP scene without
        a ``depth/`` folder, a folder without pairs.
    """
    root = Path(path)
    if not root.exists():
        raise ValueError(f"--in {root}: no such file or folder")
    if root.is_file():
        if root.suffix == ".npz":
            return NumpyInput(root.parent, "npz", [root])
        raise ValueError(f"--in {root}: a file must be an .npz (depth, K, optionally rgb); "
                         "otherwise give a dataset folder")
    scenes = _bop_scenes(root)
    if scenes is not None:
        return BopInput(root, scenes)
    npz = sorted(p for p in root.glob("*.npz") if p.is_file())
    if npz:
        return NumpyInput(root, "npz", npz)
    if _npy_files(root):
        return NumpyInput(root, "npy", _npy_files(root))
    tum = (root / "rgb.txt").is_file() and (root / "depth.txt").is_file()
    if tum or any((root / d).is_dir() for d in RGBD_COLOUR_DIRS) or (root / "depth").is_dir():
        return RgbdFolderInput(root, intrinsics)
    raise ValueError(f"--in {root}: not a dataset ycbgap sensorise reads (a BOP scene, split or "
                     "root with scene_camera.json; a TUM or Open3D folder with depth/; .npz "
                     "files; <name>_depth.npy files)")

