"""Running ``ycbgap sensorise``: check the input, resume, dispatch the frames to a back end,
record, gather the scene files.

Everything that can be checked before any work is (the sensor, the layout, a depth folder in
every BOP scene, and the first frame of each scene read whole: colour and depth of one size,
depth the sensor can see), so bad input leaves the output folder as it was. Each frame is
then made by :func:`sensorise_task` in a worker of the dataset's back ends
(:func:`benchmarks.dataset.backends.task_results`: local processes or Ray), from the input
frame, the sensor and :func:`~benchmarks.sensorise.transform.frame_seed` of the run's seed and
the frame's key alone, so the bytes are the same whatever the worker count or back end. A
frame that fails stops the run: the frames already whole are kept and recorded, and the same
command resumes once the input is mended.
"""

from __future__ import annotations

import logging
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from benchmarks.dataset.backends import BACKENDS, task_results
from benchmarks.dataset.lock import dataset_lock
from sim.versions import versions

from .allocator import keep_freed_memory
from .manifest import config_hash, existing_records, read_manifest, run_config, scene_folders, write_manifest
from .readers import FrameRef, open_input
from .transform import _sensorise_frame, check_depth_in_range, check_sensor, frame_seed, transform_name
from .writer import PARTIAL, frame_files, gather_scene, write_frame, write_root_camera

log = logging.getLogger(__name__)

#: Seconds between manifest checkpoints while frames complete.
CHECKPOINT_S = 5.0

_INPUTS: dict[tuple, object] = {}
_VERSIONS: dict[str, str] = {}


@dataclass
class SensoriseSummary:
    """What a run did: frames made now, frames already there, the input's frame count."""

    generated: int = 0
    skipped: int = 0
    count: int = 0
    wall_s: float = 0.0

    @property
    def complete(self) -> bool:
        return self.generated + self.skipped == self.count

    @property
    def frames_per_s(self) -> float:
        return self.generated / self.wall_s if self.wall_s > 0 else 0.0


def _dataset(path: str, intrinsics):
    """This process's reader of an input (listed once per process)."""
    key = (path, None if intrinsics is None else tuple(intrinsics))
    if key not in _INPUTS:
        _INPUTS.clear()
        _INPUTS[key] = open_input(path, intrinsics)
    return _INPUTS[key]


def sensorise_task(payload: dict, out: str, ref: FrameRef, timings: dict | None = None) -> dict:
    """Read, sensorise and write one frame (the unit of work of every back end); returns its
    manifest record. ``timings``, when given, receives the seconds of ``read``,
    ``sensorise`` and ``write`` (encode, write, hash)."""
    t = timings if timings is not None else {}
    keep_freed_memory()
    start = time.perf_counter()
    frame = _dataset(payload["input"], payload["intrinsics"]).read(ref)
    t["read"] = time.perf_counter() - start
    seed = frame_seed(payload["seed"], ref.key)
    transform = payload["transform"] or _sensorise_frame
    masks = frame.masks_visib if frame.masks_visib is not None else frame.masks
    start = time.perf_counter()
    sensed = transform(frame.rgb, frame.depth, frame.K, payload["sensor"], seed, masks=masks)
    t["sensorise"] = time.perf_counter() - start
    start = time.perf_counter()
    files = frame_files(ref, frame, sensed, payload["depth_scale"], seed)
    digest, count, size = write_frame(Path(out), ref, files)
    t["write"] = time.perf_counter() - start
    if not _VERSIONS:
        _VERSIONS.update(versions())
    return {"key": ref.key, "seed": seed, "content_hash": digest, "files": count,
            "bytes": size, "versions": dict(_VERSIONS)}


def _check_options(workers, backend) -> None:
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"--workers must be a positive integer, got {workers!r}")


def sensorise_dataset(input_path: str | os.PathLike, out: str | os.PathLike, sensor: str,
                      seed: int = 0, workers: int = 1, backend: str = "local",
                      ray_address: str = "local", intrinsics: tuple | None = None,
                      transform: Callable | None = None,
                      progress: Callable[[int], object] | None = None) -> SensoriseSummary:
    """Sensorise the frames of ``input_path`` missing from ``out`` and write the manifest.

    Parameters
    ----------
    input_path : path
        The dataset (:func:`benchmarks.sensorise.readers.open_input`).
    out : path
        The output BOP set (``<out>/<split>/<scene:06d>/``, ``<out>/manifest.json``).
    sensor : str
        One of :data:`benchmarks.sensorise.transform.SENSORS`.
    seed : int
        The run's seed; frame ``key`` gets ``frame_seed(seed, key)``.
    workers : int
        Local processes (``local``), or CPUs of a local Ray instance.
    backend : str
        ``local`` or ``ray``.
    ray_address : str
        ``local`` (start an instance), ``auto`` or a cluster address.
    intrinsics : (fx, fy, cx, cy), optional
        For a TUM folder without an intrinsics file.
    transform : callable, optional
        ``transform(rgb, depth, K, sensor, seed, masks=...)`` in place of
        :func:`render.sensorise` (a module-level function: it travels to the workers).
    progress : callable, optional
        Called with the number of frames to make; returns an object with ``update(n)`` and
        ``close()``.

    Returns
    -------
    SensoriseSummary

    Raises
    ------
    ValueError
        One line naming the option, file or frame, before anything is written for every
        problem the input's listing and the first frame of each scene show.
    """
    _check_options(workers, backend)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"--seed must be a non-negative integer, got {seed!r}")
    sensor_config = check_sensor(sensor)
    dataset = open_input(input_path, intrinsics)
    for ref in dataset.firsts():
        frame = dataset.read(ref)
        check_depth_in_range(frame.depth, sensor_config, frame.where, frame.units)
    out = Path(out)
    config = run_config(sensor, seed, dataset.kind, transform_name(transform))
    manifest = read_manifest(out)
    if manifest is not None and manifest["config_hash"] != config_hash(config):
        raise ValueError(f"--out {out} holds frames of another run ({manifest['config']}; this "
                         f"one {config}): use another --out, or the same --sensor and --seed")
    payload = {"input": str(input_path), "intrinsics": intrinsics, "sensor": sensor,
               "seed": seed, "transform": transform, "depth_scale": sensor_config.depth_scale}
    with dataset_lock(out, "ycbgap sensorise"):
        return _run(dataset, out, config, payload, workers, backend, ray_address, progress)


def _run(dataset, out: Path, config: dict, payload: dict, workers: int, backend: str,
         ray_address: str, progress) -> SensoriseSummary:
    """:func:`sensorise_dataset` with the lock held."""
    start = time.perf_counter()
    shutil.rmtree(out / PARTIAL, ignore_errors=True)  # leftovers of killed runs
    records = existing_records(out, read_manifest(out))
    count = done = 0
    for ref in dataset.refs():
        count += 1
        done += ref.out_key in records
    summary = SensoriseSummary(skipped=done, count=count)
    write_manifest(out, config, payload["input"], count, records)
    todo = (ref for ref in dataset.refs() if ref.out_key not in records)
    bar = progress(count - done) if progress is not None and count > done else None
    results = task_results(backend, sensorise_task, payload, out, todo, workers, ray_address) \
        if count > done else iter(())
    failure = None
    checkpoint = time.perf_counter()
    try:
        for ref, record, error in results:
            if error is not None:
                failure = getattr(error, "cause", None) or error  # Ray wraps the worker's error
                break
            records[ref.out_key] = record
            summary.generated += 1
            if bar is not None:
                bar.update(1)
            if time.perf_counter() - checkpoint > CHECKPOINT_S:
                write_manifest(out, config, payload["input"], count, records)
                checkpoint = time.perf_counter()
    finally:
        close = getattr(results, "close", None)
        if close is not None:
            close()  # drops the frames not started, waits for the running ones
        if bar is not None:
            bar.close()
        shutil.rmtree(out / PARTIAL, ignore_errors=True)
        _finish(out, config, payload["input"], count, records)
    summary.wall_s = time.perf_counter() - start
    if failure is not None:
        raise failure
    return summary


def _finish(out: Path, config: dict, input_path: str, count: int, records: dict) -> None:
    """The scene files and the manifest of what is whole (a frame that landed while the run
    was closing is hashed again)."""
    records = existing_records(out, {"frames": records})
    scenes = scene_folders(out)
    for scene in scenes:
        gather_scene(scene)
    if scenes:
        write_root_camera(out, scenes[0])
    write_manifest(out, config, input_path, count, records)
