"""The Kinect v1 depth chain applied to a depth image on disk, for comparison with other
noise simulators on the same input."""

from __future__ import annotations

import os

import imageio.v3 as iio
import numpy as np

from render.bop import to_uint16_mm
from render.intrinsics import as_intrinsics
from render.registration import register_depth
from render.sensors import get_sensor, simulate_depth
from sim.camera import Intrinsics


def kinect_v1_depth_chain(depth_png: str | os.PathLike | np.ndarray,
                          intrinsics: Intrinsics | np.ndarray,
                          seed: int, depth_scale: float = 1.0,
                          switches: dict[str, bool] | None = None,
                          registered: bool = False) -> np.ndarray:
    """Apply the KinectV1 depth stages to an ideal depth image.

    Parameters
    ----------
    depth_png : path or (H, W) uint16 array
        Ideal depth, uint16, ``value * depth_scale`` millimetres, 0 = none (a BOP depth PNG).
    intrinsics : Intrinsics or (3, 3) array
        Of that depth image (its size must match), or its 3x3 matrix ``K`` in pixels
        (:func:`render.intrinsics.as_intrinsics`): the depth (IR) camera's, or with
        ``registered`` the colour camera's the image is registered to.
    seed : int
    depth_scale : float
        Millimetres per stored unit.
    switches : dict, optional
        Stage name to on/off, e.g. ``{"dot_pattern_filter": False}``.
    registered : bool
        The image is registered to a colour camera (a BOP frame, a TUM/OpenNI frame): it is
        first seen from the Kinect v1's own depth camera (its intrinsics and its offset from
        the colour camera, :func:`render.sensors.kinect_v1`), the chain runs there, and the
        result is registered back as the device does (PS1080: the IR camera's depth values,
        so the disparity levels keep C = f b / s = 348, and its shadows narrowed by the
        colour camera's offset towards the projector; :mod:`render.registration`).

    Returns
    -------
    (H, W) uint16, millimetres, 0 = no data, on the input's pixel grid

    Notes
    -----
    The dark- and specular-surface dropouts need a reflectance, which a depth PNG lacks: they
    are skipped. The chain's own camera constants (baseline, disparity step) are the Kinect
    v1's; without ``registered``, the focal length is the given one. A registered input lacks
    what its colour camera did not see, so the depth camera's view of it has small holes
    where the depth camera looks behind an edge; they lie in the projector's shadow, which
    the chain empties anyway.
    """
    if isinstance(depth_png, np.ndarray):
        raw = depth_png
    else:
        raw = iio.imread(os.fspath(depth_png))
    if raw.ndim != 2 or raw.dtype != np.uint16:
        raise ValueError(f"depth_png must be a single-channel uint16 image, got {raw.dtype} "
                         f"with shape {raw.shape}")
    intrinsics = as_intrinsics(intrinsics, raw.shape[1], raw.shape[0], "intrinsics")
    sensor = get_sensor("kinect_v1")
    if switches:
        sensor = sensor.switch(**switches)
    if raw.shape != (intrinsics.height, intrinsics.width):
        raise ValueError(f"depth_png has shape {raw.shape}, the intrinsics describe "
                         f"{(intrinsics.height, intrinsics.width)}")
    depth_m = raw.astype(np.float32) * np.float32(depth_scale / 1000.0)
    if not registered:
        return to_uint16_mm(simulate_depth(depth_m, intrinsics, sensor, seed), 1.0)
    k_ir = sensor.depth_intrinsics
    rgb_from_ir = np.asarray(sensor.depth_from_rgb, dtype=float)
    ir_view = register_depth(depth_m, intrinsics, k_ir, np.linalg.inv(rgb_from_ir))
    noisy = simulate_depth(ir_view, k_ir, sensor, seed)
    out = register_depth(noisy, k_ir, intrinsics, rgb_from_ir, method=sensor.device.registration)
    return to_uint16_mm(out, 1.0)
