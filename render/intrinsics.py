"""A camera given either as :class:`sim.camera.Intrinsics` or as a 3x3 camera matrix ``K``
(as :mod:`recognition` takes it), turned into Intrinsics for the render entry points."""

from __future__ import annotations

import numpy as np

from sim.camera import Intrinsics


def as_intrinsics(camera: Intrinsics | np.ndarray, width: int, height: int,
                  name: str = "K") -> Intrinsics:
    """The Intrinsics of ``camera`` for a ``width`` x ``height`` image.

    Parameters
    ----------
    camera : Intrinsics or (3, 3) array-like
        Intrinsics pass through unchanged (their size is the caller's to check); a camera
        matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` in pixels is read by
        :meth:`sim.camera.Intrinsics.from_K` at the given size.
    width, height : int
        Size of the image the camera took, pixels.
    name : str
        The parameter's name, for the error lines.

    Raises
    ------
    TypeError
        ``camera`` is neither Intrinsics nor a numeric array.
    ValueError
        ``camera`` is not a finite 3x3 camera matrix with zero skew, positive focal lengths
        and its principal point inside the image (:meth:`sim.camera.Intrinsics.from_K`).
    """
    if isinstance(camera, Intrinsics):
        return camera
    if isinstance(camera, (str, bytes)) or camera is None:
        raise TypeError(f"{name} must be a 3x3 camera matrix or Intrinsics, got "
                        f"{type(camera).__name__}")
    matrix = np.asarray(camera)
    if matrix.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be a numeric 3x3 camera matrix or Intrinsics, got "
                        f"{type(camera).__name__} of dtype {matrix.dtype}")
    if matrix.shape != (3, 3):
        raise ValueError(f"{name} must be a 3x3 camera matrix, got shape {matrix.shape}")
    return Intrinsics.from_K(matrix, int(width), int(height), source=name)
