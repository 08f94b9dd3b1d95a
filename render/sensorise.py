"""A sensor's depth and colour chains on RGB-D frames ycbgap did not render: plain arrays in,
the sensor's frame out (:func:`sensorise`).

The native path (:func:`render.views.sensor_frame`) starts from passes only a renderer
gives: the depth camera's own render, the projector's depth, the albedo apart from the
shading, a near-infrared reflectance and a specularity per object. From one RGB-D frame
they are derived where the frame tells them and stated as assumptions where it does not
(each recorded in :attr:`SensorisedFrame.metadata` under ``"assumptions"``):

- ``colour_camera``: the input camera is the sensor's colour camera. The output lies on the
  input's pixel grid with the input's ``K``; the sensor's own colour intrinsics are not
  imposed.
- ``depth_camera``: with the sensor's ``native_resolution`` stage on, its depth camera (its
  intrinsics, at ``depth_from_rgb`` from the colour camera) sees the input's surfaces
  (:func:`render.depth.derive.depth_camera_view`); the chain runs there and the result is
  registered back as the device does (:func:`render.views.register_to_colour`). What the
  input camera did not see is empty in that view: thin holes beside edges, mostly inside
  the projector's shadow, which the chain empties anyway. Off, the chain runs on the
  input's grid, on a device built on the input camera (its disparity steps take the
  input's focal length, :func:`render.views.depth_chain_sensor`).
- ``projector_depth``: the input's depth forward-warped into the projector
  (:func:`render.depth.derive.projector_depth`): surfaces hidden from the input camera cast
  no shadow (``projector="rows"``: the depth camera's own view instead, cheaper).
- ``normals``: the incidence angles come from the depth (:attr:`render.depth.state.
  DepthState.theta`), as on the native path.
- ``ir_reflectance``: from the colour image by :func:`render.views.near_infrared_reflectance`,
  with the image standing in for the albedo: shading is folded in, so shadowed surfaces
  read darker than they are and lose more depth to the dark-surface dropout. ``None``
  skips that dropout; an (H, W) array gives the reflectance.
- ``specularity``: unknown, the specular dropout skipped, unless given (one value, one per
  mask, or an (H, W) array).
- ``colour_input``: the colour image is the scene's lit radiance under the reference
  illuminant (D65) seen by an ideal sRGB camera: its decoded values are the albedo under
  unit shading (:class:`render.colour.state.ColourState`), which the sensor's illuminant,
  camera response, exposure, white balance, noise, mosaic, colour matrix, tone curve and
  JPEG stages then act on. What one image cannot give back: the light it was taken under
  (a cast already in the image is kept and the sensor's illuminant adds its own), the
  radiance above white (clipped highlights stay clipped; a linear input may exceed 1), the
  surfaces' spectra (recovered from RGB as on the native path), and whatever noise, blur
  or compression the image already holds.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from render.colour.pipeline import simulate_colour
from render.colour.srgb import srgb_decode, srgb_encode
from render.depth.derive import depth_camera_and_projector_views, depth_camera_view, projector_depth
from render.intrinsics import as_intrinsics
from render.sensors import STAGE_PARAMS, SensorConfig, get_sensor, simulate_depth
from render.views import depth_chain_sensor, near_infrared_reflectance, register_to_colour
from sim.camera import Intrinsics

#: The colour spaces an input colour image may be in.
COLOUR_SPACES = ("srgb", "linear")
#: Where the projector's depth for the IR shadow may come from (see :func:`sensorise`).
PROJECTOR_DEPTHS = ("warp", "rows")


@dataclass(frozen=True, eq=False)
class SensorisedFrame:
    """One frame as the sensor would have given it (arrays read-only).

    Attributes
    ----------
    rgb : (H, W, 3) uint8 or None
        The sensor's colour image (None when no colour was given).
    depth_m : (H, W) float32, metres, 0 = no data
        The sensor's depth, registered to the colour camera (the input's grid).
    valid : (H, W) bool
        Where ``depth_m`` holds data.
    K : (3, 3) float64
        Camera matrix of ``rgb`` and ``depth_m`` (the input's).
    width, height : int
    depth_scale : float
        The sensor's depth unit for storage, millimetres per stored integer (BOP
        ``depth_scale``: 1.0 for millimetres, 0.1 for YCB-Video's Xtion).
    metadata : dict
        JSON-serialisable: ``seed``, ``view_index``, ``sensor``, ``switches``,
        ``colour_space``, ``depth_camera`` (``native`` or ``input``), ``registration`` (the
        device's method, None on the input's grid), ``assumptions`` (name to what was
        assumed, in words; see :mod:`render.sensorise`).
    """

    rgb: np.ndarray | None
    depth_m: np.ndarray
    valid: np.ndarray
    K: np.ndarray  # noqa: N815  (the standard name)
    width: int
    height: int
    depth_scale: float
    metadata: dict[str, Any]

    def __post_init__(self) -> None:
        for name in ("rgb", "depth_m", "valid", "K"):
            value = getattr(self, name)
            if value is not None:
                value = np.array(value)
                value.setflags(write=False)
                object.__setattr__(self, name, value)


def sensorise(rgb: np.ndarray | None, depth: np.ndarray, K: np.ndarray,  # noqa: N803
              sensor: str | SensorConfig, seed: int, *, masks: np.ndarray | None = None,
              colour_space: str = "srgb", ir_reflectance: str | np.ndarray | None = "colour",
              specularity: float | np.ndarray | None = None, projector: str = "warp",
              view_index: int = 0,
              timings: dict[str, float] | None = None,
              clock: Callable[[], float] = time.perf_counter) -> SensorisedFrame:
    """Run ``sensor``'s depth and colour chains on one RGB-D frame.

    Parameters
    ----------
    rgb : (H, W, 3) array or None
        The colour image: uint8 codes or floats in [0, 1] for ``colour_space="srgb"``, floats
        for ``"linear"`` (1 = a white surface under the full light; above 1 allowed). None:
        depth only (no colour chain, no near-infrared reflectance).
    depth : (H, W) float, metres
        Ideal depth of the same camera, z along its axis; 0, NaN, inf or negative = none.
    K : (3, 3) array or Intrinsics
        The camera's matrix in pixels, as :mod:`recognition` takes it
        (:func:`render.intrinsics.as_intrinsics`).
    sensor : str or SensorConfig
        ``kinect_v1``, ``xtion``, ``kinect_v2``, ``ycb_rig`` (:data:`render.sensors.SENSORS`)
        or a configured sensor (stages switched, parameters set).
    seed : int
        Frame seed (non-negative); with ``view_index``, the noise streams, as on the native
        path (:func:`render.views.sensor_frame`). The same inputs and seed give the same bytes.
    masks : (N, H, W) bool or integer, optional
        Object masks (one (H, W) mask is one object; non-zero = inside): checked against the
        frame's size; they carry a specularity per object.
    colour_space : {"srgb", "linear"}
        What ``rgb`` holds.
    ir_reflectance : "colour", (H, W) float in [0, 1] or None
        Near-infrared reflectance for the dark-surface dropout: ``"colour"`` derives it from
        ``rgb`` (shading folded in, see :mod:`render.sensorise`; none without ``rgb``), an
        array gives it, None skips that dropout.
    specularity : float, (N,) floats, (H, W) floats in [0, 1], or None
        For the specular dropout: one value for every surface, one per mask (the rest 0),
        or per pixel; None (unknown) skips that dropout.
    projector : {"warp", "rows"}
        Where the IR shadow's projector depth comes from: ``"warp"`` the input's depth
        forward-warped into the projector (:func:`render.depth.derive.projector_depth`),
        ``"rows"`` the depth camera's own view, a z-buffer along its rows
        (:func:`render.depth.ir_shadow.projector_shadow`: a few milliseconds less per
        640x480 frame; it misses the occluders only the input camera sees and, rounding the
        shadow's edges to the depth camera's pixels, agrees less with a render's shadow).
    view_index : int
        Further key of the noise streams (a frame's index in a sequence).
    timings : dict, optional
        Filled with seconds: ``derive`` (the depth camera's and projector's views),
        ``depth_chain``, ``registration``, ``colour_chain``, measured by ``clock``.

    Returns
    -------
    SensorisedFrame

    Raises
    ------
    ValueError, TypeError
        One line naming the parameter: an unknown sensor or colour space, a ``K`` that is not
        a 3x3 camera matrix, sizes of ``rgb``, ``masks``, ``ir_reflectance`` or
        ``specularity`` other than ``depth``'s, a depth that is not float metres, with no
        valid pixel, or with every valid pixel outside the sensor's range.
    """
    sensor = _check_sensor(sensor)
    if projector not in PROJECTOR_DEPTHS:
        raise ValueError(f"projector must be one of {list(PROJECTOR_DEPTHS)}, got {projector!r}")
    seed, view_index = _check_index(seed, "seed"), _check_index(view_index, "view_index")
    depth = _check_depth(depth)
    h, w = depth.shape
    camera = as_intrinsics(K, w, h, "K")
    if (camera.height, camera.width) != (h, w):
        raise ValueError(f"K describes a {camera.width}x{camera.height} image, depth is {w}x{h}")
    _check_range(depth, sensor)
    masks = _check_masks(masks, (h, w))
    albedo, shading = _colour_inputs(rgb, colour_space, (h, w))
    t = timings if timings is not None else {}
    assumptions = {"colour_camera": "the input camera is the sensor's colour camera: the "
                                    "output on its pixel grid, with its K"}

    nir = _ir_reflectance(ir_reflectance, albedo, (h, w), assumptions)
    spec = _specularity(specularity, masks, (h, w), assumptions)
    depth_m, depth_meta = _depth_chain(depth, camera, sensor, seed, view_index, nir, spec,
                                       projector, t, clock)
    assumptions.update(depth_meta)
    native = _enabled(sensor, "native_resolution")

    out_rgb = None
    if albedo is not None:
        start = clock()
        out_rgb = simulate_colour(albedo, shading, sensor, seed, view_index)
        t["colour_chain"] = clock() - start
        assumptions["colour_input"] = (f"the {colour_space} image is the lit radiance under "
                                       f"D65 (albedo under unit shading)")
    metadata = {"seed": seed, "view_index": view_index, "sensor": sensor.name,
                "switches": sensor.switches(), "colour_space": colour_space if
                albedo is not None else None, "assumptions": assumptions,
                "depth_camera": "native" if native else "input",
                "registration": sensor.device.registration if native else None}
    return SensorisedFrame(rgb=out_rgb, depth_m=depth_m, valid=depth_m > 0, K=camera.K,
                           width=w, height=h, depth_scale=float(sensor.depth_scale),
                           metadata=metadata)


def _depth_chain(depth: np.ndarray, camera: Intrinsics, sensor: SensorConfig, seed: int,
                 view_index: int, nir: np.ndarray | None, spec: np.ndarray | None,
                 projector: str, t: dict[str, float], clock: Callable[[], float]):
    """The depth chain in the depth camera the sensor uses, registered back: (H, W) float32
    metres and the assumptions made."""
    native = _enabled(sensor, "native_resolution")
    meta: dict[str, Any] = {
        "depth_camera": ("native: the sensor's depth camera sees the input's surfaces, empty "
                         "where the input did not see" if native else
                         "input: the chain runs on the input's grid"),
        "normals": "incidence angles from the depth"}
    start = clock()
    shadow = sensor.device.baseline_m > 0 and _enabled(sensor, "ir_shadow")
    carried = [a for a in (nir, spec) if a is not None]
    values = np.stack(carried) if carried else None
    proj = None
    warp_projector = shadow and projector == "warp"
    if native:
        k_depth = sensor.depth_intrinsics
        rgb_from_depth = np.asarray(sensor.depth_from_rgb, dtype=float)
        if warp_projector:  # both views in one pass
            view, values, proj = depth_camera_and_projector_views(
                depth, camera, k_depth, rgb_from_depth, sensor.device.projector_x_m, values)
        else:
            view, values = depth_camera_view(depth, camera, k_depth, rgb_from_depth, values)
        it = iter(values if values is not None else ())
        nir = next(it) if nir is not None else None
        spec = next(it) if spec is not None else None
    else:
        k_depth, rgb_from_depth, view = camera, np.eye(4), depth
        if warp_projector:
            proj = projector_depth(depth, camera, k_depth, rgb_from_depth,
                                   sensor.device.projector_x_m)
    if warp_projector:
        meta["projector_depth"] = ("forward-warped from the input depth: surfaces hidden "
                                   "from the input cast no shadow")
    elif shadow:
        meta["projector_depth"] = ("the depth camera's view along its rows: surfaces hidden "
                                   "from the depth camera cast no shadow")
    t["derive"] = clock() - start
    start = clock()
    out = simulate_depth(view, k_depth, depth_chain_sensor(sensor), seed, view_index, ir_reflectance=nir,
                         specularity=spec, projector_depth=proj)
    t["depth_chain"] = clock() - start
    if native:
        start = clock()
        out = register_to_colour(out, k_depth, rgb_from_depth, sensor, camera)
        t["registration"] = clock() - start
    return np.ascontiguousarray(out, dtype=np.float32), meta


def _enabled(sensor: SensorConfig, name: str) -> bool:
    groups = (sensor.geometry, sensor.depth_stages)
    return any(s.name == name and s.enabled for group in groups for s in group)


def _check_sensor(sensor) -> SensorConfig:
    if not isinstance(sensor, (str, SensorConfig)):
        raise TypeError(f"sensor must be a sensor name or a SensorConfig, got "
                        f"{type(sensor).__name__}")
    return get_sensor(sensor)


def _check_index(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be a non-negative integer, got {type(value).__name__}")
    if value < 0:
        raise ValueError(f"{name} must be a non-negative integer, got {value}")
    return int(value)


def _check_depth(depth) -> np.ndarray:
    if not isinstance(depth, np.ndarray):
        raise TypeError(f"depth must be an (H, W) numpy array of metres, got "
                        f"{type(depth).__name__}")
    if depth.ndim != 2:
        raise ValueError(f"depth must be an (H, W) array, got shape {depth.shape}")
    if not np.issubdtype(depth.dtype, np.floating):
        raise TypeError(f"depth must be float metres, got dtype {depth.dtype} (a depth PNG's "
                        f"integers: multiply by its depth_scale / 1000 first)")
    depth = depth.astype(np.float32, copy=False)
    valid = (depth > 0) & (depth < np.inf)  # NaN compares False
    if not valid.any():
        raise ValueError("depth has no valid pixel (all 0, negative, NaN or inf)")
    return np.where(valid, depth, np.float32(0.0))


def _check_range(depth: np.ndarray, sensor: SensorConfig) -> None:
    """ValueError when the sensor's range dropout would leave no pixel."""
    if not _enabled(sensor, "range_dropout"):
        return
    params = {k: v[0] for k, v in STAGE_PARAMS["range_dropout"].items()}
    params.update(sensor.stage("range_dropout").params)
    lo, hi = float(params["min_m"]), float(params["max_m"])
    z = depth[depth > 0]
    if not np.any((z >= lo) & (z <= hi)):
        raise ValueError(f"depth: every valid pixel lies outside {sensor.name}'s range "
                         f"{lo:g}-{hi:g} m (median {float(np.median(z)):.4g} m; depth must be "
                         f"in metres)")


def _check_masks(masks, shape: tuple[int, int]) -> np.ndarray | None:
    if masks is None:
        return None
    masks = np.asarray(masks)
    if masks.ndim == 2:
        masks = masks[None]
    if masks.ndim != 3 or masks.shape[1:] != shape:
        raise ValueError(f"masks must have shape (N, {shape[0]}, {shape[1]}) to match depth, "
                         f"got {masks.shape}")
    if masks.dtype.kind not in "biu":
        raise TypeError(f"masks must be bool or integer, got dtype {masks.dtype}")
    return masks > 0


def _colour_inputs(rgb, colour_space: str, shape: tuple[int, int]):
    """The colour chain's albedo (H, W, 3) uint8 sRGB and shading (H, W) float32 of an image
    (see ``colour_input`` in :mod:`render.sensorise`), or (None, None)."""
    if colour_space not in COLOUR_SPACES:
        raise ValueError(f"colour_space must be one of {list(COLOUR_SPACES)}, got "
                         f"{colour_space!r}")
    if rgb is None:
        return None, None
    if not isinstance(rgb, np.ndarray):
        raise TypeError(f"rgb must be an (H, W, 3) numpy array or None, got {type(rgb).__name__}")
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.shape[:2] != shape:
        raise ValueError(f"rgb must have shape ({shape[0]}, {shape[1]}, 3) to match depth, got "
                         f"{rgb.shape}")
    if colour_space == "srgb":
        if rgb.dtype == np.uint8:
            return np.ascontiguousarray(rgb), np.ones(shape, np.float32)
        if not np.issubdtype(rgb.dtype, np.floating):
            raise TypeError(f"rgb in sRGB must be uint8 or float in [0, 1], got dtype {rgb.dtype}")
        linear = srgb_decode(np.clip(np.nan_to_num(rgb), 0.0, 1.0))
    else:
        if not np.issubdtype(rgb.dtype, np.floating):
            raise TypeError(f"rgb in linear light must be float, got dtype {rgb.dtype}")
        linear = np.clip(np.nan_to_num(rgb.astype(np.float32), posinf=0.0), 0.0, None)
    shading = np.maximum(linear.max(axis=-1), np.float32(1.0))
    albedo = np.rint(srgb_encode(linear / shading[..., None]) * 255).astype(np.uint8)
    return albedo, shading.astype(np.float32)


def _ir_reflectance(value, albedo, shape, assumptions) -> np.ndarray | None:
    if isinstance(value, str):
        if value != "colour":
            raise ValueError(f"ir_reflectance must be 'colour', an (H, W) array or None, got "
                             f"{value!r}")
        if albedo is None:
            assumptions["ir_reflectance"] = "unknown (no colour): dark dropout skipped"
            return None
        assumptions["ir_reflectance"] = "from colour, shading folded in"
        return near_infrared_reflectance(albedo)
    if value is None:
        assumptions["ir_reflectance"] = "unknown: dark dropout skipped"
        return None
    array = np.asarray(value, dtype=np.float32)
    if array.shape != shape:
        raise ValueError(f"ir_reflectance must have shape {shape} to match depth, got "
                         f"{array.shape}")
    assumptions["ir_reflectance"] = "given"
    return np.clip(np.nan_to_num(array), 0.0, 1.0)


def _specularity(value, masks, shape, assumptions) -> np.ndarray | None:
    if value is None:
        assumptions["specularity"] = "unknown: specular dropout skipped"
        return None
    array = np.asarray(value, dtype=np.float32)
    if array.ndim == 0:
        out = np.full(shape, array, np.float32)
    elif array.ndim == 1:
        if masks is None or array.shape[0] != masks.shape[0]:
            have = "no masks" if masks is None else f"{masks.shape[0]} masks"
            raise ValueError(f"specularity with one value per mask needs as many masks, got "
                             f"{array.shape[0]} values and {have}")
        out = np.zeros(shape, np.float32)
        for mask, s in zip(masks, array, strict=True):
            out[mask] = s
    elif array.shape == shape:
        out = array
    else:
        raise ValueError(f"specularity must be a number, one per mask or of shape {shape}, "
                         f"got shape {array.shape}")
    if not np.all((out >= 0) & (out <= 1)):
        raise ValueError("specularity must lie in [0, 1]")
    assumptions["specularity"] = "given"
    return out
