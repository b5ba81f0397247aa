"""Reading inputs and writing outputs safely: every output is written to a temporary file in its
folder and renamed over its name (a reader sees the old file or the new one, never half of one, and
a symlink at the name is replaced, never followed); nothing is read from or appended to a file
through a symlink in an output folder, and inputs are regular files whose size is known before they
are read (a FIFO or a device would hang or never end). Every failure is one ``ValueError`` or
``OSError`` line naming the path."""

from __future__ import annotations

import errno
import io
import os
import stat
import tempfile
from pathlib import Path
from typing import Any, BinaryIO

__all__ = ["SymlinkError", "append_lines", "open_regular", "read_regular", "refuse_symlink", "save_figure",
           "write_atomic"]


class SymlinkError(ValueError):
    """A path in an output folder is a symbolic link, which sb3-adelta never reads or appends through."""


def refuse_symlink(path: str | os.PathLike) -> Path:
    """``path``, unless it is a symbolic link (a SymlinkError naming it)."""
    path = Path(path)
    if path.is_symlink():
        raise SymlinkError(f"{path} is a symbolic link; sb3-adelta does not read or write an output "
                           "folder's files through a link (remove it or use another folder)")
    return path


def write_atomic(path: str | os.PathLike, data: str | bytes) -> Path:
    """Write ``data`` to ``path`` by a temporary file in its folder and an atomic rename.

    The folder is created if missing. A symlink at ``path`` is replaced by the new file, its target is
    left untouched; a crash leaves the old file (or none), never a partial one."""
    path = Path(path)
    if not isinstance(data, (str, bytes, bytearray, memoryview)):
        raise TypeError(f"write_atomic writes text or bytes, got {type(data).__name__}")
    payload = data.encode() if isinstance(data, str) else bytes(data)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.is_dir() and not path.is_symlink():
        raise IsADirectoryError(f"{path} is a directory; cannot write a file there")
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(payload)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644 & ~_umask())  # mkstemp creates 0600; outputs are ordinary files
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def save_figure(fig: Any, path: str | os.PathLike, **kwargs: Any) -> Path:
    """``fig.savefig`` into memory, then :func:`write_atomic` (the format from ``path``'s suffix)."""
    path = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format=path.suffix.lstrip(".") or "png", **kwargs)
    return write_atomic(path, buf.getvalue())


def append_lines(path: str | os.PathLike, lines: list[bytes], repair: bool = False) -> None:
    """Append ``lines`` to ``path`` (created if missing), one ``os.write`` each, then fsync.

    Refuses a symlink at ``path`` (``O_NOFOLLOW``) and anything but a regular file. With ``repair``
    the appends hold an exclusive ``flock`` on the file, and a torn last line (a writer killed in the
    middle of one) is cut off first, so the new lines start on a line of their own; readers never
    need to change the file."""
    path = Path(path)
    try:
        fd = os.open(path, (os.O_RDWR if repair else os.O_WRONLY) | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW, 0o644)
    except OSError as err:
        if err.errno == errno.ELOOP:
            refuse_symlink(path)
        raise
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise ValueError(f"{path} is not a regular file; cannot append records to it")
        if repair:
            _lock(fd)  # released when the descriptor is closed
            _cut_torn_line(fd)
        for line in lines:
            n = os.write(fd, line)
            if n != len(line):  # a short write on a regular file means a full disk or similar
                raise OSError(f"short write to {path} ({n} of {len(line)} bytes)")
        os.fsync(fd)
    finally:
        os.close(fd)


def _lock(fd: int) -> None:
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock; one writer at a time is the caller's to keep
        return
    fcntl.flock(fd, fcntl.LOCK_EX)


def _cut_torn_line(fd: int, block: int = 1 << 16) -> None:
    """Truncate the file at ``fd`` after its last newline, if it does not end with one."""
    end = os.fstat(fd).st_size
    if end == 0 or os.pread(fd, 1, end - 1) == b"\n":
        return
    pos = end
    while pos > 0:
        start = max(0, pos - block)
        found = os.pread(fd, pos - start, start).rfind(b"\n")
        if found >= 0:
            os.ftruncate(fd, start + found + 1)
            return
        pos = start
    os.ftruncate(fd, 0)


def open_regular(path: str | os.PathLike, limit: int, what: str = "file",
                 follow_symlinks: bool = True) -> BinaryIO:
    """``path`` opened for reading in binary, if it is a regular file of at most ``limit`` bytes.

    A FIFO, a device or a directory is refused before anything is read (``O_NONBLOCK`` so that opening
    a FIFO does not wait for a writer); with ``follow_symlinks=False`` a symlink is refused too."""
    path = Path(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | (0 if follow_symlinks else os.O_NOFOLLOW)
    try:
        fd = os.open(path, flags)
    except OSError as err:
        if err.errno == errno.ELOOP and not follow_symlinks:
            refuse_symlink(path)
        raise
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise ValueError(f"{path} is not a regular file; a {what} must be one")
        if info.st_size > limit:
            raise ValueError(f"{path} is {info.st_size} bytes, more than the {limit} bytes a {what} may have")
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_regular(path: str | os.PathLike, limit: int, what: str = "file", follow_symlinks: bool = True) -> bytes:
    """The bytes of :func:`open_regular`'s file, read to at most ``limit`` bytes."""
    with open_regular(path, limit, what, follow_symlinks) as f:
        data = f.read(limit + 1)
    if len(data) > limit:  # the file grew while it was read
        raise ValueError(f"{Path(path)} is more than the {limit} bytes a {what} may have")
    return data
