"""What the depth stages read and write: the working depth image and its camera."""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np

from render.depth.geometry import angle_term_image, incidence_angle
from render.depth.resample import shift_resample
from render.registration import REGISTRATIONS
from sim.camera import Intrinsics

#: Sign of the projector's offset along the depth camera's x axis, by side.
PROJECTOR_SIDES = {"right": 1.0, "left": -1.0}


@dataclass(frozen=True)
class DepthDevice:
    """Constants of a depth camera that several stages share.

    Parameters
    ----------
    baseline_m : float
        Projector (or illuminator) to depth-camera distance, metres, along the camera's +x
        axis (the projector sits to the right of the camera in its image).
    disparity_step_px : float
        Disparity quantum of a structured-light device, pixels (0 for none).
    registration : str
        How the device registers depth to its colour camera, a key of
        :data:`render.registration.REGISTRATIONS` (``software``, ``ps1080``, ``openni2``,
        ``libfreenect2``).
    projector_side : {"right", "left"}
        Where the projector sits in the depth camera's image: ``"right"`` (+x, the Kinect v1)
        or ``"left"`` (-x: the shadow falls on the background right of an edge).
    disparity_focal_px : float, optional
        Focal length, pixels, of the device's own disparity-to-depth conversion (its IR
        camera's, z = f b / d in its firmware). The disparity stages (steps, the noise left
        after them, the matcher's spreads) use it whatever image the chain runs on, so a
        depth image of another camera keeps the device's depth levels; None: the image's
        own ``fx`` (a device defined by the image it renders).
    """

    baseline_m: float = 0.075
    disparity_step_px: float = 0.125
    registration: str = "software"
    projector_side: str = "right"
    disparity_focal_px: float | None = None

    def __post_init__(self) -> None:
        if not (np.isfinite(self.baseline_m) and self.baseline_m >= 0):
            raise ValueError(f"DepthDevice.baseline_m must be >= 0, got {self.baseline_m!r}")
        if not (np.isfinite(self.disparity_step_px) and self.disparity_step_px >= 0):
            raise ValueError(
                f"DepthDevice.disparity_step_px must be >= 0, got {self.disparity_step_px!r}")
        if self.registration not in REGISTRATIONS:
            raise ValueError(f"DepthDevice.registration must be one of {sorted(REGISTRATIONS)}, "
                             f"got {self.registration!r}")
        f = self.disparity_focal_px
        if f is not None and not (isinstance(f, numbers.Real) and not isinstance(f, bool)
                                  and np.isfinite(f) and f > 0):
            raise ValueError(f"DepthDevice.disparity_focal_px must be a positive number of "
                             f"pixels or None, got {f!r}")
        if self.projector_side not in PROJECTOR_SIDES:
            raise ValueError(f"DepthDevice.projector_side must be one of {sorted(PROJECTOR_SIDES)}, "
                             f"got {self.projector_side!r}")

    @property
    def projector_x_m(self) -> float:
        """The projector's offset along the depth camera's x axis, metres (negative: left)."""
        return PROJECTOR_SIDES[self.projector_side] * self.baseline_m


class DepthState:
    """Mutable working state of a depth chain.

    Parameters
    ----------
    depth : (H, W) float, metres
        The ideal depth, 0 where there is no data (copied).
    intrinsics : sim.camera.Intrinsics
        The depth camera.
    device : DepthDevice, optional
    ir_reflectance : (H, W) float in [0, 1], optional
        Reflectance of the surface seen at each pixel in the device's band (an albedo proxy);
        the dark-surface dropout needs it and is skipped without it.
    specularity : (H, W) float in [0, 1], optional
        How mirror-like the surface at each pixel is (0 = matte).
    enabled_stages : frozenset of str
        Names of the stages enabled in the chain being run (stages that compensate for a later
        one read it).
    projector_depth : (H, W) float, metres, optional
        Depth rendered from the projector's pose (the depth camera moved by the baseline along
        +x, same intrinsics), for the IR shadow.

    Notes
    -----
    Stages that move pixels (:meth:`shift`) do not resample at once: their shifts add up and
    the image is resampled once, when a later stage first reads :attr:`depth`. Two Gaussian
    shift stages then cost one resampling, and the sum of independent Gaussian shifts is the
    same random field as shifting twice (up to the interpolation done once instead of twice).
    """

    def __init__(self, depth: np.ndarray, intrinsics: Intrinsics, device: DepthDevice | None = None,
                 ir_reflectance: np.ndarray | None = None, specularity: np.ndarray | None = None,
                 enabled_stages: frozenset[str] = frozenset(),
                 projector_depth: np.ndarray | None = None) -> None:
        self.intrinsics = intrinsics
        self.device = device if device is not None else DepthDevice()
        self.enabled_stages = frozenset(enabled_stages)
        h, w = intrinsics.height, intrinsics.width
        depth = np.asarray(depth)
        if depth.shape != (h, w):
            raise ValueError(f"depth must have shape {(h, w)} to match the intrinsics, "
                             f"got {depth.shape}")
        if not np.issubdtype(depth.dtype, np.floating):
            raise TypeError(f"depth must be a float array in metres, got dtype {depth.dtype}")
        depth = np.nan_to_num(depth.astype(np.float32, copy=True), nan=0.0, posinf=0.0)
        depth[depth < 0] = 0.0
        self._depth = depth
        self._ideal = depth.copy()
        self._theta: np.ndarray | None = None
        self._angle_term: np.ndarray | None = None
        self._pending: tuple[np.ndarray, np.ndarray, float] | None = None
        self.ir_reflectance = self._optional(ir_reflectance, "ir_reflectance", (h, w))
        self.specularity = self._optional(specularity, "specularity", (h, w))
        self.projector_depth = self._optional(projector_depth, "projector_depth", (h, w))

    @staticmethod
    def _optional(value, name: str, shape: tuple[int, int]) -> np.ndarray | None:
        if value is None:
            return None
        value = np.asarray(value, dtype=np.float32)
        if value.shape != shape:
            raise ValueError(f"{name} must have shape {shape}, got {value.shape}")
        return value

    @property
    def depth(self) -> np.ndarray:
        """(H, W) float32, metres, 0 = no data: the working image (pending shifts applied)."""
        if self._pending is not None:
            du, dv, threshold = self._pending
            self._pending = None
            self._depth = shift_resample(self._depth, du, dv, threshold)
        return self._depth

    @depth.setter
    def depth(self, value: np.ndarray) -> None:
        _ = self.depth  # apply pending shifts first: they happened before this stage
        self._depth = np.asarray(value, dtype=np.float32)

    def shift(self, du: np.ndarray, dv: np.ndarray, edge_threshold_m: float) -> None:
        """Move every pixel by (du, dv) pixels (H, W float32), resampled lazily (see Notes)."""
        if self._pending is None:
            self._pending = (du, dv, float(edge_threshold_m))
        else:
            pdu, pdv, threshold = self._pending
            self._pending = (pdu + du, pdv + dv, min(threshold, float(edge_threshold_m)))

    @property
    def disparity_focal_px(self) -> float:
        """Focal length, pixels, of the device's disparity d = f b / z: its
        :attr:`DepthDevice.disparity_focal_px`, else the image's ``fx``."""
        f = self.device.disparity_focal_px
        return self.intrinsics.fx if f is None else f

    @property
    def disparity_fb(self) -> float:
        """f b, pixel metres, of the device's disparity (:attr:`disparity_focal_px`)."""
        return self.disparity_focal_px * self.device.baseline_m

    @property
    def ideal(self) -> np.ndarray:
        """(H, W) float32, metres: the depth as it was given, before any stage."""
        return self._ideal

    @property
    def theta(self) -> np.ndarray:
        """(H, W) float32, radians: angle between surface normal and viewing ray (ideal
        geometry, computed once), 0 where there is no data."""
        if self._theta is None:
            self._theta = incidence_angle(self._ideal, self.intrinsics)
        return self._theta

    @property
    def angle_term(self) -> np.ndarray:
        """(H, W) float32: theta / (pi/2 - theta) of :attr:`theta` clipped at
        :data:`render.depth.geometry.MAX_THETA_DEG` (computed once), the factor the
        Nguyen 2012 and Fankhauser 2015 sigmas share."""
        if self._angle_term is None:
            self._angle_term = angle_term_image(self.theta)
        return self._angle_term
