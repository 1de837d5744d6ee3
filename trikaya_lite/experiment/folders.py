"""Output folders: checked before anything is written into them, and one writer at a time (docs/reliability.md).

:func:`checked_dir` turns a bad ``--out`` (empty, a file, under a file, not writable) into one
ValueError naming it, instead of a traceback half-way through a run. :func:`locked` holds an
exclusive ``fcntl.flock`` on ``<folder>/.lock`` while a run, a pipeline or a sweep writes there, so a
second process on the same folder stops at once with a clear error instead of logging every
epoch twice. The kernel drops the lock when the holder exits, however it exits (SIGKILL too), so
a stale lock file never blocks a resume. On Windows (no ``fcntl``) folders are not locked.

A folder's kind (a training run, a pipeline, a sweep) is recorded by the spec file each kind writes
first (``run.json``, ``pipeline.json``, ``sweep.json``; a run that lost its ``run.json`` is still known by
its log and checkpoints): :func:`check_kind` refuses output of another kind.

:func:`read_regular` reads regular files only, up to a size cap (a named pipe, ``/dev/zero`` or a
folder in place of a file is refused by name instead of hanging or filling the memory), and
:func:`write_atomic` writes a file whole or not at all (temporary file, ``fsync``, ``os.replace``;
a full disk leaves the old file, names the new one and removes the temporary file).
"""

from __future__ import annotations

import os
import stat
from contextlib import contextmanager
from pathlib import Path

try:
    import fcntl
except ImportError:  # Windows
    fcntl = None

__all__ = [
    "KIND_FILES",
    "LOCK_NAME",
    "FolderInUse",
    "check_kind",
    "checked_dir",
    "folder_kinds",
    "locked",
    "read_regular",
    "write_atomic",
]

LOCK_NAME = ".lock"
# kind -> the spec file it writes first; a run is also known by its log and checkpoints (its run.json may be lost)
KIND_FILES = {"run": "run.json", "pipeline": "pipeline.json", "sweep": "sweep.json"}
RUN_TRACES = ("log.jsonl", "log.csv", "checkpoints")
KIND_HINTS = {
    "pipeline": "a pipeline's training runs are its seed_N/<branch> folders (branches full, ticket, random_short)",
    "sweep": "a sweep's pipelines are its cell folders",
    "run": "give it a folder of its own",
}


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
            raise FolderInUse(
                f"{what} {str(folder)!r} is in use by another process (it holds {path}); "
                f"wait for it to finish, or use another folder"
            ) from None
        yield path
    finally:
        os.close(fd)  # closing the descriptor releases the lock


def folder_kinds(folder) -> dict[str, str]:
    """{kind: the file that shows it} for every kind of output found in ``folder`` (empty for a new folder)."""
    folder = Path(folder)
    found = {kind: name for kind, name in KIND_FILES.items() if (folder / name).exists()}
    if "run" not in found:
        trace = next((name for name in RUN_TRACES if (folder / name).exists()), None)
        if trace is not None:
            found["run"] = trace
    return found


def check_kind(folder, kind: str, what: str = "--out") -> None:
    """A ValueError naming the evidence if ``folder`` holds output of a kind other than ``kind``."""
    if kind not in KIND_FILES:
        raise ValueError(f"kind must be one of {sorted(KIND_FILES)}, got {kind!r}")
    other = {k: name for k, name in folder_kinds(folder).items() if k != kind}
    if other:
        found, name = next(iter(other.items()))
        raise ValueError(
            f"{what} {str(folder)!r} is a {found} folder (it holds {name}), not a {kind} folder; "
            f"write the {kind} elsewhere ({KIND_HINTS[found]})"
        )


def _file_type(mode: int) -> str:
    for test, name in (
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a named pipe"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def read_regular(path, limit: int, what: str = "file") -> bytes:
    """The bytes of the regular file ``path`` (a symlink to one is fine), at most ``limit`` of them.

    A named pipe, a device (``/dev/zero``), a socket or a folder is a ValueError naming it, before anything is
    read (opening a pipe would block, reading ``/dev/zero`` would never end); so is a file over ``limit`` bytes.
    A missing file raises FileNotFoundError, as ``open`` does.
    """
    path = Path(path)
    mode = os.stat(path).st_mode

    def refuse(mode):
        raise ValueError(f"{what} {path} is {_file_type(mode)}, not a regular file; refusing to read it")

    if not stat.S_ISREG(mode):
        refuse(mode)
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))  # replaced by a pipe meanwhile: no blocking
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            refuse(info.st_mode)
        chunks, size = [], 0
        while size <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    finally:
        os.close(fd)
    if size > limit:
        raise ValueError(f"{what} {path} is larger than {limit:,} bytes, the most allowed for it; refusing to read it")
    return b"".join(chunks)


def write_atomic(path, data: bytes | str, write=None) -> None:
    """Write ``data`` (or call ``write(file)``) to ``path`` whole or not at all: temporary file, fsync, rename.

    A failure (disk full, permission) removes the temporary file, leaves any older ``path`` as it was and raises
    a ValueError naming ``path``.
    """
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "wb") as f:
            if write is not None:
                write(f)
            else:
                f.write(data.encode() if isinstance(data, str) else data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except (OSError, RuntimeError) as error:  # torch.save reports a full disk as RuntimeError 'unexpected pos'
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        reason = error.strerror if isinstance(error, OSError) and error.strerror else str(error).splitlines()[0]
        raise ValueError(f"cannot write {path}: {reason} (disk full or not writable?)") from None
