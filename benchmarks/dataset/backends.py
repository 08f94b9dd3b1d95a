"""Back ends: where the scenes of a run (or any other per-item task) are made.

- ``local`` (default): a process pool of ``workers`` processes started with the ``spawn``
  method (EGL does not survive ``fork``); each worker builds its own
  :class:`~benchmarks.dataset.scene.SceneMaker` and renders one scene at a time.
- ``ray``: one Ray task per scene on an existing cluster (``address`` ``"auto"`` or
  ``"ray://host:10001"``) or on a local instance (``"local"``); tasks ask for one CPU and
  ``gpus_per_task`` GPUs. Ray is imported only here, and only by this back end.

:func:`task_results` runs any module-level task this way (``ycbgap sensorise`` runs one per
frame); :func:`scene_results` is it with the dataset's scene task.

Scenes are submitted a few per worker at a time, so memory and start-up do not grow with
``count``; local workers end with their parent (SIGTERM, a kill or a crash of the command),
so no orphan writes into a dataset after its run. Each back end yields ``(index, record,
error)`` per scene as scenes complete; closing it drops the scenes not started and waits
for the running ones.
"""

from __future__ import annotations

import contextlib
import itertools
import multiprocessing
import os
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

from .config import DatasetConfig
from .workers import THREAD_ENV, init_worker, make_scene_task, scene_maker

BACKENDS = ("local", "ray")
#: Scenes in flight per local worker (submitted, not yet done): enough to keep each worker
#: busy, few enough that memory and start-up do not grow with ``count``.
IN_FLIGHT_PER_WORKER = 4
#: Ray tasks in flight at once (the cluster schedules them; more only costs driver memory).
RAY_IN_FLIGHT = 512


def scene_results(backend: str, config: DatasetConfig, out: Path, todo: Iterator[int],
                  workers: int, ray_address: str = "local",
                  gpus_per_task: float = 0.0) -> Iterator[tuple]:
    """``(index, record, error)`` of each scene of ``todo`` made by ``backend`` (one of
    :data:`BACKENDS`), in the order they complete."""
    return task_results(backend, make_scene_task, config.to_json(), out, todo, workers,
                        ray_address, gpus_per_task, setup=scene_maker)


def task_results(backend: str, task: Callable[[object, str, object], dict], payload,
                 out: Path, todo: Iterator, workers: int, ray_address: str = "local",
                 gpus_per_task: float = 0.0,
                 setup: Callable[[object], object] | None = None) -> Iterator[tuple]:
    """``(item, record, error)`` of ``task(payload, str(out), item)`` for each item of
    ``todo`` on ``backend`` (one of :data:`BACKENDS`), in the order they complete.

    Parameters
    ----------
    task : callable
        A module-level function (it travels to the workers by name); returns the item's
        record.
    payload : object
        Plain data every task gets (the configuration).
    todo : iterator
        Items (scene indices, frame references), drawn a few per worker at a time.
    setup : callable, optional
        Called with ``payload`` once in each local worker as it starts (to build what the
        tasks share).
    """
    if backend == "local":
        return local_tasks(task, payload, out, todo, workers, setup)
    if backend == "ray":
        return ray_tasks(task, payload, out, todo, ray_address, workers, gpus_per_task)
    raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")


# ---- local: a process pool ------------------------------------------------------------------

def local_tasks(task, payload, out: Path, todo: Iterator, workers: int,
                setup=None) -> Iterator[tuple]:
    """The ``local`` back end: ``workers`` spawned processes, one thread each."""
    # Spawned workers read the thread settings as they start (before numpy loads).
    saved = {k: os.environ.get(k) for k in THREAD_ENV}
    os.environ.update({k: os.environ.get(k) or v for k, v in THREAD_ENV.items()})
    try:
        yield from _pool(task, payload, out, todo, workers, setup)
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _pool(task, payload, out: Path, todo: Iterator, workers: int, setup) -> Iterator[tuple]:
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=init_worker, initargs=(setup, payload, os.getpid()))
    pending: dict = {}  # future -> (submission number, item)
    numbers = itertools.count()
    todo = iter(todo)
    try:
        while True:
            for item in itertools.islice(todo, IN_FLIGHT_PER_WORKER * workers - len(pending)):
                pending[pool.submit(task, payload, str(out), item)] = (next(numbers), item)
            if not pending:
                break
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in sorted(done, key=lambda f: pending[f][0]):
                _, item = pending.pop(future)
                try:
                    yield item, future.result(), None
                except Exception as exc:  # noqa: BLE001 - reported per item, the run goes on
                    yield item, None, exc
    finally:
        # Interrupted or done: drop the items not started, let the running ones finish.
        pool.shutdown(wait=True, cancel_futures=True)


# ---- ray: one task per item -----------------------------------------------------------------

def import_ray():
    """The ray module, or a clear error saying how to install it."""
    try:
        import ray  # lazy: optional dependency
    except ImportError as exc:
        raise RuntimeError("the Ray back end needs ray: pip install 'ray>=2.9' "
                           f"(import failed: {exc})") from None
    return ray


@contextlib.contextmanager
def ray_session(address: str, cpus: int):
    """The ray module, connected to the cluster at ``address`` (``"auto"``, ``"ray://host:10001"``)
    or to a local instance of ``cpus`` CPUs (``"local"``) started here; a session already
    open in this process is used as it is. A session started here is shut down at the end."""
    ray = import_ray()
    started = not ray.is_initialized()
    if started:
        if address == "local":
            ray.init(num_cpus=cpus, include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
    try:
        yield ray
    finally:
        if started:
            ray.shutdown()


def ray_task(task, payload, out: str, item) -> dict:
    """``task(payload, out, item)`` in a Ray worker: a task given a GPU renders on it
    (pyrender's EGL device index, set before this process's first renderer)."""
    import ray  # lazy: optional dependency

    gpus = ray.get_gpu_ids()
    if gpus and "EGL_DEVICE_ID" not in os.environ:
        os.environ["EGL_DEVICE_ID"] = str(int(gpus[0]))
    return task(payload, out, item)


def ray_tasks(task, payload, out: Path, todo: Iterator, address: str, workers: int,
              gpus_per_task: float) -> Iterator[tuple]:
    """The ``ray`` back end: tasks of one CPU and ``gpus_per_task`` GPUs on the cluster at
    ``address`` (``"local"``: a local instance of ``workers`` CPUs, shut down at the end)."""
    with ray_session(address, workers) as ray:
        pending: dict = {}
        try:
            remote = ray.remote(ray_task).options(num_cpus=1, num_gpus=gpus_per_task, max_retries=2)
            shared = ray.put(payload)
            todo = iter(todo)
            while True:
                for item in itertools.islice(todo, RAY_IN_FLIGHT - len(pending)):
                    pending[remote.remote(task, shared, str(out), item)] = item
                if not pending:
                    break
                done, _ = ray.wait(list(pending), num_returns=min(len(pending), 64), timeout=1.0)
                for ref in done:
                    item = pending.pop(ref)
                    try:
                        yield item, ray.get(ref), None
                    except Exception as exc:  # noqa: BLE001 - reported per item
                        yield item, None, exc
        finally:
            for ref in pending:  # interrupted: the cluster drops the items not yet made
                ray.cancel(ref)
