"""What a depth chain needs besides the depth, derived from one depth image: the depth
camera's and the projector's views of the surfaces it shows.

A renderer gives the depth (IR) camera its own render and the projector its own depth
(:func:`render.views.render_ideal`); from a depth image alone both come from a forward warp
of its points, with a z-buffer (:func:`warp_depth`: each pixel's footprint, the depth at
each target pixel's centre from the surface's slope, per-pixel values carried along; the
nearest-point warp of :func:`render.registration.register_depth`'s ``software`` method
without the slope). What the input camera does not see stays unknown: the warped views are
empty where the new viewpoint looks behind an edge, and surfaces hidden from the input
camera cast no projector shadow.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from sim.camera import Intrinsics


def warp_depth(depth: np.ndarray, source: Intrinsics, target: Intrinsics,
               target_from_source: np.ndarray, values: np.ndarray | None = None,
               slope: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """The surfaces of ``depth`` as a camera ``target`` at another pose sees them.

    Every valid pixel's point is moved into the target camera and written, with its z along
    the target's axis, to the target pixels its footprint covers; the nearest wins. With
    ``slope``, the footprint is the pixel's own, ``r`` target pixels wide for a focal length
    ratio ``r`` = target over source (plus :data:`FOOTPRINT_MARGIN_PX` each side), and each
    pixel whose centre it covers gets the surface's depth at that centre. Without, the same
    warp as :func:`render.registration.register_depth` with ``method="software"``
    (``ceil(r) x ceil(r)`` sub-samples rounded to the nearest pixel, the point's own z),
    compiled into one pass: its pixels equal but for rounding where two points tie in the
    z-buffer.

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
    slope : bool
        Write each target pixel the depth of the surface at its own centre, from the point's
        depth and the surface's slope there (the source depth's differences to its
        neighbours, a neighbour farther than :data:`EDGE_STEP` of the depth counting as
        another surface), rather than the point's own depth, which a renderer would not
        give: the nearest point's z makes a slanted surface a staircase of sub-pixel steps
        whose normals tilt by a degree or two.

    Returns
    -------
    depth : (target.height, target.width) float32, metres, 0 = none
    values : (C, target.height, target.width) float32 or None
        0 where the depth is 0.
    """
    depth, carried, src, dst = _warp_inputs(depth, source, target, values)
    pose = _pose(target_from_source, "target_from_source")
    r, t = pose[:3, :3].astype(np.float32), pose[:3, 3].astype(np.float32)
    if slope:
        out, out_values = _warp_slope(depth, carried, src, dst, r, t, target.height, target.width,
                                      np.float32(EDGE_STEP), np.float32(FOOTPRINT_MARGIN_PX))
        out[out == np.inf] = 0.0
        return out, (out_values if values is not None else None)
    ratio = max(target.fx / source.fx, target.fy / source.fy)
    n = max(1, math.ceil(ratio))
    offsets = ((np.arange(n, dtype=np.float32) + 0.5) / n - 0.5) * np.float32(ratio)
    if n == 1:
        offsets = np.zeros(1, np.float32)
    out, out_values = _warp(depth, carried, src, dst, r, t, offsets, target.height, target.width)
    out[out == np.inf] = 0.0
    return out, (out_values if values is not None else None)


def warp_depth_pair(depth: np.ndarray, source: Intrinsics, target: Intrinsics,
                    target_from_source: np.ndarray, second_from_source: np.ndarray,
                    values: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """:func:`warp_depth` with ``slope`` into one target camera at two poses in one pass over
    the source pixels (each pixel's slopes found once): the arrays of a call per pose, in
    less time.

    Parameters
    ----------
    depth : (H, W) float, metres (0 = none), in the ``source`` camera
    source, target : Intrinsics
    target_from_source, second_from_source : (4, 4) float
        The two poses (:func:`warp_depth`).
    values : (C, H, W) float, optional
        Carried into the first pose's view only.

    Returns
    -------
    depth, second : (target.height, target.width) float32, metres, 0 = none
    values : (C, target.height, target.width) float32 or None, of the first pose's view
    """
    depth, carried, src, dst = _warp_inputs(depth, source, target, values)
    first = _pose(target_from_source, "target_from_source")
    second = _pose(second_from_source, "second_from_source")
    out, out2, out_values = _warp_slope_pair(
        depth, carried, src, dst, first[:3, :3].astype(np.float32), first[:3, 3].astype(np.float32),
        second[:3, :3].astype(np.float32), second[:3, 3].astype(np.float32), target.height,
        target.width, np.float32(EDGE_STEP), np.float32(FOOTPRINT_MARGIN_PX))
    out[out == np.inf] = 0.0
    out2[out2 == np.inf] = 0.0
    return out, out2, (out_values if values is not None else None)


def _pose(pose, name: str) -> np.ndarray:
    pose = np.asarray(pose, dtype=np.float64)
    if pose.shape != (4, 4):
        raise ValueError(f"{name} must be 4x4, got {pose.shape}")
    return pose


def _warp_inputs(depth, source: Intrinsics, target: Intrinsics, values):
    """Checked inputs of the warp kernels: float32 depth, (C, H, W) float32 values (C = 0
    when None), the source's and target's (fx, fy, cx, cy) float32."""
    depth = np.ascontiguousarray(depth, dtype=np.float32)
    if depth.shape != (source.height, source.width):
        raise ValueError(f"depth has shape {depth.shape}, the source intrinsics describe "
                         f"{(source.height, source.width)}")
    carried = np.zeros((0,) + depth.shape, np.float32) if values is None else \
        np.ascontiguousarray(values, dtype=np.float32)
    if carried.ndim != 3 or carried.shape[1:] != depth.shape:
        raise ValueError(f"values must have shape (C, {depth.shape[0]}, {depth.shape[1]}), "
                         f"got {carried.shape}")
    src = np.array([source.fx, source.fy, source.cx, source.cy], np.float32)
    dst = np.array([target.fx, target.fy, target.cx, target.cy], np.float32)
    return depth, carried, src, dst


#: How far past its own footprint (the focal length ratio, in target pixels) a point reaches
#: with ``slope``, target pixels: the footprint's stretch on a surface slanted between the two
#: viewpoints (assumption: 0.1 px covers a stretch of 20% at a focal ratio of 1, so that a
#: surface leaves no gaps).
FOOTPRINT_MARGIN_PX = 0.1

#: Largest depth difference between neighbouring pixels, relative to the depth, taken as
#: one surface by :func:`warp_depth`'s slope (assumption: 5% is a step of 1 px at 87 degrees
#: of incidence for a 525 px camera at any distance, so only occluding edges exceed it).
EDGE_STEP = 0.05


@numba.njit(cache=True, nogil=True, inline="always")
def _slope_at(depth, i, j, di, dj, z, edge):
    """Depth change per pixel at (i, j) along (di, dj): central where both neighbours lie
    on the surface (within ``edge`` times z), one-sided where one does, else 0."""
    h, w = depth.shape
    a = depth[i - di, j - dj] if i - di >= 0 and j - dj >= 0 else np.float32(0)
    b = depth[i + di, j + dj] if i + di < h and j + dj < w else np.float32(0)
    has_a = a > 0 and abs(a - z) < edge * z
    has_b = b > 0 and abs(b - z) < edge * z
    if has_a and has_b:
        return (b - a) * np.float32(0.5)
    if has_b:
        return b - z
    if has_a:
        return z - a
    return np.float32(0)


@numba.njit(cache=True, nogil=True, inline="always")
def _target(i, j, z, inv_fx, inv_fy, cx, cy, dst, r, t):
    """Target coordinates (u, v) and z of source pixel (i, j) at depth z (z <= 1e-6: behind
    the target camera)."""
    x = (np.float32(j) - cx) * inv_fx * z
    y = (np.float32(i) - cy) * inv_fy * z
    zr = r[2, 0] * x + r[2, 1] * y + r[2, 2] * z + t[2]
    if not zr > np.float32(1e-6):
        return np.float32(0), np.float32(0), np.float32(0)
    inv_z = np.float32(1) / zr
    u = dst[0] * (r[0, 0] * x + r[0, 1] * y + r[0, 2] * z + t[0]) * inv_z + dst[2]
    v = dst[1] * (r[1, 0] * x + r[1, 1] * y + r[1, 2] * z + t[1]) * inv_z + dst[3]
    return u, v, zr


@numba.njit(cache=True, nogil=True)
def _warp(depth, values, src, dst, r, t, offsets, height, width):
    """The z-buffer of :func:`warp_depth` without ``slope`` in one pass over the pixels
    (float32, with reciprocals where :func:`render.registration._project` divides, and
    halves rounded up: five times faster, the same pixels but for rounding at z-buffer
    ties). Returns the depth (inf = none) and the values."""
    h, w = depth.shape
    out = np.full((height, width), np.inf, dtype=np.float32)
    c = values.shape[0]
    out_values = np.zeros((c, height, width), dtype=np.float32)
    n = offsets.shape[0]
    one, half = np.float32(1.0), np.float32(0.5)
    inv_fx, inv_fy, cx, cy = one / src[0], one / src[1], src[2], src[3]
    for i in range(h):
        for j in range(w):
            z = depth[i, j]
            if not z > 0:
                continue
            u, v, zr = _target(i, j, z, inv_fx, inv_fy, cx, cy, dst, r, t)
            if not zr > 0:
                continue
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
    return out, out_values


@numba.njit(cache=True, nogil=True)
def _warp_slope(depth, values, src, dst, r, t, height, width, edge, margin):
    """The z-buffer of :func:`warp_depth` with ``slope`` in one pass over the source pixels.
    Returns the depth (inf = none) and the values."""
    h, w = depth.shape
    out = np.full((height, width), np.inf, dtype=np.float32)
    c = values.shape[0]
    out_values = np.zeros((c, height, width), dtype=np.float32)
    inv_fx, inv_fy, cx, cy, per_u, per_v, reach_u, reach_v = _slope_constants(src, dst, margin)
    for i in range(h):
        for j in range(w):
            z = depth[i, j]
            if not z > 0:
                continue
            u, v, zr = _target(i, j, z, inv_fx, inv_fy, cx, cy, dst, r, t)
            if not zr > 0:
                continue
            # depth change per target pixel: the source's per pixel over the focal ratio
            su = _slope_at(depth, i, j, 0, 1, z, edge) * per_u
            sv = _slope_at(depth, i, j, 1, 0, z, edge) * per_v
            _splat(out, out_values, values, i, j, u, v, zr, su, sv, reach_u, reach_v)
    return out, out_values


@numba.njit(cache=True, nogil=True)
def _warp_slope_pair(depth, values, src, dst, r, t, r2, t2, height, width, edge, margin):
    """:func:`_warp_slope` into two poses of one target camera (``r, t`` and ``r2, t2``) in
    one pass, each pixel's slopes found once; the values go to the first pose's view only.
    Returns both depths (inf = none) and the first's values."""
    h, w = depth.shape
    out = np.full((height, width), np.inf, dtype=np.float32)
    out2 = np.full((height, width), np.inf, dtype=np.float32)
    out_values = np.zeros((values.shape[0], height, width), dtype=np.float32)
    none = np.zeros((0, height, width), dtype=np.float32)
    inv_fx, inv_fy, cx, cy, per_u, per_v, reach_u, reach_v = _slope_constants(src, dst, margin)
    for i in range(h):
        for j in range(w):
            z = depth[i, j]
            if not z > 0:
                continue
            u, v, zr = _target(i, j, z, inv_fx, inv_fy, cx, cy, dst, r, t)
            u2, v2, zr2 = _target(i, j, z, inv_fx, inv_fy, cx, cy, dst, r2, t2)
            if not (zr > 0 or zr2 > 0):
                continue
            su = _slope_at(depth, i, j, 0, 1, z, edge) * per_u
            sv = _slope_at(depth, i, j, 1, 0, z, edge) * per_v
            if zr > 0:
                _splat(out, out_values, values, i, j, u, v, zr, su, sv, reach_u, reach_v)
            if zr2 > 0:
                _splat(out2, none, values, i, j, u2, v2, zr2, su, sv, reach_u, reach_v)
    return out, out2, out_values


@numba.njit(cache=True, nogil=True, inline="always")
def _slope_constants(src, dst, margin):
    """What the slope warps need of the two cameras (``src``, ``dst``: fx, fy, cx, cy): the
    source's inverse focal lengths and centre, the source pixels per target pixel along u and
    v, and how far a point's footprint reaches, target pixels."""
    one, half = np.float32(1.0), np.float32(0.5)
    per_u, per_v = src[0] / dst[0], src[1] / dst[1]
    return (one / src[0], one / src[1], src[2], src[3], per_u, per_v,
            half / per_u + margin, half / per_v + margin)


@numba.njit(cache=True, nogil=True, inline="always")
def _splat(out, out_values, values, i, j, u, v, zr, su, sv, reach_u, reach_v):
    """Write source pixel (i, j), at target (u, v) with depth ``zr`` and slopes (su, sv) per
    target pixel, into the z-buffer ``out`` over its footprint (the values of its channels
    with it, for as many channels as ``out_values`` has)."""
    height, width = out.shape
    v0, v1 = max(int(np.ceil(v - reach_v)), 0), min(int(np.floor(v + reach_v)), height - 1)
    u0, u1 = max(int(np.ceil(u - reach_u)), 0), min(int(np.floor(u + reach_u)), width - 1)
    for vv in range(v0, v1 + 1):
        for uu in range(u0, u1 + 1):
            zc = zr + su * (np.float32(uu) - u) + sv * (np.float32(vv) - v)
            if not (zc > 0 and zc < out[vv, uu]):
                continue
            out[vv, uu] = zc
            for k in range(out_values.shape[0]):
                out_values[k, vv, uu] = values[k, i, j]


def translation(x: float, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    """(4, 4) float64 pose of a pure translation, metres."""
    pose = np.eye(4)
    pose[:3, 3] = (x, y, z)
    return pose


def depth_camera_view(depth: np.ndarray, camera: Intrinsics, depth_camera: Intrinsics,
                      camera_from_depth: np.ndarray, values: np.ndarray | None = None,
                      slope: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """The depth camera's ideal depth (and ``values``) from the depth of another camera.

    Parameters
    ----------
    depth : (H, W) float, metres (0 = none), of ``camera``
    camera, depth_camera : Intrinsics
    camera_from_depth : (4, 4) float
        Pose of the depth camera in ``camera``'s frame (a sensor's ``depth_from_rgb``).
    values : (C, H, W) float, optional
        Carried along (:func:`warp_depth`).
    slope : bool
        Depth at each pixel's centre from the surface's slope (:func:`warp_depth`).

    Returns
    -------
    (h, w) float32 metres and (C, h, w) float32 or None, on ``depth_camera``'s grid: empty
    where it looks behind an edge ``camera`` saw.
    """
    return warp_depth(depth, camera, depth_camera, np.linalg.inv(camera_from_depth), values,
                      slope)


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
    return warp_depth(depth, camera, depth_camera,
                      _projector_from_camera(camera_from_depth, projector_x_m))[0]


def _projector_from_camera(camera_from_depth: np.ndarray, projector_x_m: float) -> np.ndarray:
    """(4, 4) pose of ``camera`` in the projector's frame (:func:`projector_depth`)."""
    return np.linalg.inv(np.asarray(camera_from_depth, float) @ translation(projector_x_m))


def depth_camera_and_projector_views(depth: np.ndarray, camera: Intrinsics,
                                     depth_camera: Intrinsics, camera_from_depth: np.ndarray,
                                     projector_x_m: float, values: np.ndarray | None = None
                                     ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """:func:`depth_camera_view` (with ``slope``) and :func:`projector_depth` in one pass
    over ``depth`` (:func:`warp_depth_pair`): the same arrays, in less time.

    Parameters
    ----------
    depth : (H, W) float, metres (0 = none), of ``camera``
    camera, depth_camera : Intrinsics
    camera_from_depth : (4, 4) float
        Pose of the depth camera in ``camera``'s frame.
    projector_x_m : float
        :attr:`render.depth.state.DepthDevice.projector_x_m`.
    values : (C, H, W) float, optional
        Carried into the depth camera's view.

    Returns
    -------
    view : (h, w) float32 metres, the depth camera's
    values : (C, h, w) float32 or None, in the depth camera's view
    projector : (h, w) float32 metres, the projector's, on the depth camera's grid
    """
    view, projector, out_values = warp_depth_pair(
        depth, camera, depth_camera, np.linalg.inv(camera_from_depth),
        _projector_from_camera(camera_from_depth, projector_x_m), values)
    return view, out_values, projector

