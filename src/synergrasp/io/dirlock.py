"""One run at a time per output directory: an exclusive lock on a hidden file in it.

A run that writes into a directory (the planner's ``--out``) holds ``DIR/.synergrasp.lock``
locked (``fcntl.flock``, exclusive, not waiting) from before it touches the directory until it
returns. A second run started in the same directory, with or without ``--resume``, then stops
at once with the first one's process id instead of deleting the first one's temporary files
mid-write or writing the same files beside it; only the run holding the lock removes the
temporaries a killed run left (:func:`synergrasp.plan.store.prepare`).

Why ``flock`` and not a pid file: the kernel releases the lock when the process holding it
ends, however it ends (an exception, SIGKILL, a power cut), so a crashed run never blocks its
own ``--resume``, and no stale pid has to be judged alive or dead (a pid is reused). The file
itself stays (its content is the last holder's pid, for the message) and is locked again by
the next run: it is never deleted, because a run could otherwise lock a file another has just
unlinked while a third creates and locks a new one. The descriptor is closed in a child process
that executes a program (``os.open``'s default since Python 3.4, PEP 446: Dask's workers are
spawned, its default), but a child only forked shares the open file and so the lock, until it
ends too. ``flock`` is per open file: two runs in
one process (two threads, two calls) exclude each other too. Where ``fcntl`` does not exist
(Windows) no lock is taken.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import InputError

try:
    import fcntl
except ImportError:  # pragma: no cover (Windows: no flock; the directory is not locked)
    fcntl = None

#: What a run started in a directory another run holds is told to do (plan and sweep alike).
BUSY = (
    "wait for it to end, or stop it and pass --resume (a stopped run's lock ends with its "
    "process); or choose another --out"
)

#: The lock file's name in the directory (hidden: Parquet readers and globs skip it).
LOCK_NAME = ".synergrasp.lock"


class DirectoryLock:
    """A held :func:`lock_directory` lock; :meth:`release` (or the ``with`` block's end) frees it."""

    def __init__(self, fd: int | None, path: Path):
        self._fd, self.path = fd, path

    def release(self) -> None:
        """Unlock and close (closing releases a ``flock``); a second call does nothing."""
        fd, self._fd = self._fd, None
        if fd is not None:
            os.close(fd)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def _holder(fd: int) -> str:
    """The pid the holder wrote into the lock file ("unknown" while it is being written)."""
    text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
    return text if text.isdigit() else "unknown"


def lock_directory(out, who: str, hint: str = BUSY, dataset: bool = False) -> DirectoryLock:
    """Create ``out`` if needed and lock it for this process, or raise :class:`InputError`
    ``"<who>: <out> is in use by another run (pid N); <hint>"`` if another run holds it.

    ``dataset``: ``out`` is itself a dataset read whole (a sweep's chunks: polars reads every
    file of a directory, hidden ones too), so no file is put in it, nor beside it (its parent
    may not be writable, and may itself be read as a dataset of several sweeps): the lock is
    taken on the directory itself, which records no pid (the message then names none)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    path = out if dataset else out / LOCK_NAME
    if fcntl is None:  # pragma: no cover
        return DirectoryLock(None, path)
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY) if dataset else _open_lock_file(path)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        pid = "" if dataset else f" (pid {_holder(fd)})"
        os.close(fd)
        raise InputError(f"{who}: {out} is in use by another run{pid}; {hint}") from None
    except OSError as exc:  # e.g. ENOLCK: a file system without locks
        os.close(fd)
        raise InputError(
            f"{who}: cannot lock {path} ({exc.strerror}); choose an output directory on a "
            "local disk"
        ) from None
    if not dataset:
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        except BaseException:  # e.g. a full disk: no lock left held by a descriptor lost here
            os.close(fd)
            raise
    return DirectoryLock(fd, path)


def _open_lock_file(path: Path) -> int:
    """The lock file opened for reading and writing (created if needed)."""
    try:
        return os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except PermissionError as exc:
        raise InputError(
            f"cannot open the lock file {path} ({exc.strerror}): another user's run left it; "
            "choose another output directory or make the file writable"
        ) from None
