"""Atomic file writes: a file exists complete or not at all (sweep chunks, planner candidates).

The data go to a hidden temporary file beside the target (its name starts with a dot, so
Parquet readers skip it), are flushed to disk (fsync) and renamed into place (``os.replace``,
atomic on POSIX), and the directory is flushed too.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path


def fsync_path(path: Path) -> None:
    """Flush a file's or a directory's data to disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_write_bytes(path: Path, write: Callable[[Path], object]) -> None:
    """Write ``path`` atomically: ``write(tmp)`` to a hidden file beside it, fsync, rename."""
    tmp = path.parent / f".{path.name}.{os.getpid()}.tmp"
    write(tmp)
    fsync_path(tmp)
    os.replace(tmp, path)
    fsync_path(path.parent)
