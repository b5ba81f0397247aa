"""Reading inputs and writing outputs safely: every output is written to a temporary file in its
folder and renamed over its name (a reader sees the old file or the new one, never half of one, and
a symlink at the name is replaced, never followed); nothing is read from or appended to a file
through a symlink in an output folder, and inputs are regular files whose size is known before they
are read (a FIFO or a device would hang or never end). JSON is written and read strictly (RFC 8259:
UTF-8, finite numbers only). Every failure is one ``ValueError`` or ``OSError`` line naming the path."""

from __future__ import annotations

import errno
import io
import json
import math
import os
import re
import stat
import tempfile
from pathlib import Path
from typing import Any, BinaryIO

__all__ = ["MAX_JSON_DEPTH", "SymlinkError", "append_lines", "open_regular", "parse_json", "read_json",
           "read_regular", "refuse_symlink", "save_figure", "write_atomic", "write_json"]

MAX_JSON_DEPTH = 64  # nesting of a JSON input: far beyond any config or record, far below Python's recursion limit


class SymlinkError(ValueError):
    """A path in an output folder is a symbolic link, which sb3-adelta never reads or appends through."""


def refuse_symlink(path: str | os.PathLike) -> Path:
    """``path``, unless it is a symbolic link (a SymlinkError naming it)."""
    path = Path(path)
    if path.is_symlink():
        raise SymlinkError(f"{path} is a symbolic link; sb3-adelta does not read or write an output "
                           "folder's files through a link (remove it or use another folder)")
    return path


def make_folder(path: str | os.PathLike) -> Path:
    """``path`` as a folder (made with its parents if missing), unless it is a symbolic link: the files
    written into a linked folder would land wherever the link points."""
    path = refuse_symlink(path)
    path.mkdir(parents=True, exist_ok=True)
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


def write_json(path: str | os.PathLike, obj: Any, indent: int | None = 1) -> Path:
    """:func:`write_atomic` of ``obj`` as strict JSON. NaN, which the statistics give for a mean of
    nothing, is written as null (JSON has no NaN); an infinity is refused, naming where it is."""
    text = json.dumps(_nan_to_null(obj, "$"), indent=indent, allow_nan=False)
    return write_atomic(path, text + "\n")


def _nan_to_null(obj: Any, where: str) -> Any:
    if isinstance(obj, float):
        if math.isnan(obj):
            return None
        if math.isinf(obj):
            raise ValueError(f"{where} is {obj}; JSON numbers must be finite")
        return obj
    if isinstance(obj, dict):
        return {k: _nan_to_null(v, f"{where}[{k!r}]") for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_nan_to_null(v, f"{where}[{i}]") for i, v in enumerate(obj)]
    return obj


class _NotFinite(ValueError):
    """A number that JSON input may not hold: NaN, Infinity, or one beyond a float's range."""


def _refuse_constant(name: str) -> None:
    raise _NotFinite(f"{name} is not a JSON number; numbers must be finite")


def _finite_float(text: str) -> float:
    value = float(text)
    if value - value != 0.0:  # inf - inf is nan
        raise _NotFinite(f"{text} is beyond the range of a float; numbers must be finite")
    return value


_JSON_STRING = re.compile(rb'"[^"\\]*(?:\\.[^"\\]*)*"')
_INNERMOST = re.compile(rb"\[\]|\{\}")
_NOT_BRACKETS = bytes(range(256)).translate(None, b"[]{}")


def _depth(data: bytes) -> int:
    """The nesting of valid JSON (up to one past MAX_JSON_DEPTH): how many passes, each removing every
    innermost [] and {}, leave no bracket; in C, not by walking the parsed value."""
    brackets = _JSON_STRING.sub(b"", data).translate(None, _NOT_BRACKETS)
    depth = 0
    while brackets and depth <= MAX_JSON_DEPTH:
        brackets = _INNERMOST.sub(b"", brackets)
        depth += 1
    return depth


def parse_json(data: bytes, where: str) -> Any:
    """``data`` as strict JSON: UTF-8 text whose numbers are all finite (no NaN, Infinity or 1e999),
    nested at most :data:`MAX_JSON_DEPTH` levels. Any failure is one ValueError starting with ``where``
    (a file, or a file and line)."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ValueError(f"{where}: not UTF-8 text (byte {err.start}: {data[err.start:err.start + 1]!r}); "
                         "JSON is UTF-8") from None
    deep = ValueError(f"{where}: nested deeper than the {MAX_JSON_DEPTH} levels JSON input may have")
    try:
        value = json.loads(text, parse_constant=_refuse_constant, parse_float=_finite_float)
    except RecursionError:
        raise deep from None
    except _NotFinite as err:
        raise ValueError(f"{where}: {err}") from None
    except ValueError as err:  # not JSON, or an integer longer than Python converts
        raise ValueError(f"{where}: not valid JSON ({err})") from None
    if _depth(data) > MAX_JSON_DEPTH:
        raise deep
    return value


def read_json(path: str | os.PathLike, limit: int, what: str = "JSON file", follow_symlinks: bool = False) -> Any:
    """:func:`read_regular` (no symlink unless ``follow_symlinks``), then :func:`parse_json`."""
    return parse_json(read_regular(path, limit, what, follow_symlinks), str(path))
