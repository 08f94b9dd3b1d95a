"""Content hash of a scene folder (or of named files under a folder): SHA-256 over the files'
sorted relative paths and bytes."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

_CHUNK = 1 << 20


def hash_scene_dir(folder: str | os.PathLike) -> tuple[str, int, int]:
    """Hash every file under ``folder``.

    Each file contributes its relative POSIX path, a NUL, its size as 8 little-endian bytes
    and its bytes, in sorted path order, so renaming, adding, removing or changing any file
    changes the hash.

    Returns
    -------
    (hex digest, number of files, total bytes)
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"no such scene folder: {folder}")
    paths = [p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()]
    return hash_files(folder, paths)


def hash_files(root: str | os.PathLike, paths) -> tuple[str, int, int]:
    """Hash the files ``paths`` (relative POSIX paths under ``root``) as
    :func:`hash_scene_dir` hashes a folder's: each contributes its path, a NUL, its size as
    8 little-endian bytes and its bytes, in sorted path order.

    Returns
    -------
    (hex digest, number of files, total bytes)

    Raises
    ------
    FileNotFoundError
        Naming a file that is not there.
    """
    root = Path(root)
    digest = hashlib.sha256()
    total = 0
    names = sorted(set(paths))
    for name in names:
        path = root / name
        size = path.stat().st_size
        _update_header(digest, name, size)
        with open(path, "rb") as fh:
            while chunk := fh.read(_CHUNK):
                digest.update(chunk)
        total += size
    return digest.hexdigest(), len(names), total


def hash_contents(files: dict[str, bytes]) -> tuple[str, int, int]:
    """The hash :func:`hash_files` gives files holding ``files`` (relative POSIX path to
    bytes), from the bytes in memory.

    Returns
    -------
    (hex digest, number of files, total bytes)
    """
    digest = hashlib.sha256()
    total = 0
    for name in sorted(files):
        data = files[name]
        _update_header(digest, name, len(data))
        digest.update(data)
        total += len(data)
    return digest.hexdigest(), len(files), total


def _update_header(digest, name: str, size: int) -> None:
    """A file's part of the hash before its bytes: its path, a NUL, its size (8 bytes, little
    endian)."""
    digest.update(name.encode("utf-8") + b"\0")
    digest.update(size.to_bytes(8, "little"))
