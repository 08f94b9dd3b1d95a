"""Rendering views through a sensor: ideal passes from pyrender, then the sensor's chains.

:func:`render_frame` makes one :class:`render.frame.Frame`; :func:`render_views` renders every
view of a settled scene and writes the BOP scene and a preview (the ``ycbgap scene --sensor``
entry point).
"""

from __future__ import annotations

import functools
import logging
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from render.bop import models_info, scene_path, write_bop_scene
from render.cameras import default_cameras
from render.colour.pipeline import simulate_colour
from render.colour.srgb import srgb_decode
from render.frame import Frame
from render.lighting import Lighting, get_lighting
from render.preview import write_preview
from render.registration import perturbed_extrinsic, register_depth
from render.renderer import LIT_HEADROOM, SceneRenderer
from render.scene import scene_from_settled
from render.sensors import SensorConfig, get_sensor, simulate_depth
from sim.camera import Camera, Intrinsics
from sim.transforms import invert

log = logging.getLogger(__name__)

#: Default lighting per sensor: the rig's studio, the Kinects' lab.
DEFAULT_LIGHTING = {"ycb_rig": "studio", "kinect_v1": "lab", "kinect_v2": "lab", "xtion": "lab"}


def _linear(codes: np.ndarray, transfer: str, scale: float = 1.0) -> np.ndarray:
    """Linear float32 values of 8-bit ``codes`` (any shape) under ``transfer`` ("srgb": the
    sRGB decode; "gamma2.2": ``(c / 255) ** 2.2`` times ``scale``); a 256-entry table looked
    up for uint8 (the same float32 arithmetic, done once per code instead of per pixel: the
    decode cost about a tenth of a second on a 1280x1024 frame), computed otherwise."""
    if codes.dtype == np.uint8:
        return _code_table(transfer, float(scale))[codes]
    return _decode(codes.astype(np.float32) / 255, transfer, scale)


@functools.lru_cache(maxsize=8)
def _code_table(transfer: str, scale: float) -> np.ndarray:
    table = _decode(np.arange(256, dtype=np.float32) / 255, transfer, scale)
    table.setflags(write=False)
    return table


def _decode(x: np.ndarray, transfer: str, scale: float) -> np.ndarray:
    if transfer == "srgb" and scale == 1.0:
        return srgb_decode(x)
    if transfer == "gamma2.2":
        return x ** np.float32(2.2) * np.float32(scale)
    raise ValueError(f"transfer must be 'srgb' (scale 1) or 'gamma2.2', got {transfer!r} "
                     f"with scale {scale!r}")


def shading_from_passes(lit: np.ndarray, albedo: np.ndarray,
                        headroom: float = LIT_HEADROOM) -> np.ndarray:
    """Per-pixel shading (H, W) float32: linear lit colour over linear albedo (channel sums),
    1 where the albedo is black (no information; the colour is black anyway).

    pyrender writes lit colour with gamma 2.2, drawn at 1 / ``headroom`` of the light
    (:data:`render.renderer.LIT_HEADROOM`), and the FLAT pass with the texture's sRGB codes.
    Shading above 1 is light the camera's exposure may clip (highlights, a surface nearer a
    lamp). A highlight, white on a real dielectric, scales the albedo's colour here (one
    shading per pixel); the camera's clipping whitens it once it saturates.
    """
    lit_linear = _linear(lit, "gamma2.2", headroom)
    albedo_linear = _linear(albedo, "srgb")
    num = lit_linear.sum(axis=-1)
    den = albedo_linear.sum(axis=-1)
    return np.divide(num, den, out=np.ones_like(num), where=den > 3e-3).astype(np.float32)


#: Near-infrared model constants (assumptions, see :func:`near_infrared_reflectance`): the
#: reflectance a dyed surface's substrate gives through a dye that is transparent in the NIR,
#: and the linear level (max channel) over which a surface's chroma is trusted as a dye's
#: (below it, sensor-level tints of black inks would pass for dyes).
NIR_DYE_SUBSTRATE = 0.5
NIR_CHROMA_FROM, NIR_CHROMA_FULL = 0.01, 0.03


def near_infrared_reflectance(albedo: np.ndarray) -> np.ndarray:
    """Reflectance (H, W) float32 in [0, 1] at the depth sensor's near-infrared wavelength
    (830 nm for the Kinect v1, 860 nm for the v2), from the sRGB albedo (H, W, 3) uint8.

    Model (assumptions, marked as such): ``max(m, NIR_DYE_SUBSTRATE * c * w)``, with ``m`` the
    largest linear channel, ``c = (max - min) / max`` the linear chroma and ``w`` a ramp from 0
    at ``m = NIR_CHROMA_FROM`` to 1 at ``NIR_CHROMA_FULL``.

    - A surface is at least as bright in the NIR as in its brightest visible channel: most dyes
      and pigments of packaging and fruit reflect strongly in the NIR whatever their hue.
    - Organic dyes (anthocyanins of plum and grape skins, most printing dyes) are transparent in
      the NIR, so a deeply *coloured* dark surface shows its substrate there: fruit flesh and
      paper reflect about half of the NIR (plant tissue's NIR plateau of 0.4-0.6 is the common
      remote-sensing figure; 0.5 is an assumption). What stays dark is what is dark and
      *neutral* in every channel: carbon black inks and black plastic, which absorb the NIR.
    - Without this, the dark-red plum loses nearly all its depth through a structured-light
      sensor, which real Kinect frames of dark fruit do not show.
    """
    top, low = _brightest_and_darkest(albedo)
    chroma = (top - low) / np.maximum(top, 1e-6)
    trust = np.clip((top - NIR_CHROMA_FROM) / (NIR_CHROMA_FULL - NIR_CHROMA_FROM), 0.0, 1.0)
    return np.clip(np.maximum(top, np.float32(NIR_DYE_SUBSTRATE) * chroma * trust), 0.0, 1.0).astype(np.float32)


def _brightest_and_darkest(albedo: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The largest and smallest linear channel (H, W) float32 of sRGB codes (H, W, 3): for
    uint8, the decode of the largest and smallest code (the decode rises with the code, so
    the same values), which spares decoding every channel and reducing over the channel
    axis."""
    if albedo.dtype == np.uint8:
        r, g, b = albedo[..., 0], albedo[..., 1], albedo[..., 2]
        table = _code_table("srgb", 1.0)
        return (table[np.maximum(np.maximum(r, g), b)], table[np.minimum(np.minimum(r, g), b)])
    lin = _linear(albedo, "srgb")
    return lin.max(axis=-1), lin.min(axis=-1)


@dataclass(frozen=True, eq=False)
class _DepthInputs:
    """Ideal images of the depth camera (and the projector) that the depth chain starts from."""

    intrinsics: Intrinsics
    rgb_from_depth: np.ndarray
    depth: np.ndarray
    ir_albedo: np.ndarray
    specularity: np.ndarray | None
    projector_depth: np.ndarray | None


def _uses(sensor: SensorConfig, name: str) -> bool:
    return any(s.name == name and s.enabled for group in (sensor.geometry, sensor.depth_stages)
               for s in group)


def _depth_inputs(renderer: SceneRenderer, pose: np.ndarray, sensor: SensorConfig,
                  rgb_passes: tuple[np.ndarray, np.ndarray, np.ndarray],
                  rgb_intrinsics: Intrinsics) -> _DepthInputs:
    """Render the depth camera (its own pose and intrinsics when ``native_resolution`` is on,
    else the colour camera's passes serve) and, for a structured-light device with an IR
    shadow, the projector."""
    albedo, labels, depth = rgb_passes
    objects = renderer.scene.objects
    if _uses(sensor, "native_resolution"):
        rgb_from_depth = np.asarray(sensor.depth_from_rgb, dtype=float)
        k = sensor.depth_intrinsics
        renderer.set_view(k, pose @ rgb_from_depth)
        albedo = renderer.albedo()
        labels, depth = renderer.labels_and_depth()
    else:
        rgb_from_depth, k = np.eye(4), rgb_intrinsics
    specularity = None
    if any(o.specularity for o in objects):
        table = np.array([o.specularity for o in objects] + [0.0], dtype=np.float32)
        specularity = table[labels]  # label -1 (no object) picks the trailing 0
    projector_depth = None
    if sensor.device.baseline_m > 0 and _uses(sensor, "ir_shadow"):
        depth_from_projector = np.eye(4)
        depth_from_projector[0, 3] = sensor.device.projector_x_m
        renderer.set_view(k, pose @ rgb_from_depth @ depth_from_projector)
        projector_depth = renderer.labels_and_depth()[1]
    return _DepthInputs(k, rgb_from_depth, depth, albedo, specularity, projector_depth)


def depth_chain_sensor(sensor: SensorConfig) -> SensorConfig:
    """The sensor whose depth chain runs on the rendered depth: with ``native_resolution`` off
    the depth camera is the colour camera, a device built on it, so its disparity takes that
    camera's focal length (``DepthDevice.disparity_focal_px`` None) as well as its pixels."""
    if _uses(sensor, "native_resolution") or sensor.device.disparity_focal_px is None:
        return sensor
    return replace(sensor, device=replace(sensor.device, disparity_focal_px=None))


def _register(depth: np.ndarray, inputs: _DepthInputs, sensor: SensorConfig,
              rgb_intrinsics: Intrinsics) -> np.ndarray:
    """Depth registered to the colour camera through the extrinsic the device believes."""
    if not _uses(sensor, "native_resolution"):
        return depth
    return register_to_colour(depth, inputs.intrinsics, inputs.rgb_from_depth, sensor,
                              rgb_intrinsics)


def register_to_colour(depth: np.ndarray, depth_intrinsics: Intrinsics,
                       rgb_from_depth: np.ndarray, sensor: SensorConfig,
                       rgb_intrinsics: Intrinsics) -> np.ndarray:
    """``sensor``'s depth camera image (h, w) registered to its colour camera, (H, W)
    float32 metres: by the device's method (``sensor.device.registration``), through the
    extrinsic ``rgb_from_depth`` as the device believes it (perturbed by the
    ``registration_error`` stage when that is on)."""
    believed = rgb_from_depth
    if _uses(sensor, "registration_error"):
        p = sensor.stage("registration_error").params
        believed = perturbed_extrinsic(believed, p.get("translation_m", (0, 0, 0)),
                                       p.get("rotation_deg", (0, 0, 0)))
    return register_depth(depth, depth_intrinsics, rgb_intrinsics, believed,
                          method=sensor.device.registration)


@dataclass(frozen=True, eq=False)
class IdealView:
    """The ideal passes of one view that a sensor's chains start from (no noise, no device
    processing): what :func:`sensor_frame` turns into a frame, so that the chains can run
    again with other stage parameters without rendering again.

    Valid for sensors with the same cameras, geometry stages and device as the one it was
    rendered for (stage parameters of the depth and colour chains may differ).

    Attributes
    ----------
    pose : (4, 4) float
        World-from-camera pose of the colour camera.
    rgb_intrinsics : Intrinsics
    lit, albedo : (H, W, 3) uint8
        Lit colour (gamma 2.2, at 1 / LIT_HEADROOM of the light) and flat albedo (sRGB).
    labels : (H, W) int
        Object index per pixel, -1 for none.
    depth_ideal : (H, W) float, metres
        Depth of the colour camera.
    masks : (N, H, W) bool or None
        Full silhouettes (None: not rendered).
    depth_inputs : _DepthInputs
    obj_ids, object_keys : tuple
    camera_from_object : (N, 4, 4) float
    lighting : str
    timings : dict
        Seconds of ``render_rgb_camera`` and ``render_depth_camera``.
    """

    pose: np.ndarray
    rgb_intrinsics: Intrinsics
    lit: np.ndarray
    albedo: np.ndarray
    labels: np.ndarray
    depth_ideal: np.ndarray
    masks: np.ndarray | None
    depth_inputs: _DepthInputs
    obj_ids: tuple
    object_keys: tuple
    camera_from_object: np.ndarray
    lighting: str
    timings: dict


def render_ideal(renderer: SceneRenderer, world_from_camera: np.ndarray, sensor: SensorConfig,
                 rgb_intrinsics: Intrinsics | None = None, full_masks: bool = True) -> IdealView:
    """The ideal passes of one view for ``sensor`` (parameters as :func:`render_frame`)."""
    t: dict[str, float] = {}
    k_rgb = rgb_intrinsics or sensor.rgb_intrinsics
    pose = np.asarray(world_from_camera, dtype=float)
    objects = renderer.scene.objects

    start = time.perf_counter()
    renderer.set_view(k_rgb, pose)
    lit, albedo = renderer.colour(), renderer.albedo()
    labels, depth_ideal = renderer.labels_and_depth()
    masks = renderer.full_masks() if full_masks else None
    t["render_rgb_camera"] = time.perf_counter() - start
    start = time.perf_counter()
    inputs = _depth_inputs(renderer, pose, sensor, (albedo, labels, depth_ideal), k_rgb)
    t["render_depth_camera"] = time.perf_counter() - start
    camera_from_world = invert(pose)
    poses = np.stack([camera_from_world @ o.world_from_object for o in objects]) if objects else \
        np.zeros((0, 4, 4))
    return IdealView(pose, k_rgb, lit, albedo, labels, depth_ideal, masks, inputs,
                     tuple(o.obj_id for o in objects), tuple(o.key for o in objects), poses,
                     renderer.lighting.name, t)


def sensor_frame(ideal: IdealView, sensor: SensorConfig, seed: int, view_index: int = 0,
                 name: str = "", timings: dict[str, float] | None = None) -> Frame:
    """Run ``sensor``'s depth and colour chains and its registration on ideal passes
    (:func:`render_ideal`); parameters and timings as :func:`render_frame`."""
    t = timings if timings is not None else {}
    t.update(ideal.timings)
    inputs, albedo, labels = ideal.depth_inputs, ideal.albedo, ideal.labels
    stage_t: dict[str, float] = {}
    depth = simulate_depth(inputs.depth, inputs.intrinsics, depth_chain_sensor(sensor), seed,
                           view_index, ir_reflectance=near_infrared_reflectance(inputs.ir_albedo),
                           specularity=inputs.specularity,
                           projector_depth=inputs.projector_depth, timings=stage_t)
    rgb = simulate_colour(albedo, shading_from_passes(ideal.lit, albedo), sensor, seed, view_index,
                          timings=stage_t)
    t.update({f"stage_{k}": v for k, v in stage_t.items()})
    start = time.perf_counter()
    registered = _register(depth, inputs, sensor, ideal.rgb_intrinsics)
    t["registration"] = time.perf_counter() - start

    n = len(ideal.obj_ids)
    visib = np.stack([labels == i for i in range(n)]) if n else np.zeros((0,) + labels.shape, bool)
    masks = visib if ideal.masks is None else ideal.masks
    return Frame(
        rgb=rgb, depth=depth, rgb_intrinsics=ideal.rgb_intrinsics, depth_intrinsics=inputs.intrinsics,
        world_from_camera=ideal.pose, rgb_from_depth=inputs.rgb_from_depth,
        depth_registered=registered, obj_ids=ideal.obj_ids,
        object_keys=ideal.object_keys, camera_from_object=ideal.camera_from_object,
        masks=masks, masks_visib=visib & masks, depth_ideal=ideal.depth_ideal,
        metadata={"seed": int(seed), "view_index": int(view_index), "view": name,
                  "sensor": sensor.name, "switches": sensor.switches(),
                  "lighting": ideal.lighting, "full_masks": ideal.masks is not None})


def render_frame(renderer: SceneRenderer, world_from_camera: np.ndarray, sensor: SensorConfig,
                 seed: int, view_index: int = 0, rgb_intrinsics: Intrinsics | None = None,
                 name: str = "", timings: dict[str, float] | None = None,
                 full_masks: bool = True) -> Frame:
    """Render one view through ``sensor``: :func:`render_ideal`, then :func:`sensor_frame`.

    Parameters
    ----------
    renderer : SceneRenderer
        Holds the scene (reused across views).
    world_from_camera : (4, 4) float
        Pose of the colour camera.
    sensor : SensorConfig
    seed : int
        Frame seed; ``view_index`` gives each view its own noise.
    rgb_intrinsics : Intrinsics, optional
        Default: the sensor's colour camera.
    timings : dict, optional
        Filled with seconds per pass (``render_rgb_camera``, ``render_depth_camera``,
        ``registration``) and per stage (``stage_<name>``).
    full_masks : bool
        Render each object's full silhouette (one pass per object). False: the frame's
        ``masks`` are its visible masks, for callers that never look past occlusion (one
        object alone, whose only occluders are the scene's own surfaces); its metadata says
        ``"full_masks": false``.
    """
    ideal = render_ideal(renderer, world_from_camera, sensor, rgb_intrinsics, full_masks)
    return sensor_frame(ideal, sensor, seed, view_index, name, timings)


def render_views(settled, catalogue, cameras: list[Camera], sensor: str | SensorConfig = "kinect_v1",
                 seed: int = 0, out_dir: str | Path | None = None, split: str = "test",
                 scene_id: int = 0, lighting: str | Lighting | None = None,
                 use_camera_intrinsics: bool = False, props: tuple = ()) -> list[Frame]:
    """Render every view of a settled scene through a sensor; optionally write the BOP scene
    and ``preview.png``.

    Parameters
    ----------
    settled : sim.scene.SettledScene
    catalogue : sim.catalogue.Catalogue
    cameras : list of sim.camera.Camera
        Colour-camera poses in the world (table) frame.
    sensor : str or SensorConfig
        ``ycb_rig``, ``kinect_v1``, ``kinect_v2`` or ``xtion`` (or a configured sensor).
    seed : int
        Frame seed (recorded in each frame's metadata).
    out_dir : path, optional
        BOP dataset root: writes ``<out_dir>/<split>/<scene_id:06d>/...``,
        ``<out_dir>/models/models_info.json`` and ``<out_dir>/<split>/<scene_id:06d>/
        preview.png``.
    lighting : str or Lighting, optional
        Default per sensor (:data:`DEFAULT_LIGHTING`).
    use_camera_intrinsics : bool
        Render with each camera's own intrinsics instead of the sensor's colour camera.
    props : tuple of RenderObject
        Extra meshes drawn without ground truth, e.g.
        ``render.colour.checker.checker_prop(pose)`` (a ColorChecker).

    Returns
    -------
    list of Frame
    """
    sensor = get_sensor(sensor)
    if not cameras:
        raise ValueError("cameras must hold at least one camera, got none")
    light = get_lighting(lighting or DEFAULT_LIGHTING.get(sensor.name, "studio"))
    scene = scene_from_settled(settled, catalogue, lighting=light, props=tuple(props))
    frames = []
    with SceneRenderer(scene, sensor.rgb_intrinsics.width, sensor.rgb_intrinsics.height) as r:
        for i, cam in enumerate(cameras):
            frames.append(render_frame(r, cam.pose, sensor, seed, i,
                                       cam.intrinsics if use_camera_intrinsics else None,
                                       name=cam.name))
            log.info("rendered view %d/%d (%s)", i + 1, len(cameras), cam.name)
    if out_dir is not None:
        scene_dir = write_bop_scene(frames, out_dir, split=split, scene_id=scene_id,
                                    depth_scale=sensor.depth_scale,
                                    models=models_info(scene.objects))
        write_preview(frames, scene_dir / "preview.png")
    return frames


def render_sensor_scene(settled, catalogue, sensor: str, views: int, seed: int,
                        out_dir: str | Path, split: str = "test", scene_id: int = 0) -> Path:
    """What ``ycbgap scene --sensor S --views V --out DIR`` does: render ``views`` rig views
    of a settled scene through ``sensor`` (:func:`render.cameras.default_cameras`: the
    turntable for ``ycb_rig``, tripod placements drawn from ``seed`` for the Kinects), write
    the BOP scene under ``out_dir`` and its ``preview.png``; returns the scene folder."""
    cameras = default_cameras(sensor, views, seed)
    render_views(settled, catalogue, cameras, sensor=sensor, seed=seed, out_dir=out_dir,
                 split=split, scene_id=scene_id)
    return scene_path(out_dir, split, scene_id)
