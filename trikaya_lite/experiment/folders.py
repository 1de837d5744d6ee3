"""Output folders: checked before anything is written into them, and one writer at a time (docs/reliability.md).

:func:`checked_dir` turns a bad ``--out`` (empty, a file, under a file, not writable) into one
ValueError naming it, instead of a traceback half-way through a run. :func:`locked` holds an
exclusive ``fcntl.flock`` on ``<folder>/.lock`` while a run, a pipeline or a sweep writes there, so a
second process on the same folder stops at once with a clear error instead of logging every
epoch twice. The kernel drops the lock when the holder exits, however it exits (SIGKILL too), so
a stale lock file never blocks a resume. On Windows (no ``fcntl``) folders are not locked.
"""
from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path

try:
    import fcntl
except ImportError:  # Windows
    fcntl = None

__all__ = ["LOCK_NAME", "FolderInUse", "checked_dir", "locked"]

LOCK_NAME = ".lock"


class FolderInUse(ValueError):
    """Another process holds the lock of a run, pipeline or sweep folder."""


def checked_dir(out, what: str = "--out") -> Path:
    """``out`` as a Path, created with its parents if missing; a one-line ValueError if it cannot hold a run."""
    if out is None or not str(out).strip():
        # Path("") is the current directory: a whole run would be written there
        raise ValueError(f"{what} must name a folder, got {str(out)!r}")
    path = Path(out)
    existing = next(p for p in (path, *path.parents) if p.exists())  # "." or "/" at the latest
    if existing.exists() and not existing.is_dir():
        where = "is a file" if existing == path else f"lies under {str(existing)!r}, which is a file"
        raise ValueError(f"{what} {str(path)!r} {where}, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ValueError(f"cannot create {what} {str(path)!r}: {error.strerror or error}") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise ValueError(f"{what} {str(path)!r} is not writable: permission denied")
    return path


@contextmanager
def locked(folder, what: str = "folder"):
    """Hold the exclusive lock of ``folder`` (which must exist) for the ``with`` block.

    A second holder, in another process or through another call in this one, gets
    :class:`FolderInUse` at once (no waiting): two writers would interleave their files.
    """
    path = Path(folder) / LOCK_NAME
    if fcntl is None:
        yield path
        return
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as error:
        raise ValueError(f"cannot create the lock file {path}: {error.strerror or error}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise FolderInUse(f"{what} {str(folder)!r} is in use by another process (it holds {path}); "
                              f"wait for it to finish, or use another folder") from None
        yield path
    finally:
        os.close(fd)  # closing the descriptor releases the lock
