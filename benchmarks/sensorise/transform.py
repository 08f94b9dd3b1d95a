"""The per-frame transform of ``ycbgap sensorise``, each frame's seed, and the check that a
dataset's depth lies where the sensor measures.

The transform is :func:`render.sensorise` (``rgb, depth, K, sensor, seed, *, masks`` to a
frame with ``rgb``, ``depth_m``, ``valid``, ``K``, ``width``, ``height`` and ``metadata``),
reached in one place, :func:`_sensorise_frame`; a run may be given another callable of that
form (tests give a stand-in).
"""

from __future__ import annotations

import hashlib

import numpy as np

from render import sensorise
from render.depth.dropouts import range_dropout
from render.sensors import SensorConfig, get_sensor
from render.stages import stage_parameters

#: The sensors ``ycbgap sensorise`` takes.
SENSORS = ("kinect_v1", "xtion", "kinect_v2")


def _sensorise_frame(rgb, depth, K, sensor, seed, *, masks=None):  # noqa: N803
    """:func:`render.sensorise` on one frame (the one place the run reaches it)."""
    return sensorise(rgb, depth, K, sensor, seed, masks=masks)


def transform_name(transform) -> str:
    """How the manifest names a transform (``module.function``)."""
    if transform is None:
        return "render.sensorise"
    return f"{transform.__module__}.{getattr(transform, '__qualname__', repr(transform))}"


def frame_seed(seed: int, key: str) -> int:
    """The seed of the frame called ``key`` in a run seeded ``seed``: a 32-bit integer of
    :class:`numpy.random.SeedSequence` keyed by the frame's identity (the SHA-256 of ``key``),
    so a frame gets it wherever and whenever it is made."""
    digest = hashlib.sha256(str(key).encode("utf-8")).digest()
    words = tuple(int.from_bytes(digest[i:i + 4], "little") for i in range(0, 16, 4))
    return int(np.random.SeedSequence(int(seed), spawn_key=words).generate_state(1, np.uint32)[0])


def check_sensor(name) -> SensorConfig:
    """The sensor ``--sensor`` names, one of :data:`SENSORS`.

    Raises
    ------
    ValueError
        For any other name.
    """
    if name not in SENSORS:
        raise ValueError(f"--sensor must be one of {', '.join(SENSORS)}, got {name!r}")
    return get_sensor(name)


def sensor_range_m(sensor: SensorConfig) -> tuple[float, float]:
    """(nearest, farthest) distance in metres the sensor's ``range_dropout`` stage keeps
    (the stage's defaults where the sensor sets none; (0, inf) without the stage)."""
    names = [s.name for s in sensor.depth_stages]
    if "range_dropout" not in names:
        return 0.0, float("inf")
    params = {k: v[0] for k, v in stage_parameters(range_dropout).items()}
    params.update(sensor.stage("range_dropout").params)
    return float(params["min_m"]), float(params["max_m"])


def check_depth_in_range(depth: np.ndarray, sensor: SensorConfig, where: str, units: str) -> None:
    """Refuse a frame with no valid depth, or whose every valid depth lies outside the
    sensor's range (:func:`sensor_range_m`): the depth units are then wrong, and the
    sensor would return nothing.

    Parameters
    ----------
    depth : (H, W) float
        Metres, 0 = no data.
    where : str
        The depth file or frame, for the message.
    units : str
        What set the depth units, for the message.

    Raises
    ------
    ValueError
        One line naming ``where``, the depth's span, the sensor's range and ``units``.
    """
    valid = depth[np.isfinite(depth) & (depth > 0)]
    if valid.size == 0:
        raise ValueError(f"{where}: no valid depth pixel (every value 0): ycbgap sensorise "
                         "needs depth")
    near, far = sensor_range_m(sensor)
    if not np.any((valid >= near) & (valid <= far)):
        raise ValueError(f"{where}: every depth ({float(valid.min()):.4g} to "
                         f"{float(valid.max()):.4g} m, {units}) lies outside {sensor.name}'s "
                         f"range of {near:g} to {far:g} m, so the depth units are likely wrong")
