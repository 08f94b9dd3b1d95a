"""One run at a time per dataset: a run (or a repair) holds an exclusive ``flock`` on
``<out>/.lock`` and a second one is refused."""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

LOCK = ".lock"


@contextlib.contextmanager
def dataset_lock(out: Path, command: str = "ycbgap dataset") -> Iterator[None]:
    """Hold ``<out>/.lock`` exclusively (``flock``) while the block runs (``command`` names
    the holder in the error).

    Raises
    ------
    RuntimeError
        When another run or repair of ``out`` holds it.
    """
    out.mkdir(parents=True, exist_ok=True)
    path = out / LOCK
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RuntimeError(f"{out} is in use by another {command} run (it holds {path}): "
                               "wait for it to end, or use another --out") from None
        yield
    finally:
        os.close(fd)  # releases the lock
