"""The sensorise workers' malloc settings: set once, where glibc's mallopt is there."""

from __future__ import annotations

import platform

import pytest

from benchmarks.sensorise import allocator


def test_freed_memory_is_kept_once_per_process(monkeypatch):
    calls = []
    monkeypatch.setattr(allocator, "_mallopt", lambda param, value: calls.append((param, value)) or True)
    allocator.keep_freed_memory.cache_clear()
    try:
        assert allocator.keep_freed_memory() and allocator.keep_freed_memory()
    finally:
        allocator.keep_freed_memory.cache_clear()
    assert calls == [(allocator._M_MMAP_THRESHOLD, allocator.MMAP_THRESHOLD),
                     (allocator._M_TRIM_THRESHOLD, allocator.TRIM_THRESHOLD)]


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's")
def test_glibc_takes_the_settings():
    assert allocator._mallopt(allocator._M_MMAP_THRESHOLD, allocator.MMAP_THRESHOLD)
    assert allocator._mallopt(allocator._M_TRIM_THRESHOLD, allocator.TRIM_THRESHOLD)
