"""Writes that a crash or a full disk cannot leave half done.

A file is replaced whole (written beside it, synced, renamed over it, the
directory synced), or appended to whole (a failed append is cut back to the
file's length before it). A disk that fills (ENOSPC, or a quota's EDQUOT)
is a :class:`DiskFull` naming the path and the space the write needed,
raised after the file is back as it was.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import tempfile
from pathlib import Path

# The errors that say a file system has no room left.
NO_ROOM = (errno.ENOSPC, errno.EDQUOT)


class DiskFull(Exception):
    """A write found no room: ``path`` is as it was before the write, which
    needed ``needed_bytes``: exactly, or ``how`` ("about", "more than")."""

    def __init__(self, path: Path, needed_bytes: int, how: str = "", detail: str = ""):
        self.path, self.needed_bytes = Path(path), int(needed_bytes)
        need = f"{how} {size_text(needed_bytes)}".strip()
        super().__init__(f"no space left on the device for {path} ({need} needed)"
                         + (f"; {detail}" if detail else ""))


def is_no_room(error: BaseException) -> bool:
    """Whether ``error`` says a file system is full."""
    return isinstance(error, OSError) and error.errno in NO_ROOM


def size_text(n_bytes: float) -> str:
    """A size for people: bytes, kB or MB (powers of 1000)."""
    if n_bytes < 1000:
        return f"{int(n_bytes)} bytes"
    if n_bytes < 1e6:
        return f"{n_bytes / 1e3:.1f} kB"
    return f"{n_bytes / 1e6:.1f} MB"


def _write_all(fd: int, data: bytes) -> None:
    """Every byte of ``data`` to ``fd`` (os.write may write part)."""
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def _encoded(data: str | bytes) -> bytes:
    return data.encode() if isinstance(data, str) else data


def replace_whole(path: Path, data: str | bytes) -> None:
    """``path`` holding ``data``, or (after any failure) as it was: written
    beside it, synced, renamed over it, its directory synced. No room is a
    DiskFull, the file beside removed."""
    path, data = Path(path), _encoded(data)
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        fd = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            _write_all(fd, data)
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(temporary, path)
    except BaseException as e:
        temporary.unlink(missing_ok=True)
        if is_no_room(e):
            raise DiskFull(path, len(data)) from None
        raise
    _sync_directory(path.parent)


def append_whole(path: Path, data: str | bytes) -> None:
    """``data`` appended to ``path`` and synced, or (after any failure) the
    file cut back to its length before: a reader never sees part of it. No
    room is a DiskFull."""
    path, data = Path(path), _encoded(data)
    fd = _open_for_append(path, len(data))
    try:
        start = os.fstat(fd).st_size
        try:
            _write_all(fd, data)
            os.fsync(fd)
        except BaseException as e:
            os.ftruncate(fd, start)
            if is_no_room(e):
                raise DiskFull(path, len(data)) from None
            raise
    finally:
        os.close(fd)


def _open_for_append(path: Path, size: int) -> int:
    try:
        return os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    except OSError as e:
        if is_no_room(e):
            raise DiskFull(path, size) from None
        raise


@contextlib.contextmanager
def staged_directory(out_dir: Path, what: str = "the files"):
    """A directory beside ``out_dir`` to write ``what`` into; once the block
    ends without error, its files move into ``out_dir`` (each by a rename).
    A block that fails leaves nothing, and no room is a DiskFull."""
    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    try:
        staging = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", dir=out_dir.parent))
    except OSError as e:
        if is_no_room(e):
            raise DiskFull(out_dir, 0, "more than") from None
        raise
    try:
        yield staging
        for staged in sorted(p for p in staging.rglob("*") if p.is_file()):
            target = out_dir / staged.relative_to(staging)
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(staged, target)
    except OSError as e:
        if not is_no_room(e):
            raise
        written = sum(p.stat().st_size for p in staging.rglob("*") if p.is_file())
        raise DiskFull(out_dir, written, "more than",
                       detail=f"nothing of {what} is left; rerun it once there is room") \
            from None
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _sync_directory(directory: Path) -> None:
    # A rename is durable once its directory is synced (where it can be).
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
