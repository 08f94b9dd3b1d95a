"""Plain RGB-D folders: colour images, 16-bit depth PNGs and an intrinsics JSON.

Layouts read:

- Open3D style: ``color/`` (or ``rgb/``, ``image/``) and ``depth/`` folders whose files pair by
  name (``000000.jpg`` with ``000000.png``) or, failing that, by sorted order; intrinsics in
  ``intrinsic.json`` / ``camera_intrinsic.json`` / ``intrinsics.json``, either Open3D's
  ``PinholeCameraIntrinsic`` form (``width``, ``height``, ``intrinsic_matrix``: 9 numbers in
  column-major order) or plain ``fx``, ``fy``, ``cx``, ``cy``, ``width``, ``height``; an
  optional ``depth_scale`` key (depth units per metre).
- TUM RGB-D style: ``rgb.txt`` and ``depth.txt`` lists (``timestamp path`` lines, ``#``
  comments), colour and depth paired by the nearest timestamp within 0.02 s (the TUM
  benchmark's ``associate.py`` default); depth scale 5000 units per metre (TUM's convention).

Depth is taken as already registered to the colour camera (both datasets are), so the depth
camera is the colour camera.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from render.depth_units import check_depth_range, depth_scale_value
from render.frame import Frame
from render.image_file import read_image, require_regular_file
from sim.camera import Intrinsics

COLOUR_DIRS = ("color", "rgb", "image", "colour")
INTRINSICS_FILES = ("intrinsic.json", "camera_intrinsic.json", "intrinsics.json")
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")
#: Depth units per metre: TUM RGB-D stores 5000 per metre; Open3D's default is 1000 (mm).
TUM_DEPTH_SCALE = 5000.0
OPEN3D_DEPTH_SCALE = 1000.0
#: TUM's associate.py pairs stamps at most 0.02 s apart by default.
TUM_MAX_DIFFERENCE_S = 0.02


def read_intrinsics_json(path: str | os.PathLike) -> tuple[Intrinsics, float | None]:
    """Intrinsics and the optional ``depth_scale`` (units per metre) of an intrinsics JSON.

    Raises
    ------
    ValueError
        Naming the file: not a JSON object, keys missing, or a ``depth_scale`` that is not a
        finite positive number (zero is refused, never read as "the default").
    """
    path = Path(path)
    data = json.loads(path.read_text(encoding="utf-8"))
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a JSON object, got {type(data).__name__}")
    try:
        width, height = int(data["width"]), int(data["height"])
        if "intrinsic_matrix" in data:
            m = np.asarray(data["intrinsic_matrix"], dtype=float)
            if m.size != 9:
                raise ValueError(f"{path}: intrinsic_matrix must hold 9 numbers, got {m.size}")
            k = m.reshape(3, 3).T  # Open3D writes the matrix column-major
        else:
            k = np.array([[data["fx"], 0, data["cx"]], [0, data["fy"], data["cy"]], [0, 0, 1]],
                         dtype=float)
    except KeyError as exc:
        raise ValueError(f"{path}: missing key {exc.args[0]!r}; expected width, height and "
                         "intrinsic_matrix (Open3D) or fx, fy, cx, cy") from None
    scale = data.get("depth_scale")
    if scale is not None:
        scale = depth_scale_value(scale, f"{path}: depth_scale (depth units per metre)")
    key = "intrinsic_matrix" if "intrinsic_matrix" in data else "fx, fy, cx, cy"
    return Intrinsics.from_K(k, width, height, source=f"{path}: {key}"), scale


@dataclass(frozen=True)
class _Pair:
    """One colour/depth pair of a folder, not yet read; ``listed`` says where a TUM list
    names the images (empty for Open3D folders)."""

    name: str
    colour: Path
    depth: Path
    listed: tuple[str, str] = ("", "")


def _by_stem(folder: Path) -> dict[str, Path]:
    """Image files of ``folder`` by stem; an image name that is not a regular file (a FIFO, a
    folder, a device) is an error, never opened."""
    images = [p for p in sorted(folder.iterdir()) if p.suffix.lower() in IMAGE_SUFFIXES]
    return {p.stem: require_regular_file(p) for p in images}


def _pairs_open3d(root: Path) -> list[_Pair]:
    colour_dir = next((root / d for d in COLOUR_DIRS if (root / d).is_dir()), None)
    if colour_dir is None or not (root / "depth").is_dir():
        raise FileNotFoundError(f"{root}: expected a depth/ folder and one of {COLOUR_DIRS}, "
                                "or TUM's rgb.txt and depth.txt")
    colours, depths = _by_stem(colour_dir), _by_stem(root / "depth")
    common = sorted(set(colours) & set(depths))
    if common:
        return [_Pair(s, colours[s], depths[s]) for s in common]
    if len(colours) != len(depths):
        raise ValueError(f"{root}: {len(colours)} colour and {len(depths)} depth images share no "
                         "names and differ in number, so they cannot be paired")
    return [_Pair(c, colours[c], depths[d])
            for c, d in zip(sorted(colours), sorted(depths), strict=True)]


def _read_list(path: Path) -> list[tuple[float, str, str]]:
    """(timestamp, relative path, ``"<file>:<line>"``) of each entry of a TUM list.

    Raises
    ------
    ValueError
        ``<file>:<line>``: a line that is not ``timestamp path`` with a finite timestamp.
    """
    out = []
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        parts = line.split()
        if not parts or parts[0].startswith("#"):
            continue
        try:
            stamp = float(parts[0])
        except ValueError:
            stamp = math.nan
        if len(parts) < 2 or not math.isfinite(stamp):
            raise ValueError(f"{path}:{number}: expected 'timestamp path' (a number, a space, "
                             f"an image path), got {line.strip()!r:.60}")
        out.append((stamp, parts[1], f"{path.name}:{number}"))
    return out


def _pairs_tum(root: Path, max_difference: float) -> list[_Pair]:
    rgb, depth = _read_list(root / "rgb.txt"), _read_list(root / "depth.txt")
    if not rgb or not depth:
        raise ValueError(f"{root}: rgb.txt or depth.txt lists no images")
    stamps = np.array([t for t, _, _ in depth])
    out, used = [], set()
    for t, rel, where in rgb:
        j = int(np.argmin(np.abs(stamps - t)))
        if abs(stamps[j] - t) <= max_difference and j not in used:
            used.add(j)
            out.append(_Pair(f"{t:.6f}", root / rel, root / depth[j][1], (where, depth[j][2])))
    return out


def _pairs(root: Path, max_difference_s: float) -> list[_Pair]:
    tum = (root / "rgb.txt").is_file() and (root / "depth.txt").is_file()
    return _pairs_tum(root, max_difference_s) if tum else _pairs_open3d(root)


def rgbd_folder_names(root: str | os.PathLike,
                      max_difference_s: float = TUM_MAX_DIFFERENCE_S) -> list[str]:
    """Names of the frames of an RGB-D folder in reading order (the ``view`` of each Frame
    :func:`load_rgbd_folder` yields), from the listing alone: no image is opened."""
    return [p.name for p in _pairs(Path(root), max_difference_s)]


def rgbd_folder_size(root: str | os.PathLike,
                     max_difference_s: float = TUM_MAX_DIFFERENCE_S) -> tuple[int, int]:
    """(width, height) of the first depth image of an RGB-D folder, for intrinsics given
    without a size (:func:`load_rgbd_folder` checks every image against them).

    Raises
    ------
    ValueError
        Naming the folder or file, as :func:`load_rgbd_folder` does.
    """
    pairs = _pairs(Path(root), max_difference_s)
    if not pairs:
        raise ValueError(f"{root}: no colour/depth pairs")
    height, width = _image(pairs[0].depth, pairs[0].listed[1]).shape[:2]
    return width, height


def _image(path: Path, listed: str) -> np.ndarray:
    """One image of a pair; a TUM list's file and line are named with the error."""
    try:
        return read_image(path)
    except (FileNotFoundError, ValueError) as exc:
        if not listed:
            raise
        raise ValueError(f"{exc} (listed at {listed})") from None


def load_rgbd_folder(root: str | os.PathLike, depth_scale: float | None = None,
                     intrinsics: Intrinsics | None = None,
                     max_difference_s: float = TUM_MAX_DIFFERENCE_S,
                     names: Sequence[str] | None = None) -> Iterator[Frame]:
    """Frames of a plain RGB-D folder (Open3D or TUM layout, see the module docstring).

    Parameters
    ----------
    root : path
    depth_scale : float, optional
        Depth units per metre (depth_m = value / depth_scale), finite and positive. Default:
        the intrinsics JSON's ``depth_scale``, else 5000 for TUM lists and 1000 otherwise.
    intrinsics : Intrinsics, optional
        Overrides the JSON (TUM folders carry none: pass the camera's).
    names : sequence of str, optional
        Frames to read (names from :func:`rgbd_folder_names`), in the folder's order; the
        others are never opened. Default: every frame.

    Yields
    ------
    Frame
        Depth registered to the colour camera (one camera), metres; no ground truth.

    Raises
    ------
    ValueError
        One line naming the file: a depth scale that is not a finite positive number, a list
        line that is not ``timestamp path``, an image name that is not a regular file, an
        unreadable image, a size the intrinsics do not give, or depth whose median lies
        outside the distances an RGB-D sensor measures
        (:data:`render.depth_units.PLAUSIBLE_MEDIAN_DEPTH_M`: the depth scale is wrong).
    """
    folder = RgbdFolder(root, depth_scale, intrinsics, max_difference_s)
    pairs = folder.pairs
    if names is not None:
        wanted = set(names)
        unknown = sorted(wanted - {p.name for p in pairs})
        if unknown:
            raise ValueError(f"{folder.root}: no frame named {unknown[0]!r}")
        pairs = [p for p in pairs if p.name in wanted]
    for pair in pairs:
        yield folder.read_pair(pair)


class RgbdFolder:
    """An RGB-D folder listed once (its pairs, intrinsics and depth scale), its frames read
    one at a time by name (:meth:`read`): what :func:`load_rgbd_folder` does, for a reader
    that takes frames in any order without listing the folder again for each.

    Parameters
    ----------
    root, depth_scale, intrinsics, max_difference_s
        As :func:`load_rgbd_folder` takes them (and checked as it checks them).
    """

    def __init__(self, root: str | os.PathLike, depth_scale: float | None = None,
                 intrinsics: Intrinsics | None = None,
                 max_difference_s: float = TUM_MAX_DIFFERENCE_S) -> None:
        root = Path(root)
        tum = (root / "rgb.txt").is_file() and (root / "depth.txt").is_file()
        json_path = next((root / f for f in INTRINSICS_FILES if (root / f).is_file()), None)
        json_scale = None
        if intrinsics is None:
            if json_path is None:
                raise FileNotFoundError(f"{root}: no intrinsics JSON (one of {INTRINSICS_FILES}); "
                                        "pass intrinsics=")
            intrinsics, json_scale = read_intrinsics_json(json_path)
        elif json_path is not None:
            json_scale = read_intrinsics_json(json_path)[1]
        if depth_scale is not None:
            scale = depth_scale_value(depth_scale, "depth_scale (depth units per metre)")
            source = "the depth scale given"
        elif json_scale is not None:
            scale, source = json_scale, f"depth_scale of {json_path.name}"
        else:
            scale = TUM_DEPTH_SCALE if tum else OPEN3D_DEPTH_SCALE
            source = "TUM's convention" if tum else "the default, millimetres"
        self.root, self.tum, self.intrinsics = root, tum, intrinsics
        self.scale, self.source = scale, source
        self.pairs = _pairs(root, max_difference_s)
        self._by_name = {p.name: p for p in self.pairs}

    @property
    def names(self) -> list[str]:
        """The frames' names in reading order (:func:`rgbd_folder_names`)."""
        return [p.name for p in self.pairs]

    def read(self, name: str) -> Frame:
        """The frame called ``name``; ValueError naming the folder when it has none."""
        if name not in self._by_name:
            raise ValueError(f"{self.root}: no frame named {name!r}")
        return self.read_pair(self._by_name[name])

    def read_pair(self, pair: _Pair) -> Frame:
        return _read_pair(pair, self.intrinsics, self.scale, self.source, self.tum)


def _read_pair(pair: _Pair, intrinsics: Intrinsics, scale: float, source: str, tum: bool) -> Frame:
    rgb = _image(pair.colour, pair.listed[0])
    rgb = np.repeat(rgb[..., None], 3, -1) if rgb.ndim == 2 else rgb[..., :3]
    raw = _image(pair.depth, pair.listed[1])
    if raw.dtype != np.uint16:
        raise ValueError(f"{pair.depth}: depth must be a 16-bit PNG, got dtype {raw.dtype}")
    size = (intrinsics.height, intrinsics.width)
    for path, what, image in ((pair.colour, "colour", rgb), (pair.depth, "depth", raw)):
        if image.shape[:2] != size:
            raise ValueError(f"{path}: {what} image is {image.shape[:2]}, the intrinsics say {size}")
    depth = (raw.astype(np.float64) / scale).astype(np.float32)
    check_depth_range(depth, str(pair.depth), f"read at {scale:g} units per metre, {source}")
    return Frame(rgb=rgb.astype(np.uint8), depth=depth, rgb_intrinsics=intrinsics,
                 depth_intrinsics=intrinsics, world_from_camera=np.eye(4),
                 rgb_from_depth=np.eye(4), depth_registered=depth,
                 metadata={"source": "tum" if tum else "rgbd_folder", "view": pair.name,
                           "depth_scale_per_m": float(scale)})
