"""Depth registered to a colour camera, as a device does it: forward projection of every depth
pixel through the depth-to-colour extrinsic, with a z-buffer.

Surfaces the colour camera sees but the depth camera does not come out empty, and a wrong
extrinsic (a registration error) moves depth across object edges, as on real devices.

Methods, chosen by name (:data:`REGISTRATIONS`):

- ``software``: z recomputed along the colour camera's axis, each depth pixel splatted over
  the colour pixels it covers (a point-cloud reprojection, as the YCB berkeley_rgbd tools do).
- ``ps1080``: the PrimeSense PS1080 registration as the OpenNI 2 driver applies it
  (``Source/Drivers/PS1080/Sensor/Registration.cpp``, Apache-2.0; facts only): each depth pixel
  moves to the colour pixel its depth maps to, keeps the IR camera's depth value unchanged
  (so the disparity levels survive registration, C about 342 in real registered frames,
  docs/references.md), the nearer value wins, and it is written to a 2x2 block (the target and the
  pixels to its left, above and above-left; the driver's tables add one pixel to the target,
  so the block holds the two pixels either side of the mapped point), which closes one-pixel
  gaps; and where two neighbours of a depth row land more than one colour pixel apart (the
  background beside a foreground edge that the colour camera sees and the IR camera does
  not, f t (1/z_near - 1/z_far) pixels wide for a colour camera t along the row), the colour
  pixels between them take the nearer of the two depths (:data:`ROW_SPAN_FILL`).
- ``openni2``: the same registration as the OpenNI 2 driver's ``Registration.cpp`` writes it,
  the 2x2 block alone without the row fill: the background strip beside an edge that the
  colour camera sees and the IR camera does not stays empty (YCB-Video's Xtion frames,
  :func:`render.sensors.xtion`).
- ``libfreenect2``: the Kinect v2 ``bigdepth`` map of libfreenect2 (``Registration::apply``,
  facts only): the depth camera's z kept, written with a z-buffer over a 5x3 block centred on
  the target colour pixel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from scipy.spatial.transform import Rotation

from sim.camera import Intrinsics


@dataclass(frozen=True)
class Registration:
    """How a device writes a depth pixel into the colour image.

    Attributes
    ----------
    keep_depth_z : bool
        Store the depth camera's z (hardware registration) instead of z along the colour axis.
    block : (u0, u1, v0, v1) or None
        Integer offsets (inclusive) of the block of colour pixels each depth pixel is written
        to, from its target pixel floor(u + target_shift), floor(v + target_shift); None: n x n
        sub-samples covering the pixel's footprint (``software``).
    target_shift : float
        0.5: the target is the nearest pixel (libfreenect2 rounds); 0: the pixel at or left of
        the point, so a block (0, 1, 0, 1) holds the pixels either side of it.
    span_fill : bool
        Fill the colour pixels between two row neighbours that land more than one pixel
        apart with the nearer depth (:data:`ROW_SPAN_FILL`).
    """

    keep_depth_z: bool
    block: tuple[int, int, int, int] | None
    target_shift: float = 0.5
    span_fill: bool = False


#: Whether the PS1080 registration fills the colour pixels between two row neighbours that
#: land apart with the nearer depth. Measured on the real registered TUM fr1 frame
#: (shared/real/tum_fr1): at edges with the background on the side away from the projector's
#: shadow and a step of 7-12 px of disparity, the colour camera's 2.4-2.5 cm offset predicts
#: an unseen strip of 3.3 px (median), yet 62% of those edges have no hole; at the 58 of them
#: with a clear colour edge the depth jumps a median 4 px (quartiles 4-5) past the colour
#: edge, against 1 px at the shadow side's unholed edges, with no intermediate depths: the
#: strip holds the foreground's depth (a fill with the nearer surface, not interpolation).
#: Steps of 4.5-7 px: 86% without a hole (a 1.9 px strip, which the 2x2 block alone closes
#: only below 1 px). The OpenNI 2 software path (``Registration.cpp``) writes
#: only the 2x2 block, so how the device fills the strip is not documented: the row fill is
#: an assumption that reproduces the real frame's signature.
ROW_SPAN_FILL = True


REGISTRATIONS = {
    "software": Registration(keep_depth_z=False, block=None),
    "ps1080": Registration(keep_depth_z=True, block=(0, 1, 0, 1), target_shift=0.0,
                           span_fill=ROW_SPAN_FILL),
    "openni2": Registration(keep_depth_z=True, block=(0, 1, 0, 1), target_shift=0.0),
    "libfreenect2": Registration(keep_depth_z=True, block=(-2, 2, -1, 1)),
}


def _method(method: str) -> Registration:
    if method not in REGISTRATIONS:
        raise ValueError(f"unknown registration method {method!r}; valid: {sorted(REGISTRATIONS)}")
    return REGISTRATIONS[method]


def register_depth(depth: np.ndarray, depth_intrinsics: Intrinsics, rgb_intrinsics: Intrinsics,
                   rgb_from_depth: np.ndarray, method: str = "software") -> np.ndarray:
    """Depth as seen from the colour camera.

    Parameters
    ----------
    depth : (h, w) float32, metres (0 = none), in the depth camera
    depth_intrinsics, rgb_intrinsics : Intrinsics
    rgb_from_depth : (4, 4) float
        Pose of the depth camera in the colour camera's frame (metres).
    method : str
        A key of :data:`REGISTRATIONS` (``software``, ``ps1080``, ``libfreenect2``).

    Returns
    -------
    (H, W) float32, metres, on the colour camera's pixel grid (0 = none): z along the colour
    camera's axis (``software``) or the depth camera's own z (hardware methods).
    """
    how = _method(method)
    depth = np.asarray(depth, dtype=np.float32)
    if depth.shape != (depth_intrinsics.height, depth_intrinsics.width):
        raise ValueError(f"depth shape {depth.shape} does not match depth_intrinsics "
                         f"{(depth_intrinsics.height, depth_intrinsics.width)}")
    rgb_from_depth = np.asarray(rgb_from_depth, dtype=np.float64)
    if rgb_from_depth.shape != (4, 4):
        raise ValueError(f"rgb_from_depth must be 4x4, got {rgb_from_depth.shape}")
    if how.block is not None:
        return _register_blocks(depth, depth_intrinsics, rgb_intrinsics, rgb_from_depth, how)
    return register_depth_reference(depth, depth_intrinsics, rgb_intrinsics, rgb_from_depth,
                                    method)


def register_depth_reference(depth: np.ndarray, depth_intrinsics: Intrinsics,
                             rgb_intrinsics: Intrinsics, rgb_from_depth: np.ndarray,
                             method: str = "software") -> np.ndarray:
    """:func:`register_depth` in numpy alone (what it runs for ``software``; the reference
    its compiled pass for the block methods is tested against: the same pixels)."""
    how = _method(method)
    depth = np.asarray(depth, dtype=np.float32)
    rgb_from_depth = np.asarray(rgb_from_depth, dtype=np.float64)
    u, v, z_rgb, z_own, index = _project(depth, depth_intrinsics, rgb_intrinsics, rgb_from_depth)
    z = z_own if how.keep_depth_z else z_rgb
    ki = rgb_intrinsics
    if how.block is not None:
        shift = np.float32(how.target_shift)
        tu = np.floor(u + shift).astype(np.int32)
        tv = np.floor(v + shift).astype(np.int32)
        if how.span_fill:
            tu, tv, z = _row_spans(tu, tv, z, index)
        return _block_zbuffer(tu, tv, z, how.block, ki.height, ki.width)
    uu, vv, zz = _footprint(u, v, z, max(ki.fx / depth_intrinsics.fx,
                                         ki.fy / depth_intrinsics.fy))
    inside = (uu >= 0) & (uu < ki.width) & (vv >= 0) & (vv < ki.height)
    out = np.full(ki.height * ki.width, np.inf, dtype=np.float32)
    np.minimum.at(out, vv[inside] * ki.width + uu[inside], zz[inside])
    out[~np.isfinite(out)] = 0.0
    return out.reshape(ki.height, ki.width)


def _register_blocks(depth, kd: Intrinsics, ki: Intrinsics, rgb_from_depth: np.ndarray,
                     how: Registration) -> np.ndarray:
    """:func:`register_depth` for a method with a block: the targets' z-buffer compiled
    (:func:`_block_pass`), then the minimum over the block's offsets as
    :func:`_block_zbuffer` takes it (or, where the colour image is much larger than the
    depth image, each target's block written at once: Kinect v2's 1920x1080)."""
    r = rgb_from_depth[:3, :3].astype(np.float32)
    t = rgb_from_depth[:3, 3].astype(np.float32)
    cams = np.array([kd.fx, kd.fy, kd.cx, kd.cy, ki.fx, ki.fy, ki.cx, ki.cy], np.float32)
    u0, u1, v0, v1 = how.block
    height, width = ki.height, ki.width
    direct = height * width > 2 * depth.size
    grid = _block_pass(np.ascontiguousarray(depth), cams, r, t, np.float32(how.target_shift),
                       np.array(how.block, np.int64), how.keep_depth_z, how.span_fill,
                       height, width, direct)
    if direct:
        out = grid[v1 - v0:, u1 - u0:]
    else:
        out = np.full((height, width), np.inf, dtype=np.float32)
        for dv in range(v0, v1 + 1):
            for du in range(u0, u1 + 1):
                rows, cols = v1 - dv, u1 - du
                np.minimum(out, grid[rows:rows + height, cols:cols + width], out=out)
    return np.where(out < np.inf, out, np.float32(0.0))


@numba.njit(cache=True, nogil=True)
def _block_pass(depth, cams, r, t, shift, block, keep_depth_z, span_fill, height, width,
                direct):
    """The targets of the block methods in one pass over the depth pixels, in raster
    order: the float32 arithmetic of :func:`_project`, the targets of :func:`register_depth`
    and the spans of :func:`_row_spans`, written with a z-buffer (a minimum, whatever the
    order of writing) to the grid of :func:`_block_zbuffer`, or with ``direct`` each with
    its block (see :func:`_write_target`). Returns the grid, float32, inf = none."""
    h, w = depth.shape
    fx, fy, cx, cy = cams[0], cams[1], cams[2], cams[3]
    gx, gy, ex, ey = cams[4], cams[5], cams[6], cams[7]
    r00, r01, r02, r10, r11, r12 = r[0, 0], r[0, 1], r[0, 2], r[1, 0], r[1, 1], r[1, 2]
    r20, r21, r22, t0, t1, t2 = r[2, 0], r[2, 1], r[2, 2], t[0], t[1], t[2]
    u0, u1, v0, v1 = block[0], block[1], block[2], block[3]
    grid = np.full((height + v1 - v0, width + u1 - u0), np.inf, dtype=np.float32)
    eps = np.float32(1e-6)
    prev_index, prev_u, prev_v, prev_z = -2, 0, 0, np.float32(0)
    for i in range(h):
        for j in range(w):
            z = depth[i, j]
            if not z > 0:
                continue
            x = (np.float32(j) - cx) * z / fx
            y = (np.float32(i) - cy) * z / fy
            xr = r00 * x + r01 * y + r02 * z + t0
            yr = r10 * x + r11 * y + r12 * z + t1
            zr = r20 * x + r21 * y + r22 * z + t2
            if not zr > eps:
                continue
            u = gx * xr / zr + ex
            v = gy * yr / zr + ey
            tu = int(np.floor(u + shift))
            tv = int(np.floor(v + shift))
            value = z if keep_depth_z else zr
            _write_target(grid, tu + u1, tv + v1, value, direct, u0, u1, v0, v1)
            index = i * w + j
            if span_fill and index == prev_index + 1:
                near = min(prev_z, value)
                # the steps whose pixels lie on the grid (the others write nothing)
                first, last = max(1, -(prev_u + u1)), min(tu - prev_u, grid.shape[1] - prev_u - u1)
                for step in range(first, last):
                    _write_target(grid, prev_u + step + u1, prev_v + v1, near, direct,
                                  u0, u1, v0, v1)
            prev_index, prev_u, prev_v, prev_z = index, tu, tv, value
    return grid


@numba.njit(cache=True, nogil=True, inline="always")
def _write_target(grid, gu, gv, z, direct, u0, u1, v0, v1):
    """z-buffer write of one target into the grid of :func:`_block_zbuffer` (grid cell
    (gu, gv)), or with ``direct`` of its whole block: grid cells (gu + du - u0, gv + dv -
    v0) for du in [u0, u1], dv in [v0, v1], where the image's pixel (x, y) is (x + u1 - u0,
    y + v1 - v0)."""
    if not direct:
        if 0 <= gv < grid.shape[0] and 0 <= gu < grid.shape[1] and z < grid[gv, gu]:
            grid[gv, gu] = z
        return
    for y in range(max(gv, 0), min(gv + v1 - v0 + 1, grid.shape[0])):
        for x in range(max(gu, 0), min(gu + u1 - u0 + 1, grid.shape[1])):
            if z < grid[y, x]:
                grid[y, x] = z


def _project(depth, kd: Intrinsics, ki: Intrinsics, rgb_from_depth: np.ndarray):
    """Colour-image coordinates (u, v), z along the colour axis and the depth camera's own z
    of every valid depth pixel in front of the colour camera, each (N,) float32, and the
    pixels' flat indices in the depth image, (N,) int64 (row-major, increasing)."""
    valid = depth > 0
    z = depth[valid]
    index = np.flatnonzero(valid)
    rows, cols = np.divmod(index, depth.shape[1])
    x = (cols.astype(np.float32) - np.float32(kd.cx)) * z / np.float32(kd.fx)
    y = (rows.astype(np.float32) - np.float32(kd.cy)) * z / np.float32(kd.fy)
    r = rgb_from_depth[:3, :3].astype(np.float32)
    t = rgb_from_depth[:3, 3].astype(np.float32)
    # Component-wise rigid transform: cheaper than an (N, 3) matrix product through BLAS.
    xr = r[0, 0] * x + r[0, 1] * y + r[0, 2] * z + t[0]
    yr = r[1, 0] * x + r[1, 1] * y + r[1, 2] * z + t[1]
    zr = r[2, 0] * x + r[2, 1] * y + r[2, 2] * z + t[2]
    front = zr > 1e-6
    xr, yr, zr, z, index = xr[front], yr[front], zr[front], z[front], index[front]
    u = np.float32(ki.fx) * xr / zr + np.float32(ki.cx)
    v = np.float32(ki.fy) * yr / zr + np.float32(ki.cy)
    return u, v, zr, z, index


def _row_spans(tu, tv, z, index):
    """Add, for each pair of depth pixels adjacent along a row whose target columns ``tu``
    lie k > 1 apart, k - 1 points on the colour pixels between them carrying the pair's
    nearer depth (:data:`ROW_SPAN_FILL`). Pairs are consecutive entries with consecutive
    ``index`` (row-major), so a pixel and its right neighbour; the last column's ``index + 1``
    is the next row's first pixel, whose target lies far to the left and adds nothing.

    Returns
    -------
    tu, tv : (M,) int32 and z : (M,) float32, M >= N: the points and the added ones.
    """
    if tu.size < 2:
        return tu, tv, z
    neighbours = np.diff(index) == 1
    span = np.where(neighbours, np.diff(tu) - 1, 0)
    first = np.flatnonzero(span > 0)
    if first.size == 0:
        return tu, tv, z
    counts = span[first]
    owner = np.repeat(first, counts)
    # 1..k-1 within each span: a running count that restarts at each span.
    step = np.arange(owner.size) - np.repeat(np.cumsum(counts) - counts, counts) + 1
    near = np.minimum(z[first], z[first + 1])
    return (np.concatenate([tu, tu[owner] + step.astype(np.int32)]),
            np.concatenate([tv, tv[owner]]),
            np.concatenate([z, np.repeat(near, counts)]))


def _footprint(u, v, z, ratio: float):
    """Splat each point over the n x n colour pixels its depth pixel covers (n = ceil(ratio))."""
    n = max(1, math.ceil(ratio))
    if n == 1:
        return np.rint(u).astype(np.int64), np.rint(v).astype(np.int64), z
    offsets = ((np.arange(n, dtype=np.float32) + 0.5) / n - 0.5) * np.float32(ratio)
    ou, ov = np.meshgrid(offsets, offsets)
    uu = np.rint(u[:, None] + ou.ravel()[None, :]).astype(np.int64).ravel()
    vv = np.rint(v[:, None] + ov.ravel()[None, :]).astype(np.int64).ravel()
    return uu, vv, np.repeat(z, n * n)


def _block_zbuffer(u, v, z, block: tuple[int, int, int, int], height: int, width: int):
    """Nearest z per colour pixel when each point is written to the pixels (u + du, v + dv),
    du in [u0, u1], dv in [v0, v1]: a z-buffer of the target pixels (on a grid widened by the
    block, so points just outside still reach in) followed by the minimum over the block's
    offsets, which is the same as writing every block with a z-buffer and costs one
    scatter instead of one per block pixel.

    Returns (height, width) float32, 0 = none.
    """
    u0, u1, v0, v1 = block
    # Targets from u = -u1 to width - 1 - u0 reach the image: target (u, v) sits at grid cell
    # (u + u1, v + v1); output pixel (x, y) reads the targets (x - du, y - dv), the grid cells
    # (x + u1 - du, y + v1 - dv).
    gw, gh = width + u1 - u0, height + v1 - v0
    gu, gv = u + u1, v + v1
    inside = (gu >= 0) & (gu < gw) & (gv >= 0) & (gv < gh)
    grid = np.full(gh * gw, np.inf, dtype=np.float32)
    np.minimum.at(grid, gv[inside] * gw + gu[inside], z[inside])
    grid = grid.reshape(gh, gw)
    out = np.full((height, width), np.inf, dtype=np.float32)
    for dv in range(v0, v1 + 1):
        for du in range(u0, u1 + 1):
            r, c = v1 - dv, u1 - du
            np.minimum(out, grid[r:r + height, c:c + width], out=out)
    out[~np.isfinite(out)] = 0.0
    return out


def perturbed_extrinsic(rgb_from_depth: np.ndarray, translation_m: tuple[float, float, float],
                        rotation_deg: tuple[float, float, float]) -> np.ndarray:
    """The extrinsic a miscalibrated device believes: ``rgb_from_depth`` followed by a small
    rotation (x, y, z Euler degrees) and translation (metres)."""
    error = np.eye(4)
    error[:3, :3] = Rotation.from_euler("xyz", rotation_deg, degrees=True).as_matrix()
    error[:3, 3] = translation_m
    return error @ np.asarray(rgb_from_depth, dtype=np.float64)
