"""What a depth chain needs besides the depth, derived from one depth image: the depth
camera's and the projector's views of the surfaces it shows.

A renderer gives the depth (IR) camera its own render and the projector its own depth
(:func:`render.views.render_ideal`); from a depth image alone both come from a forward warp
of its points, with a z-buffer (:func:`warp_depth`, a compiled form of
:func:`render.registration.register_depth`'s ``software`` method that carries per-pixel
values along). What the input camera does not see stays unknown: the warped views are empty
where the new viewpoint looks behind an edge, and surfaces hidden from the input camera cast
no projector shadow.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from sim.camera import Intrinsics


def warp_depth(depth: np.ndarray, source: Intrinsics, target: Intrinsics,
               target_from_source: np.ndarray,
               values: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """The surfaces of ``depth`` as a camera ``target`` at another pose sees them.

    Every valid pixel's point is moved into the target camera and written, with its z along
    the target's axis, to the target pixels its footprint covers (``ceil(r) x ceil(r)``
    sub-samples for a focal length ratio ``r`` = target over source, rounded to the nearest
    pixel; one pixel for ``r <= 1``); the nearest point wins. The same warp as
    :func:`render.registration.register_depth` with ``method="software"``, compiled into one
    pass (its pixels equal but for rounding where two points tie in the z-buffer).

    Parameters
    ----------
    depth : (H, W) float, metres (0 = none)
        In the ``source`` camera.
    source, target : Intrinsics
    target_from_source : (4, 4) float
        Pose of the source camera in the target camera's frame (metres, OpenCV axes).
    values : (C, H, W) float, optional
        Per-pixel values carried with each point (a reflectance, a specularity): the target
        pixel gets the values of the point that wins its z-buffer.

    Returns
    -------
    depth : (target.height, target.width) float32, metres, 0 = none
    values : (C, target.height, target.width) float32 or None
        0 where the depth is 0.
    """
    depth = np.ascontiguousarray(depth, dtype=np.float32)
    if depth.shape != (source.height, source.width):
        raise ValueError(f"depth has shape {depth.shape}, the source intrinsics describe "
                         f"{(source.height, source.width)}")
    pose = np.asarray(target_from_source, dtype=np.float64)
    if pose.shape != (4, 4):
        raise ValueError(f"target_from_source must be 4x4, got {pose.shape}")
    carried = np.zeros((0,) + depth.shape, np.float32) if values is None else \
        np.ascontiguousarray(values, dtype=np.float32)
    if carried.ndim != 3 or carried.shape[1:] != depth.shape:
        raise ValueError(f"values must have shape (C, {depth.shape[0]}, {depth.shape[1]}), "
                         f"got {carried.shape}")
    ratio = max(target.fx / source.fx, target.fy / source.fy)
    n = max(1, math.ceil(ratio))
    offsets = ((np.arange(n, dtype=np.float32) + 0.5) / n - 0.5) * np.float32(ratio)
    if n == 1:
        offsets = np.zeros(1, np.float32)
    src = np.array([source.fx, source.fy, source.cx, source.cy], np.float32)
    dst = np.array([target.fx, target.fy, target.cx, target.cy], np.float32)
    out, out_values = _warp(depth, carried, src, dst, pose[:3, :3].astype(np.float32),
                            pose[:3, 3].astype(np.float32), offsets, target.height, target.width)
    return out, (out_values if values is not None else None)


@numba.njit(cache=True, nogil=True)
def _warp(depth, values, src, dst, r, t, offsets, height, width):
    """The z-buffer of :func:`warp_depth` in one pass over the pixels (float32, with
    reciprocals where :func:`render.registration._project` divides, and halves rounded up:
    five times faster, the same pixels but for rounding at z-buffer ties)."""
    h, w = depth.shape
    c = values.shape[0]
    out = np.full((height, width), np.inf, dtype=np.float32)
    out_values = np.zeros((c, height, width), dtype=np.float32)
    n = offsets.shape[0]
    one, half, eps = np.float32(1.0), np.float32(0.5), np.float32(1e-6)
    inv_fx, inv_fy, cx, cy = one / src[0], one / src[1], src[2], src[3]
    gx, gy, ex, ey = dst[0], dst[1], dst[2], dst[3]
    r00, r01, r02, r10, r11, r12 = r[0, 0], r[0, 1], r[0, 2], r[1, 0], r[1, 1], r[1, 2]
    r20, r21, r22, t0, t1, t2 = r[2, 0], r[2, 1], r[2, 2], t[0], t[1], t[2]
    for i in range(h):
        ray_y = (np.float32(i) - cy) * inv_fy
        for j in range(w):
            z = depth[i, j]
            if not z > 0:
                continue
            x = (np.float32(j) - cx) * inv_fx * z
            y = ray_y * z
            zr = r20 * x + r21 * y + r22 * z + t2
            if not zr > eps:
                continue
            inv_z = one / zr
            u = gx * (r00 * x + r01 * y + r02 * z + t0) * inv_z + ex
            v = gy * (r10 * x + r11 * y + r12 * z + t1) * inv_z + ey
            for a in range(n):
                vv = int(np.floor(v + offsets[a] + half))
                if vv < 0 or vv >= height:
                    continue
                for b in range(n):
                    uu = int(np.floor(u + offsets[b] + half))
                    if uu < 0 or uu >= width or not zr < out[vv, uu]:
                        continue
                    out[vv, uu] = zr
                    for k in range(c):
                        out_values[k, vv, uu] = values[k, i, j]
    for i in range(height):
        for j in range(width):
            if out[i, j] == np.inf:
                out[i, j] = 0.0
    return out, out_values


def translation(x: float, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    """(4, 4) float64 pose of a pure translation, metres."""
    pose = np.eye(4)
    pose[:3, 3] = (x, y, z)
    return pose


def depth_camera_view(depth: np.ndarray, camera: Intrinsics, depth_camera: Intrinsics,
                      camera_from_depth: np.ndarray,
                      values: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """The depth camera's ideal depth (and ``values``) from the depth of another camera.

    Parameters
    ----------
    depth : (H, W) float, metres (0 = none), of ``camera``
    camera, depth_camera : Intrinsics
    camera_from_depth : (4, 4) float
        Pose of the depth camera in ``camera``'s frame (a sensor's ``depth_from_rgb``).
    values : (C, H, W) float, optional
        Carried along (:func:`warp_depth`).

    Returns
    -------
    (h, w) float32 metres and (C, h, w) float32 or None, on ``depth_camera``'s grid: empty
    where it looks behind an edge ``camera`` saw.
    """
    return warp_depth(depth, camera, depth_camera, np.linalg.inv(camera_from_depth), values)


def projector_depth(depth: np.ndarray, camera: Intrinsics, depth_camera: Intrinsics,
                    camera_from_depth: np.ndarray, projector_x_m: float) -> np.ndarray:
    """Depth as the projector sees it, for :func:`render.depth.ir_shadow.ir_shadow`.

    The projector is the depth camera moved by ``projector_x_m`` along its x axis, with the
    depth camera's intrinsics (as :func:`render.views.render_ideal` renders it); its depth
    comes from ``depth`` forward-warped there (:func:`warp_depth`), so that occluders the
    depth camera does not see but ``camera`` does still cast their shadow. Pixels the
    projector sees that ``camera`` does not are 0 (lit: no occluder known).

    Parameters
    ----------
    depth : (H, W) float, metres (0 = none), of ``camera``
    camera, depth_camera : Intrinsics
    camera_from_depth : (4, 4) float
        Pose of the depth camera in ``camera``'s frame (identity when they are one).
    projector_x_m : float
        :attr:`render.depth.state.DepthDevice.projector_x_m`.

    Returns
    -------
    (h, w) float32, metres, on ``depth_camera``'s grid
    """
    camera_from_projector = np.asarray(camera_from_depth, float) @ translation(projector_x_m)
    return warp_depth(depth, camera, depth_camera, np.linalg.inv(camera_from_projector))[0]
