"""ColorChecker calibration in the scene: the chart stands on the lab table of a scenario-2
scene and is seen in the same frame, through the same sensor state, as the table and object.

One calibration frame per Kinect and per seed: the scenario-2 scene of the first object
(that seed's drop), the chart propped on the far half of the table on the side away from the
object, facing the tripod's first view of the scene, rendered through the full sensor chain
under the lab's light (automatic exposure and white balance meter the frame with the chart in
it). The rig sees the same scene from the same pose under each light of
:data:`CCM_TARGETS`: under the lab's light (the rig on scenario 2's scenes and light, the
decomposition's A4, so a matrix fitted on it aims at the sensor part alone) and under its
studio light (the state its training views were taken in, the decomposition's A3: a matrix
fitted on it aims at the lighting and sensor parts together). Each patch's pixels are known
from the render (:func:`render.colour.checker.patch_index_image`: the ray through a pixel meets
the chart's plane where the rendered depth is), eroded by :data:`PATCH_MARGIN_PX`, and averaged
in linear RGB; the calibration matrices map the Kinect's patches onto the rig's under each
target light (Cheung 2004, Finlayson 2015) in linear RGB. The objects' own scenario-2 frames
stay without the chart.

The same frames measure the colour shift the augmentation must span (per-channel gains on the
neutral patches, :func:`channel_shift`) and, through the spectral look-up alone, how linear
the simulated camera responses are (:func:`spectral_linearity`).
"""

from __future__ import annotations

import hashlib
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from render.colour.checker import (
    SIZE_M,
    checker_images,
    checker_prop,
    checker_reflectances,
    erode_patches,
    patch_colours,
    patch_index_image,
)
from render.colour.lut import lookup_response
from render.colour.spectra import camera_response
from render.lighting import get_lighting
from render.renderer import SceneRenderer
from render.scene import scene_from_settled
from render.sensors import get_sensor
from render.views import render_frame
from sim.cache import cache_dir, cached
from sim.transforms import make_pose

from .frames import _catalogue, cameras_for, job_digest, release_renderer, render_size, settled_scene

#: How far the chart leans back from vertical (assumption: propped on a small stand, as a
#: chart is held up for a photograph; it then faces a camera tilted 30 degrees down more
#: squarely).
CHART_LEAN_DEG = 20.0
#: Where the chart's lower edge may stand on the table, (x, y) metres from its centre, in the
#: order tried (the tripod stands at -x): the far half first, then nearer the camera, always to
#: one side (assumption: spots on the 0.8 x 0.6 m lab table that hold the 28 cm chart). The
#: first spot where the object hides the least of the chart in the image is taken.
CHART_SPOTS_M = ((0.2, 0.15), (0.2, -0.15), (0.05, 0.15), (0.05, -0.15), (-0.1, 0.15), (-0.1, -0.15))
#: Gap between the chart's lower edge and the table top, metres (no depth fight at the edge).
CHART_LIFT_M = 0.002
#: Pixels dropped at each patch's edge before averaging (assumption: covers the bilinear and
#: Malvar demosaic kernels, 1-2 px, and the Kinect v1's 0.9 px noise correlation; JPEG's
#: chroma blocks reach further, but a wider margin would leave the Kinect v2's patches, about
#: 11 px across at the study's 640 x 360, with almost nothing).
PATCH_MARGIN_PX = 2
#: A patch with fewer eroded pixels than this in either view is left out of the fit (4 x 4).
MIN_PATCH_PX = 16
#: The rig's view of the chart the augmentation's shift and the chart's record compare with:
#: under the state of its training views.
TARGET_LIGHTING = "studio"
#: The lights the rig's view of the chart is taken under as a calibration target, in the
#: order of the ``ccm_*`` rows: the lab's (the Kinect's own light: the matrix undoes the sensor
#: alone) and the studio's (the training views' light: it undoes lighting and sensor).
CCM_TARGETS = ("lab", "studio")
#: The neutral patches that measure the channel gains (neutral 8 to 3.5; white may clip and
#: black is noise).
NEUTRAL_PATCHES = (19, 20, 21, 22)
#: Bump when the calibration frames change, so old cache entries are not reused.
CALIBRATION_VERSION = 1


def chart_pose_at(spot, world_from_camera: np.ndarray, lean_deg: float = CHART_LEAN_DEG,
                  size_m: tuple[float, float] = SIZE_M) -> np.ndarray:
    """World-from-chart pose (4, 4) of a chart whose lower edge stands at ``spot`` (x, y) on the
    table top (z = 0), turned to face the camera at ``world_from_camera`` and leaning back by
    ``lean_deg``; the chart faces its +z."""
    eye = np.asarray(world_from_camera, float)[:3, 3]
    base = np.array([spot[0], spot[1], CHART_LIFT_M])
    towards = eye[:2] - base[:2]
    towards = np.array([*(towards / np.linalg.norm(towards)), 0.0])
    lean = math.radians(lean_deg)
    up = np.array([0.0, 0.0, 1.0])
    normal = math.cos(lean) * towards + math.sin(lean) * up
    x_axis = np.cross(-towards, up)  # the camera's right, seen from the camera
    y_axis = np.cross(normal, x_axis)
    centre = base + 0.5 * size_m[1] * y_axis
    return make_pose(np.stack([x_axis, y_axis, normal], axis=1), centre)


def _image_box(points_world: np.ndarray, world_from_camera: np.ndarray, intrinsics) -> np.ndarray:
    """(4,) u0, v0, u1, v1 of the projections of (N, 3) world points (those in front)."""
    cam = (np.asarray(points_world, float) - world_from_camera[:3, 3]) @ world_from_camera[:3, :3]
    cam = cam[cam[:, 2] > 1e-3]
    if not len(cam):
        return np.zeros(4)
    u = intrinsics.fx * cam[:, 0] / cam[:, 2] + intrinsics.cx
    v = intrinsics.fy * cam[:, 1] / cam[:, 2] + intrinsics.cy
    return np.array([u.min(), v.min(), u.max(), v.max()])


def hidden_share(pose: np.ndarray, obstacles: np.ndarray, world_from_camera: np.ndarray, intrinsics,
                 size_m: tuple[float, float] = SIZE_M) -> float:
    """Share of the chart's image box (at ``pose``) that the image box of ``obstacles`` (N, 3
    world points, e.g. the object's vertices) covers: 0 when they do not overlap."""
    w, h = size_m
    corners = np.array([[-w / 2, -h / 2, 0, 1], [w / 2, -h / 2, 0, 1], [w / 2, h / 2, 0, 1], [-w / 2, h / 2, 0, 1]])
    chart = _image_box((corners @ pose.T)[:, :3], world_from_camera, intrinsics)
    if not len(obstacles):
        return 0.0
    other = _image_box(obstacles, world_from_camera, intrinsics)
    overlap = np.prod(np.maximum(0.0, np.minimum(chart[2:], other[2:]) - np.maximum(chart[:2], other[:2])))
    return float(overlap / max(np.prod(chart[2:] - chart[:2]), 1e-9))


def chart_pose(world_from_camera: np.ndarray, intrinsics, obstacles=None, lean_deg: float = CHART_LEAN_DEG,
               size_m: tuple[float, float] = SIZE_M) -> np.ndarray:
    """The chart's pose (:func:`chart_pose_at`) at the first of :data:`CHART_SPOTS_M` where
    ``obstacles`` (N, 3 world points, the object's vertices) hide the least of it in the image
    of the camera at ``world_from_camera`` with ``intrinsics``."""
    obstacles = np.zeros((0, 3)) if obstacles is None else np.asarray(obstacles, float).reshape(-1, 3)
    poses = [chart_pose_at(spot, world_from_camera, lean_deg, size_m) for spot in CHART_SPOTS_M]
    hidden = [hidden_share(p, obstacles, np.asarray(world_from_camera, float), intrinsics, size_m) for p in poses]
    return poses[int(np.argmin(hidden))]  # argmin: the first of equals


def object_points(scene, limit: int = 4000) -> np.ndarray:
    """(N, 3) world points of every object of a render scene (each mesh's vertices, at most
    ``limit`` per object, evenly strided)."""
    out = [np.zeros((0, 3))]
    for o in scene.objects:
        vertices = np.asarray(o.mesh.vertices, float)
        vertices = vertices[::max(1, len(vertices) // limit)]
        out.append(vertices @ o.world_from_object[:3, :3].T + o.world_from_object[:3, 3])
    return np.vstack(out)


def render_calibration(job, root: str | None) -> dict:
    """Render the first view of ``job`` (a ``table`` job) with the chart in the scene, and read
    the patches: the frame (H, W, 3) uint8, the eroded patch index (H, W), the patches' linear
    means (24, 3) and pixel counts (24,), the chart's and the camera's poses (4, 4)."""
    catalogue = _catalogue(root)
    settled = settled_scene(job, root)
    camera = cameras_for(job)[0]
    k = render_size(job.sensor)
    bare = scene_from_settled(settled, catalogue, get_lighting(job.lighting))
    # Placed from the Kinect's view: the rig's, from the same pose, sees the same chart.
    pose = chart_pose(camera.pose, render_size(get_sensor("kinect_v1")), object_points(bare))
    scene = scene_from_settled(settled, catalogue, get_lighting(job.lighting), props=(checker_prop(pose),))
    release_renderer()  # one renderer at a time per process
    with SceneRenderer(scene, k.width, k.height, shared=True) as renderer:
        frame = render_frame(renderer, camera.pose, job.sensor, seed=job.seed, rgb_intrinsics=k,
                             name="calibration")
    index = erode_patches(patch_index_image(pose, camera.pose, k, frame.depth_ideal), PATCH_MARGIN_PX)
    linear, pixels = patch_colours(frame.rgb, index)
    return {"rgb": frame.rgb, "index": index, "linear": linear, "pixels": pixels,
            "chart_pose": pose, "camera_pose": np.asarray(camera.pose, float)}


def cached_calibration(job, root: str | None) -> dict:
    """:func:`render_calibration` through the on-disk cache (keyed like the study's jobs)."""
    digest = hashlib.sha256(json.dumps([job_digest(job, root, {}), CALIBRATION_VERSION,
                                        hashlib.sha256(Path(__file__).read_bytes()).hexdigest()]).encode())
    return cached(cache_dir("calibration") / f"{digest.hexdigest()}.npz", _decode,
                  lambda: render_calibration(job, root), _encode)


def _encode(result: dict) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **result)
    return buffer.getvalue()


def _decode(payload: bytes) -> dict:
    with np.load(io.BytesIO(payload), allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def usable(source: dict, target: dict, minimum: int = MIN_PATCH_PX) -> np.ndarray:
    """(24,) bool: patches with at least ``minimum`` eroded pixels in both views."""
    return (np.asarray(source["pixels"]) >= minimum) & (np.asarray(target["pixels"]) >= minimum)


def channel_shift(source: np.ndarray, target: np.ndarray, patches=NEUTRAL_PATCHES) -> dict:
    """The shift from ``target`` (the rig's view) to ``source`` (a Kinect's) as per-channel
    gains on the neutral patches, (24, 3) linear each: natural-log gains (3,) (the mean over
    the patches of log(source / target)), split into brightness (their mean) and chroma (each
    channel's gain over the brightness)."""
    s, t = np.asarray(source, float)[list(patches)], np.asarray(target, float)[list(patches)]
    keep = np.all(np.isfinite(s) & np.isfinite(t) & (s > 0) & (t > 0), axis=1)
    if not keep.any():
        raise ValueError("channel_shift: no neutral patch is seen in both views")
    log_gain = np.mean(np.log(s[keep] / t[keep]), axis=0)
    brightness = float(log_gain.mean())
    return {"log_gain": log_gain.tolist(), "brightness": brightness,
            "chroma": (log_gain - brightness).tolist(), "gain": np.exp(log_gain).tolist()}


def linear_fit_residual(source: np.ndarray, target: np.ndarray) -> float:
    """Relative residual ||S M - T|| / ||T|| (Frobenius) of the least-squares 3x3 matrix M
    mapping (N, 3) ``source`` onto ``target``."""
    s, t = np.asarray(source, float), np.asarray(target, float)
    matrix, *_ = np.linalg.lstsq(s, t, rcond=None)
    return float(np.linalg.norm(s @ matrix - t) / np.linalg.norm(t))


def _spectral_state(sensor) -> tuple[str, str]:
    """The (illuminant, camera) a sensor's colour chain sees through."""
    def param(stage: str, default: str) -> str:
        try:
            s = sensor.stage(stage)
        except ValueError:
            return default
        return s.params.get("name", default) if s.enabled else default

    return param("illuminant", "D65"), param("camera_sensitivity", "srgb")


def spectral_linearity(source_sensor, target_sensor) -> dict:
    """How far from a 3x3 map the two sensors' raw responses to the 24 patches are, before any
    non-linear stage (exposure clipping, white-balance clipping, tone curve, JPEG).

    ``in_scene``: the chart's texture colours through the study's spectral look-up (Mallett
    2019's recovery, a linear combination of three basis spectra: the response is linear in
    linear RGB, so the residual is rounding); ``measured_reflectances``: the chart's measured
    spectra under the same illuminants and cameras (metamerism: no exact 3x3 map exists).
    """
    (ia, ca), (ib, cb) = _spectral_state(source_sensor), _spectral_state(target_sensor)
    _, albedo = checker_images(patch_px=1, border_px=0)  # one texel per patch, sRGB codes
    codes = albedo.reshape(-1, 3)
    rec_a, rec_b = lookup_response(codes, ia, ca), lookup_response(codes, ib, cb)
    refl = checker_reflectances()
    meas_a, meas_b = camera_response(refl, ia, ca), camera_response(refl, ib, cb)
    return {"in_scene": linear_fit_residual(rec_a, rec_b),
            "measured_reflectances": linear_fit_residual(meas_a, meas_b),
            "source": {"illuminant": ia, "camera": ca}, "target": {"illuminant": ib, "camera": cb}}


@dataclass
class Calibration:
    """The calibration frames of a study run.

    Attributes
    ----------
    frames : dict
        By ``(sensor, seed)``: a pair of :func:`render_calibration` results, the Kinect's
        (``source``) and the rig's under :data:`TARGET_LIGHTING` (``target``).
    rig_views : dict
        By ``(seed, light)``: the rig's :func:`render_calibration` result under each light of
        :data:`CCM_TARGETS` (the same view for every Kinect of a seed); a light missing here is
        taken from ``frames`` where it is :data:`TARGET_LIGHTING`.
    """

    frames: dict
    rig_views: dict = field(default_factory=dict)

    def target(self, sensor: str, seed: int, light: str) -> dict:
        """The rig's view of the chart under ``light`` that ``sensor``'s view at ``seed`` is
        mapped onto."""
        if (seed, light) in self.rig_views:
            return self.rig_views[(seed, light)]
        if light == TARGET_LIGHTING:
            return self.frames[(sensor, seed)][1]
        raise ValueError(f"calibration: no view of the rig under the {light!r} light at seed {seed}; "
                         f"have {sorted(self.rig_views)}")

    def summary(self, fits: dict | None = None) -> dict:
        """JSON-ready record: per sensor and seed, where the chart was, the pixels of each
        patch in both views, the patches used, the shift and the spectral linearity."""
        out = {"placement": {"lean_deg": CHART_LEAN_DEG, "spots_m": [list(s) for s in CHART_SPOTS_M],
                             "patch_margin_px": PATCH_MARGIN_PX, "min_patch_px": MIN_PATCH_PX,
                             "target_lighting": TARGET_LIGHTING, "ccm_targets": list(CCM_TARGETS),
                             "where": "standing on the lab table of the scenario-2 scene of the first object "
                                      "(that seed's drop and its first tripod view), in one frame with the table "
                                      "and the object",
                             "objects_frames": "without the chart"},
               "frames": {}}
        for (sensor, seed), (source, target) in self.frames.items():
            chart = np.asarray(source["chart_pose"])
            camera = np.asarray(source["camera_pose"])
            out["frames"][f"{sensor}/{seed}"] = {
                "sensor": sensor, "seed_index": seed,
                "chart_centre_m": np.round(chart[:3, 3], 4).tolist(),
                "chart_normal": np.round(chart[:3, 2], 4).tolist(),
                "camera_distance_m": round(float(np.linalg.norm(camera[:3, 3] - chart[:3, 3])), 4),
                "patch_pixels": np.asarray(source["pixels"]).tolist(),
                "rig_patch_pixels": np.asarray(target["pixels"]).tolist(),
                "patches_used": int(usable(source, target).sum()),
                "shift": channel_shift(source["linear"], target["linear"]),
                "fit_residual_after_chain": linear_fit_residual(*(np.asarray(v["linear"])[usable(source, target)]
                                                                  for v in (source, target))),
                "targets": {light: _target_record(source, self.target(sensor, seed, light)) for light in CCM_TARGETS},
                **({"fits": fits[(sensor, seed)]} if fits and (sensor, seed) in fits else {})}
        return out


def _target_record(source: dict, target: dict) -> dict:
    """The rig's view under one target light against the Kinect's: pixels per patch, the
    patches used, the shift and the 3x3 fit's residual."""
    seen = usable(source, target)
    return {"rig_patch_pixels": np.asarray(target["pixels"]).tolist(), "patches_used": int(seen.sum()),
            "shift": channel_shift(source["linear"], target["linear"]),
            "fit_residual_after_chain": linear_fit_residual(np.asarray(source["linear"])[seen],
                                                            np.asarray(target["linear"])[seen])}
