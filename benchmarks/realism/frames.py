"""Frames for the realism scorecard: real ones through the project's loaders, and simulated
ones of matching geometry (a room view and table scenes through a sensor).

A :class:`MeasuredFrame` is what the signatures need: colour, depth in metres, the depth
image's pinhole intrinsics and the form of the depth (``"registered"`` to the colour camera,
as TUM, BOP and SUN RGB-D store it, or ``"depth camera"``, the IR camera's own image as in
NYU raw and YCB berkeley_rgbd).
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import math
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from render.bop import bop_image_ids
from render.cameras import default_cameras
from render.depth_units import ImplausibleDepthError, check_depth_range
from render.image_file import read_image
from render.lighting import get_lighting
from render.loaders import berkeley_frame, load_bop_scene, load_rgbd_folder, rgbd_folder_names, rgbd_folder_size
from render.loaders.berkeley import views as berkeley_views
from render.renderer import SceneRenderer
from render.scene import scene_from_settled
from render.sensor_profile import profile_sensor
from render.sensors import SensorConfig, get_sensor
from render.views import DEFAULT_LIGHTING, IdealView, render_ideal, sensor_frame
from sim import Catalogue, compose_scene, drop_scene, scene_seed
from sim.camera import Intrinsics
from sim.rigs import TripodRig
from sim.scene import BACKGROUNDS
from sim.transforms import look_at

log = logging.getLogger(__name__)

#: TUM RGB-D colour intrinsics per sequence family (Sturm et al. 2012, the benchmark's
#: "File Formats" page; ROS default for the fr1/fr2/fr3 Kinects), chosen by folder name.
TUM_INTRINSICS = {
    "fr1": Intrinsics(640, 480, 517.3, 516.5, 318.6, 255.3),
    "fr2": Intrinsics(640, 480, 520.9, 521.0, 325.1, 249.7),
    "fr3": Intrinsics(640, 480, 535.4, 539.2, 320.1, 247.6),
}
#: TUM RGB-D colour distortion per sequence family, OpenCV order k1, k2, p1, p2, k3 (the
#: benchmark's "File Formats" page; fr1's as docs/references.md lists it). The images are
#: stored distorted; families not listed are taken as undistorted.
TUM_DISTORTION = {"fr1": (0.2624, -0.9531, -0.0054, 0.0026, 1.1633)}
_TUM_NAME = re.compile(r"(?:tum_|freiburg|rgbd_dataset_freiburg)_?(fr)?([123])", re.IGNORECASE)
#: TUM depth PNGs hold 5000 units per metre (the benchmark's convention).
TUM_DEPTH_SCALE = 5000.0
BARE_COLOUR = ("rgb.png", "color.png", "colour.png", "rgb.jpg", "color.jpg")
BARE_DEPTH = ("depth.png",)


@dataclass(frozen=True, eq=False)
class MeasuredFrame:
    """One frame to take signatures of.

    Attributes
    ----------
    name : str
    rgb : (H, W, 3) uint8, sRGB
    depth : (h, w) float, metres, 0 = no data
    intrinsics : Intrinsics
        Of ``depth``.
    form : str
        ``"registered"`` or ``"depth camera"``.
    kind : str
        ``"real"``, ``"room"`` (a simulated empty-room view) or ``"table"`` (a simulated table
        scene).
    metadata : dict
    """

    name: str
    rgb: np.ndarray
    depth: np.ndarray
    intrinsics: Intrinsics
    form: str
    kind: str
    metadata: dict = field(default_factory=dict)


# ---------------------------------------------------------------------------------------------
# real frames


def parse_intrinsics(text: str) -> tuple[float, ...]:
    """``"fx,fy,cx,cy"`` as four positive-focal floats (``--intrinsics``)."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 4 or not all(math.isfinite(v) for v in values) or min(values[:2]) <= 0:
        raise ValueError(f"--intrinsics must be four numbers fx,fy,cx,cy with positive focal "
                         f"lengths, got {text!r}")
    return values


def _tum_family(root: Path) -> tuple[str, str] | None:
    """(``"fr1"``/``"fr2"``/``"fr3"``, the folder-name part that says so), or None."""
    for part in (root.name, root.parent.name):
        match = _TUM_NAME.search(part)
        if match:
            return f"fr{match.group(2)}", part
    return None


def known_intrinsics(root: Path) -> tuple[Intrinsics, str] | None:
    """The TUM colour intrinsics a folder's name gives (``rgbd_dataset_freiburg1_desk``:
    fr1), and what says so; None for any other name."""
    known = _tum_family(root)
    if known is None:
        return None
    family, part = known
    return TUM_INTRINSICS[family], f"TUM {family} (from the folder name {part!r})"


def distort_points(x: np.ndarray, y: np.ndarray, coeffs) -> tuple[np.ndarray, np.ndarray]:
    """OpenCV's lens model (coefficients k1, k2, p1, p2, k3) on normalised pinhole coordinates.

    Returns
    -------
    x_d, y_d : arrays like ``x``, normalised distorted coordinates
    """
    k1, k2, p1, p2, k3 = (list(np.ravel(coeffs)) + [0.0] * 5)[:5]
    r2 = x * x + y * y
    radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    return (x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
            y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y)


def undistort_points(xd: np.ndarray, yd: np.ndarray, coeffs, iterations: int = 50):
    """Inverse of :func:`distort_points` by fixed-point iteration (as OpenCV's
    ``undistortPoints`` does; hand-written: OpenCV is not a dependency).

    Raises
    ------
    ValueError
        When the iteration does not converge to 1e-9 (coefficients that fold the image).
    """
    k1, k2, p1, p2, k3 = (list(np.ravel(coeffs)) + [0.0] * 5)[:5]
    x, y = np.array(xd, dtype=np.float64), np.array(yd, dtype=np.float64)
    for _ in range(iterations):
        r2 = x * x + y * y
        radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
        x = (xd - (2 * p1 * x * y + p2 * (r2 + 2 * x * x))) / radial
        y = (yd - (p1 * (r2 + 2 * y * y) + 2 * p2 * x * y)) / radial
    back = distort_points(x, y, coeffs)
    if not (np.allclose(back[0], xd, atol=1e-9) and np.allclose(back[1], yd, atol=1e-9)):
        raise ValueError(f"distortion coefficients {list(coeffs)} cannot be inverted at the "
                         "image edges")
    return x, y


def field_matched_pinhole(k: Intrinsics, coeffs) -> Intrinsics:
    """The pinhole camera whose image edges see the same rays as a distorted camera's.

    A simulated counterpart of a real frame is rendered as a pinhole; given the real camera's
    pinhole intrinsics alone it would see a different field of view wherever the lens
    distorts (TUM fr1's coefficients shrink the view: at the image edges the raw image's scale
    is about 2.5% larger than fx, so a pinhole at fx sees 1.3 degrees more on each side, and
    a depth camera registered into it leaves a wider empty border than the real frame has).
    This pinhole passes through the rays of the midpoints of the four image edges (pixel
    edges at -0.5 and W - 0.5), so the field of view and how much of it each edge of the
    frame shows match the real frame's.
    """
    cx_d, cy_d = (np.array([-0.5, k.width - 0.5]) - k.cx) / k.fx, np.zeros(2)
    xs, _ = undistort_points(cx_d, cy_d, coeffs)
    _, ys = undistort_points(np.zeros(2), (np.array([-0.5, k.height - 0.5]) - k.cy) / k.fy, coeffs)
    fx, fy = k.width / (xs[1] - xs[0]), k.height / (ys[1] - ys[0])
    return Intrinsics(k.width, k.height, float(fx), float(fy), float(-0.5 - xs[0] * fx),
                      float(-0.5 - ys[0] * fy))


def simulation_intrinsics(frame: MeasuredFrame) -> Intrinsics | None:
    """The colour camera to render a real frame's simulated counterparts with: for registered
    depth, the frame's intrinsics (their field matched to the lens's distortion when the
    frame's metadata names ``rgb_distortion`` and the image is not ``undistorted``,
    :func:`field_matched_pinhole`); None for depth in the depth camera's own image (the
    simulated sensor's own cameras serve)."""
    if frame.form != "registered":
        return None
    coeffs = frame.metadata.get("rgb_distortion")
    if coeffs is None or frame.metadata.get("undistorted") or not np.any(coeffs):
        return frame.intrinsics
    return field_matched_pinhole(frame.intrinsics, coeffs)


def _check_size(path: Path, image: np.ndarray, k: Intrinsics) -> None:
    h, w = image.shape[:2]
    if (h, w) != (k.height, k.width):
        raise ValueError(f"{path}: image is {w}x{h}, the intrinsics are for {k.width}x{k.height}")
    if not (0 <= k.cx < w and 0 <= k.cy < h):
        raise ValueError(f"intrinsics: principal point ({k.cx}, {k.cy}) lies outside the {w}x{h} "
                         f"image {path}")


def _bare_pair(root: Path, intrinsics: tuple | None, depth_scale: float | None) -> Iterator[MeasuredFrame]:
    """A folder holding one colour image and ``depth.png`` (the shared TUM frame's layout)."""
    colour = next(root / n for n in BARE_COLOUR if (root / n).is_file())
    depth_path = root / BARE_DEPTH[0]
    known = known_intrinsics(root)
    if intrinsics is None and known is None:
        raise ValueError(f"{root}: no intrinsics file and no known dataset name; pass "
                         "--intrinsics fx,fy,cx,cy (and --depth-scale, units per metre)")
    rgb, raw = read_image(colour, plugin="pillow"), read_image(depth_path, plugin="pillow")
    if raw.dtype != np.uint16 or raw.ndim != 2:
        raise ValueError(f"{depth_path}: depth must be a 16-bit one-channel PNG, got {raw.dtype} "
                         f"with shape {raw.shape}")
    h, w = raw.shape
    if intrinsics is not None:
        k, source = Intrinsics(w, h, *intrinsics), "--intrinsics"
    else:
        k, source = known
    scale = depth_scale or (TUM_DEPTH_SCALE if known else None)
    family = _tum_family(root) if intrinsics is None else None
    distortion = TUM_DISTORTION.get(family[0]) if family else None
    if scale is None:
        raise ValueError(f"{root}: pass --depth-scale (depth units per metre) for this folder")
    rgb = np.repeat(rgb[..., None], 3, -1) if rgb.ndim == 2 else rgb[..., :3]
    _check_size(colour, rgb, k)
    _check_size(depth_path, raw, k)
    yield MeasuredFrame(root.name, rgb.astype(np.uint8), raw / float(scale), k, "registered",
                        "real", {"source": "folder", "intrinsics_from": source,
                                 "depth_scale_per_m": float(scale)}
                        | ({"rgb_distortion": list(distortion)} if distortion else {}))


def measured_frame(frame, name: str, kind: str = "real") -> MeasuredFrame:
    """A loader's Frame (of ``kind``, :class:`MeasuredFrame`): registered depth when the loader
    says depth is on the colour grid."""
    registered = frame.depth.shape == frame.rgb.shape[:2] and np.allclose(frame.rgb_from_depth, np.eye(4))
    k = frame.rgb_intrinsics if registered else frame.depth_intrinsics
    return MeasuredFrame(name, np.asarray(frame.rgb), np.asarray(frame.depth, dtype=np.float64), k,
                         "registered" if registered else "depth camera", kind,
                         dict(frame.metadata))


#: The berkeley_rgbd cameras realism reads: all five Carmines.
BERKELEY_CAMERAS = (1, 2, 3, 4, 5)


def _bop_reads(scenes: list[Path]) -> list:
    """One read per image of each BOP scene (ids from ``scene_camera.json``; nothing opened)."""
    return [functools.partial(_bop_image, scene, im) for scene in scenes for im in bop_image_ids(scene)]


def _bop_image(scene: Path, im: int):
    return next(load_bop_scene(scene, image_ids=[im]))


def _rgbd_image(root: Path, depth_scale, k, name: str):
    return next(load_rgbd_folder(root, depth_scale=depth_scale, intrinsics=k, names=[name]))


def _bop_split(folder: Path) -> bool:
    return folder.is_dir() and any((q / "scene_camera.json").is_file() for q in folder.iterdir() if q.is_dir())


def _listing(root: Path, intrinsics: tuple | None, depth_scale: float | None) -> tuple[list, str, str]:
    """The frames ``root`` holds as reads not yet made (each returns one loader Frame), what
    the layout is, and what sets its depth units (for the implausible-depth message).

    BOP: a scene (``scene_camera.json``), a split (folders holding it) or a dataset root
    (split folders; the first split in name order is read, scene folders with digit names
    as :func:`render.bop.load_bop` reads them).
    """
    if (root / "calibration.h5").is_file():
        reads = [functools.partial(berkeley_frame, root, c, a, filter_jumps=False)
                 for c, a in berkeley_views(root, BERKELEY_CAMERAS)]
        return reads, "berkeley_rgbd", "the berkeley_rgbd depth maps' units"
    bop_fix = "check depth_scale in scene_camera.json: millimetres per depth unit"
    if (root / "scene_camera.json").is_file():
        return _bop_reads([root]), "BOP scene", bop_fix
    scenes = [p for p in sorted(root.iterdir()) if (p / "scene_camera.json").is_file()]
    if scenes:
        return _bop_reads(scenes), "BOP split folder", bop_fix
    splits = [p for p in sorted(root.iterdir()) if _bop_split(p)]
    if splits:
        scenes = [p for p in sorted(splits[0].iterdir()) if p.is_dir() and p.name.isdigit()]
        return _bop_reads(scenes), f"BOP split {splits[0].name}", bop_fix
    if not _holds_data(root):
        raise ValueError(f"--real {root}: the folder holds no RGB-D frames (no BOP scene, split or "
                         "dataset root, and no images or .h5 files within two levels)")
    k = None
    if intrinsics is not None:
        k = Intrinsics(*rgbd_folder_size(root), *intrinsics)
    elif known_intrinsics(root):
        k = known_intrinsics(root)[0]
    reads = [functools.partial(_rgbd_image, root, depth_scale, k, name) for name in rgbd_folder_names(root)]
    return reads, "RGB-D folder", "pass --depth-scale UNITS (depth units per metre)"


def real_frames(root, intrinsics: tuple | None = None, depth_scale: float | None = None,
                limit: int = 3) -> list[MeasuredFrame]:
    """Up to ``limit`` real frames of ``root``, evenly spread over what it holds.

    The folder is listed first (no image opened); of its ``n`` frames in reading order, those
    at positions ``round(i (n - 1) / (limit - 1))`` for ``i = 0 .. limit - 1`` are read (the
    first and the last among them; every frame when ``n <= limit``), and no other.

    Layouts: a folder with one colour image and ``depth.png`` (intrinsics from
    ``intrinsics`` or a TUM folder name), TUM/Open3D RGB-D folders, BOP scenes, splits or
    dataset roots, YCB ``berkeley_rgbd`` object folders (raw depth: the official jump filter
    off).

    Raises
    ------
    ValueError
        One line naming the folder or file: nothing readable, no frames, a depth image
        without a valid pixel, intrinsics that do not fit the image, depth whose median lies
        outside the distances an RGB-D sensor measures
        (:data:`render.depth_units.PLAUSIBLE_MEDIAN_DEPTH_M`: wrong depth units).
    """
    root = Path(root)
    if not root.is_dir():
        raise ValueError(f"--real: no such folder {root}")
    if depth_scale is not None and not (math.isfinite(depth_scale) and depth_scale > 0):
        raise ValueError(f"--depth-scale must be positive (units per metre), got {depth_scale}")
    if (root / BARE_DEPTH[0]).is_file() and any((root / n).is_file() for n in BARE_COLOUR):
        frames = list(_bare_pair(root, intrinsics, depth_scale))
        fix = "pass --depth-scale UNITS (depth units per metre)"
    else:
        frames, fix = _read_listed(root, intrinsics, depth_scale, limit)
    if not frames:
        raise ValueError(f"--real {root}: the folder holds no RGB-D frames")
    for f in frames:
        if not np.any(np.isfinite(f.depth) & (f.depth > 0)):
            raise ValueError(f"--real {root}: frame {f.name!r} has no valid depth pixel")
        check_depth_range(f.depth, f"--real {root}: frame {f.name!r}", fix)
    return frames


def _holds_data(root: Path) -> bool:
    suffixes = {".png", ".jpg", ".jpeg", ".h5"}
    return any(p.suffix.lower() in suffixes for pattern in ("*", "*/*", "*/*/*")
               for p in root.glob(pattern))


def spread(count: int, limit: int) -> list[int]:
    """Positions of ``min(limit, count)`` of ``count`` items evenly spread, first and last
    included: ``round(i (count - 1) / (limit - 1))`` (halves to even, as Python's ``round``),
    ascending, without repeats."""
    if count == 0:
        return []
    return [int(i) for i in np.unique(np.linspace(0, count - 1, min(limit, count)).round().astype(int))]


def _read_listed(root: Path, intrinsics, depth_scale, limit: int) -> tuple[list[MeasuredFrame], str]:
    """The picked frames of ``root`` (:func:`spread`), read one by one, and what sets their
    depth units."""
    try:
        reads, what, fix = _listing(root, intrinsics, depth_scale)
        log.info("%s: %d frames (%s)", root, len(reads), what)
        picked = []
        for i in spread(len(reads), limit):
            f = reads[i]()
            name = "/".join(str(p) for p in (root.name, f.metadata.get("scene"), f.metadata.get("view", i))
                            if p is not None)
            picked.append(measured_frame(f, name))
    except ImplausibleDepthError as exc:
        raise ValueError(f"--real {root}: {_one_line(exc)}; {fix}") from None
    except (FileNotFoundError, KeyError, OSError, TypeError) as exc:
        raise ValueError(f"--real {root}: cannot read frames ({_one_line(exc)})") from None
    except ValueError as exc:
        message = _one_line(exc)
        raise ValueError(message if message.startswith("--real") else f"--real {root}: {message}") from None
    return picked, fix


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


# ---------------------------------------------------------------------------------------------
# simulated frames

#: The room view (assumption: a camera 0.7 m above the floor, 1 m from the +x wall and 0.7 m
#: from the -y wall, facing the (+x, +y) corner and pitched 25 degrees down: floor from about
#: 0.8 m, the +x wall from 1 m, the far wall at 4-4.5 m; the table stays out of view).
ROOM_EYE_HEIGHT_M, ROOM_EYE_INSET_M, ROOM_PITCH_DEG = 0.7, (1.0, 0.7), 25.0


def room_camera_pose(room, table) -> np.ndarray:
    """World-from-camera pose (4, 4) of the room view (see ROOM_* above)."""
    lo = np.asarray(room.centre_xy_m) - np.asarray(room.size_m) / 2
    hi = np.asarray(room.centre_xy_m) + np.asarray(room.size_m) / 2
    eye_xy = np.array([hi[0] - ROOM_EYE_INSET_M[0], lo[1] + ROOM_EYE_INSET_M[1]])
    heading = (hi - eye_xy) / np.linalg.norm(hi - eye_xy)
    eye = np.array([*eye_xy, -table.height_m + ROOM_EYE_HEIGHT_M])
    pitch = math.radians(ROOM_PITCH_DEG)
    target = eye + np.array([*(heading * math.cos(pitch)), -math.sin(pitch)])
    return look_at(eye, target)


#: Where the table views stand (``SimulationPlan.table_views``). ``"desk"``: the real office
#: frames' geometry, the table seen whole with the floor before it and walls behind it, as a
#: person holds the camera (assumption: 1.2-1.8 m from the table's centre, pitched 25 degrees
#: down, so 1.25-1.5 m above the floor), in a room centred on the table (assumption: walls
#: 2.5 m from the table's centre; with the study's room, whose far wall stands 3 m beyond it,
#: 17-37% of a desk view's valid depth lay beyond 4 m, above the real frames' 1.6-23%). Its
#: frames' median valid depth is 1.7-2.9 m (seeds 0-2); the TUM frame's is 2.42 m, and all
#: three real frames have their 9x9 residuals measured at 2-3 m (docs/references.md). ``"tripod"``: the
#: study's Kinect tripod (:class:`sim.rigs.TripodRig`, 0.8-1.2 m, 30 degrees), where the table
#: top fills most of the frame (median depth 0.9-1.3 m): a frame of one surface and a few
#: objects, whose colour statistics are mostly the table's.
TABLE_VIEWS = ("desk", "tripod")
DESK_DISTANCE_M, DESK_TILT_DEG, DESK_ROOM_CENTRE_XY_M = (1.2, 1.8), 25.0, (0.0, 0.0)


def table_cameras(sensor: str, table_views: str, views: int, seed: int) -> list:
    """``views`` colour-camera poses (:class:`sim.camera.Camera`) of a table scene for
    ``sensor``, placed as ``table_views`` says (:data:`TABLE_VIEWS`), drawn from ``seed``."""
    if table_views not in TABLE_VIEWS:
        raise ValueError(f"--table-views must be one of {TABLE_VIEWS}, got {table_views!r}")
    if table_views == "tripod":
        return default_cameras(sensor, views, seed)
    rig = TripodRig(tilt_deg=DESK_TILT_DEG, distance_range_m=DESK_DISTANCE_M,
                    intrinsics=get_sensor(sensor).rgb_intrinsics)
    return rig.views(views, np.random.default_rng(np.random.SeedSequence([int(seed), 0xDE5C])))


@dataclass(frozen=True)
class SimulationPlan:
    """What to simulate: ``scenes`` table scenes of ``objects`` objects, ``views`` views each
    placed as ``table_views`` says (:data:`TABLE_VIEWS`), plus one room view in the first scene
    (with ``background`` ``"room"``), through ``sensor``; everything seeded from ``seed``.
    ``profile``, a sensor profile document (:mod:`render.sensor_profile`) whose base is
    ``sensor``, replaces the registered sensor (:meth:`sensor_config`)."""

    sensor: str = "kinect_v1"
    scenes: int = 2
    views: int = 2
    objects: int = 4
    seed: int = 0
    ycb_root: str | None = None
    background: str = "room"
    table_views: str = "desk"
    profile: dict | None = None

    def sensor_config(self) -> SensorConfig:
        """The sensor the plan renders through: the profile's, else the registered one."""
        if self.profile is None:
            return get_sensor(self.sensor)
        return profile_sensor(self.profile)

    def __post_init__(self) -> None:
        if self.profile is not None and self.profile.get("base") != self.sensor:
            raise ValueError(f"SimulationPlan.profile is a profile of {self.profile.get('base')!r}, "
                             f"not of the plan's sensor {self.sensor!r}")
        if self.background not in BACKGROUNDS:
            raise ValueError(f"--background must be one of {BACKGROUNDS}, got {self.background!r}")
        if self.table_views not in TABLE_VIEWS:
            raise ValueError(f"--table-views must be one of {TABLE_VIEWS}, got {self.table_views!r}")
        for name in ("scenes", "views", "objects"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"--{name} must be a positive integer, got {value!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"--seed must be a non-negative integer, got {self.seed!r}")


def _measured(frame, registered: bool, name: str, kind: str, background: str) -> MeasuredFrame:
    depth = frame.depth_registered if registered else frame.depth
    k = frame.rgb_intrinsics if registered else frame.depth_intrinsics
    return MeasuredFrame(name, np.asarray(frame.rgb), np.asarray(depth, dtype=np.float64), k,
                         "registered" if registered else "depth camera", kind,
                         {"seed": frame.metadata.get("seed"), "view": frame.metadata.get("view"),
                          "sensor": frame.metadata.get("sensor"), "background": background})


@dataclass(frozen=True, eq=False)
class SimulatedView:
    """One simulated view's ideal passes and what names it (:func:`ideal_views`)."""

    name: str
    kind: str
    seed: int
    index: int
    ideal: IdealView
    background: str


def ideal_views(plan: SimulationPlan, intrinsics: Intrinsics) -> list[SimulatedView]:
    """The plan's views rendered once, before any sensor chain (room view first, then the
    table views, scene-major); the plan's sensor sets the depth camera."""
    sensor = plan.sensor_config()
    catalogue = Catalogue.from_root(plan.ycb_root)
    light = get_lighting(DEFAULT_LIGHTING.get(sensor.name, "lab"))
    out = []
    for i in range(plan.scenes):
        seed = scene_seed(plan.seed, i)
        spec = compose_scene(catalogue, plan.objects, seed).with_background(plan.background)
        if plan.table_views == "desk" and spec.room is not None:
            spec = dataclasses.replace(spec, room=dataclasses.replace(spec.room,
                                                                      centre_xy_m=DESK_ROOM_CENTRE_XY_M))
        settled = drop_scene(spec, catalogue)
        scene = scene_from_settled(settled, catalogue, lighting=light)
        poses = [(f"scene{i}_room", "room", room_camera_pose(settled.room, settled.table))] \
            if i == 0 and settled.room is not None else []
        poses += [(f"scene{i}_{c.name}", "table", c.pose)
                  for c in table_cameras(sensor.name, plan.table_views, plan.views, seed)]
        with SceneRenderer(scene, intrinsics.width, intrinsics.height) as renderer:
            for j, (name, kind, pose) in enumerate(poses):
                ideal = render_ideal(renderer, pose, sensor, rgb_intrinsics=intrinsics, full_masks=False)
                out.append(SimulatedView(name, kind, seed, j, ideal, plan.background))
                log.info("rendered %s", name)
    return out


def chain_frames(views: list[SimulatedView], sensor: SensorConfig,
                 registered: bool = True) -> list[MeasuredFrame]:
    """``sensor``'s chains run on ideal views (:func:`ideal_views`), each with its own seed."""
    return [_measured(sensor_frame(v.ideal, sensor, v.seed, v.index, name=v.name), registered,
                      v.name, v.kind, v.background) for v in views]


def simulated_frames(plan: SimulationPlan, intrinsics: Intrinsics, registered: bool = True) -> list[MeasuredFrame]:
    """Render the plan's frames through its sensor (:meth:`SimulationPlan.sensor_config`);
    depth in the form of the real frames (``registered`` to the colour camera with
    ``intrinsics``, or the sensor's own depth camera).

    Returns
    -------
    list of MeasuredFrame
        The room view first, then the table views, scene-major.
    """
    return chain_frames(ideal_views(plan, intrinsics), plan.sensor_config(), registered)
