"""Keeping freed memory in the process: the frame-sized arrays of a sensorised frame are
allocated and freed several dozen times a frame, and glibc's malloc by default hands each
one to the kernel with its own mapping and takes it back when freed, so that every new array
faults its pages in afresh (about 20 ms of a 640x480 frame with colour, a sixth of it).
Raising the size from which it maps and the free memory it keeps makes them reuse the
heap: the memory held stays that of the largest frame (bounded, whatever the dataset's
size), the time goes.
"""

from __future__ import annotations

import ctypes
import functools

#: mallopt's parameters (glibc's malloc.h).
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
#: Allocations from this size get their own mapping, bytes: 32 MiB, glibc's largest (a
#: 640x480 float64 colour image is 7.4 MB; a 1920x1080 one 50 MB, mapped as before).
MMAP_THRESHOLD = 32 << 20
#: Free memory at the heap's top kept rather than returned, bytes (256 MiB).
TRIM_THRESHOLD = 256 << 20


@functools.cache
def keep_freed_memory() -> bool:
    """Set :data:`MMAP_THRESHOLD` and :data:`TRIM_THRESHOLD` in this process's malloc, once;
    whether they are set (False where the C library has no glibc ``mallopt``: the default
    allocator stays, only slower)."""
    return _mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD) and _mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD)


def _mallopt(param: int, value: int) -> bool:
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    return mallopt(param, value) == 1
