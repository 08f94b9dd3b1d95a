"""The process that makes scenes: one :class:`SceneMaker` per configuration and process, one
thread per process, and an end with the parent.

Every back end makes scene ``i`` by :func:`make_scene_task` in a worker set up here, so the
output is the same whatever the back end or the number of workers.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time

from threadpoolctl import threadpool_limits

from sim.serialize import dumps

from .config import DatasetConfig
from .scene import SceneMaker

#: One thread per worker process: Mesa llvmpipe's rasteriser, OpenMP and BLAS. Parallelism
#: comes from the workers; the same thread counts in every run also keep floating-point
#: reductions, hence the bytes, the same whatever the number of workers.
THREAD_ENV = {"LP_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
              "MKL_NUM_THREADS": "1"}
#: Linux prctl option: the signal a process gets when its parent ends (linux/prctl.h).
PR_SET_PDEATHSIG = 1

_MAKERS: dict[str, SceneMaker] = {}


def one_thread() -> None:
    """Run this process single-threaded (:data:`THREAD_ENV`, the BLAS and OpenMP pools,
    torch)."""
    for name, value in THREAD_ENV.items():
        os.environ.setdefault(name, value)
    threadpool_limits(1)
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)


def scene_maker(config_json: dict) -> SceneMaker:
    """This process's SceneMaker of a configuration (built on first use)."""
    key = dumps(config_json)  # validated once per process, not once per scene
    if key not in _MAKERS:
        os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
        one_thread()
        _MAKERS[key] = SceneMaker(DatasetConfig.from_json(config_json))
    return _MAKERS[key]


def init_worker(setup, payload, parent: int) -> None:
    """Set up a local worker process: end with ``parent``, then ``setup(payload)`` (the
    dataset's builds the SceneMaker) or, without one, one thread."""
    _end_with_parent(parent)
    if setup is None:
        one_thread()
    else:
        setup(payload)


def _end_with_parent(parent: int) -> None:
    """End this worker when its parent ends, however it ends: Linux's PR_SET_PDEATHSIG
    (SIGTERM to this process), elsewhere a thread that watches the parent's pid."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        armed = libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0) == 0
    except (OSError, AttributeError):
        armed = False
    if not armed:
        threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    if os.getppid() != parent:  # it ended before the signal was armed
        os._exit(1)


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(1)


def make_scene_task(config_json: dict, out: str, index: int) -> dict:
    """Make one scene (the unit of work of every back end)."""
    return scene_maker(config_json).make(out, index)
