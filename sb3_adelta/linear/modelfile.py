"""The bounded reader of sb3-adelta model files (an ``.npz`` zip of ``.npy`` arrays plus a JSON config).

A model file may come from anyone, so nothing in it is trusted before it is checked, and everything
that bounds the work of loading it is checked before any array data is read:

- the file: a regular file (a FIFO or a device is refused unopened) of at most :data:`MAX_FILE_BYTES`;
- the zip: its end record declares at most :data:`MAX_MEMBERS` members in a central directory of at
  most :data:`MAX_DIRECTORY_BYTES`, before ``zipfile`` parses it; every member is stored or deflated,
  lies inside the file, expands at most :data:`MAX_COMPRESSION_RATIO` times (a deflated run of zeros
  expands ~1000 times), and all of them together declare at most :data:`MAX_MODEL_BYTES`;
- the arrays: exactly the members the config's format defines; every ``.npy`` header's dtype and
  shape is checked against what the config allows (lengths that several arrays share must agree) and
  against the size the zip declares for the member, for all of them, before the first is read.

The JSON config is parsed from at most :data:`MAX_CONFIG_BYTES` and may nest at most
:data:`MAX_CONFIG_DEPTH` deep. Nothing is unpickled. Every failure is a ``ValueError``
(:class:`ModelFileError`) that names the file and the field.
"""

from __future__ import annotations

import io
import json
import os
import struct
import sys
import zipfile
from dataclasses import dataclass
from typing import Any, BinaryIO

import numpy as np
from numpy.typing import NDArray

from sb3_adelta.files import open_regular, write_atomic

MAX_CONFIG_BYTES = 1 << 20  # the JSON config of any real model is a few KB
MAX_CONFIG_DEPTH = 32  # nesting of the config's JSON: a real one nests 4 deep (a basis's centres)
# all members together, uncompressed: twice the largest real model, an Extra-Trees FQI at the
# thesis's largest bicycle size (50 trees over 450000 mirrored samples, 45M nodes x 5 arrays: 1.8 GB)
MAX_MODEL_BYTES = 1 << 32
MAX_FILE_BYTES = MAX_MODEL_BYTES + (1 << 20)  # the members stored as they are, plus the zip's headers
MAX_MEMBERS = 16  # the format has at most 7: the config and the six node arrays of a forest
MAX_DIRECTORY_BYTES = 1 << 16  # the zip's central directory: about 100 bytes per member
# np.savez stores members (1:1); np.savez_compressed deflates a real forest's arrays below 20:1
MAX_COMPRESSION_RATIO = 100
RATIO_FREE_BYTES = 1 << 22  # members this small may deflate better (the config's UTF-32 text does)
MAX_HEADER_BYTES = 1 << 16  # numpy writes .npy headers of at most a few hundred bytes
_CHUNK = 1 << 20  # array data is read in pieces of this size straight into the array

_END = struct.Struct("<4s4H2LH")  # zip end record: signature, disks, entries, directory size and offset
_END64_LOCATOR = struct.Struct("<4sLQL")
_END64 = struct.Struct("<4sQ2H2L4Q")  # zip64 end record: ..., entries, directory size and offset


class ModelFileError(ValueError):
    """A model file that is not an sb3-adelta model, or is truncated or tampered with."""


@dataclass(frozen=True)
class ArraySpec:
    """What one member may hold: a dtype kind out of ``kinds`` (numpy's ``dtype.kind`` letters) and a
    shape whose entries are exact (an int), any length ≥ ``min_length`` (None), or any length
    ≥ ``min_length`` that every array naming the same dimension (a str, e.g. ``"nodes"``) shares."""

    kinds: str
    shape: tuple[int | str | None, ...]
    min_length: int = 0


@dataclass(frozen=True)
class _Declared:
    """What a member's zip entry and ``.npy`` header declare, checked."""

    info: zipfile.ZipInfo
    header_bytes: int
    dtype: np.dtype
    shape: tuple[int, ...]

    @property
    def nbytes(self) -> int:
        return self.info.file_size - self.header_bytes


def _describe(path: Any) -> str:
    return os.fspath(path) if isinstance(path, (str, os.PathLike)) else "the model file"


class ModelArchive:
    """An open model file: :meth:`config` first, then :meth:`arrays` with what the config allows."""

    def __init__(self, path: str | os.PathLike | BinaryIO) -> None:
        self.name = _describe(path)
        self._own = isinstance(path, (str, os.PathLike))
        self._file = self._open(path)
        try:
            size = self._file.seek(0, io.SEEK_END)
            if size > MAX_FILE_BYTES:
                raise ModelFileError(f"{self.name} is {size} bytes, more than the {MAX_FILE_BYTES} a model file "
                                     "may have")
            self._check_directory(size)
            self._file.seek(0)
            self._zip = zipfile.ZipFile(self._file)
        except ModelFileError:
            self._close_file()
            raise
        except (OSError, zipfile.BadZipFile, EOFError, ValueError, TypeError, AttributeError, struct.error) as err:
            self._close_file()
            raise ModelFileError(f"{self.name} is not a readable sb3-adelta model file "
                                 f"(not an .npz archive: {err})") from err
        try:
            self._members = self._check_members(size)
        except ModelFileError:
            self.close()
            raise

    def _open(self, path: str | os.PathLike | BinaryIO) -> BinaryIO:
        """A path as a regular file of at most :data:`MAX_FILE_BYTES` (a FIFO would block and a device
        never end); a file object if it can seek (its size is then known before it is read)."""
        if not self._own:
            if not (hasattr(path, "read") and hasattr(path, "seek")) or not path.seekable():  # type: ignore
                raise ModelFileError(f"{self.name} is not a readable sb3-adelta model file (load takes a path or a "
                                     f"seekable binary file, got {type(path).__name__})")
            return path  # type: ignore[return-value]
        try:
            return open_regular(path, MAX_FILE_BYTES, "model file")  # type: ignore[arg-type]
        except ValueError as err:  # not a regular file, or too large: the message names the path
            raise ModelFileError(str(err)) from err
        except OSError as err:
            raise ModelFileError(f"{self.name} is not a readable sb3-adelta model file ({err})") from err

    def _check_directory(self, size: int) -> None:
        """Bound the central directory from the zip's end record (found as ``zipfile`` finds it: at
        the very end, else the last signature in the 64 KiB a comment may take), before it is parsed."""
        tail_start = max(size - (1 << 16) - _END.size, 0)
        self._file.seek(tail_start)
        tail = self._file.read(size - tail_start)
        at = len(tail) - _END.size
        if not (at >= 0 and tail[at : at + 4] == b"PK\x05\x06" and tail[-2:] == b"\0\0"):
            at = tail.rfind(b"PK\x05\x06")
        if at < 0 or len(tail) - at < _END.size:
            raise zipfile.BadZipFile("it has no zip end record")
        declared = [_END.unpack_from(tail, at)[4:6]]  # (entries, directory bytes)
        end = tail_start + at
        if end >= _END64_LOCATOR.size + _END64.size:
            self._file.seek(end - _END64_LOCATOR.size - _END64.size)
            data = self._file.read(_END64.size + _END64_LOCATOR.size)
            if data[_END64.size : _END64.size + 4] == b"PK\x06\x07" and data[:4] == b"PK\x06\x06":
                declared.append(_END64.unpack_from(data)[7:9])
        for entries, directory in declared:
            if entries > MAX_MEMBERS or directory > MAX_DIRECTORY_BYTES:
                raise ModelFileError(f"{self.name} declares {entries} members in a {directory}-byte zip directory; "
                                     f"a model file has at most {MAX_MEMBERS} members and "
                                     f"{MAX_DIRECTORY_BYTES} directory bytes")

    def _check_members(self, size: int) -> dict[str, zipfile.ZipInfo]:
        """The zip's members by name, from the zip directory only: each within the file and the
        compression budget, all of them together within :data:`MAX_MODEL_BYTES`."""
        infos = self._zip.infolist()
        names = [info.filename for info in infos]
        if len(infos) > MAX_MEMBERS or len(set(names)) != len(names):
            raise ModelFileError(f"{self.name} has {len(infos)} members ({len(set(names))} distinct names); a model "
                                 f"file has at most {MAX_MEMBERS}, each once")
        for info in infos:
            what = f"{self.name}: member {info.filename!r}"
            if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED) or info.flag_bits & 0x1:
                raise ModelFileError(f"{what} is encrypted or compressed with method {info.compress_type}; a model "
                                     "file's members are stored or deflated")
            if info.header_offset + info.compress_size > size:
                raise ModelFileError(f"{what} declares {info.compress_size} bytes at offset {info.header_offset}, "
                                     f"past the end of the {size}-byte file")
            if info.compress_type == zipfile.ZIP_STORED and info.file_size != info.compress_size:
                raise ModelFileError(f"{what} is stored but declares {info.file_size} bytes in {info.compress_size}")
            if info.file_size > max(MAX_COMPRESSION_RATIO * info.compress_size, RATIO_FREE_BYTES):
                raise ModelFileError(f"{what} declares {info.file_size} bytes deflated into {info.compress_size}, "
                                     f"more than the {MAX_COMPRESSION_RATIO}:1 a model file's member may expand")
        total = sum(info.file_size for info in infos)
        if total > MAX_MODEL_BYTES:
            raise ModelFileError(f"{self.name} declares {total} bytes of members, more than the {MAX_MODEL_BYTES} "
                                 "a model file may hold")
        if "config.npy" not in names:
            raise ModelFileError(f"{self.name} is not an sb3-adelta model file (it has no config.npy; members "
                                 f"{sorted(names)[:8]})")
        return dict(zip(names, infos, strict=True))

    def _close_file(self) -> None:
        if self._own:
            self._file.close()

    def close(self) -> None:
        self._zip.close()
        self._close_file()

    def __enter__(self) -> ModelArchive:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def config(self) -> dict[str, Any]:
        """The JSON config, read from a 0-d unicode array of at most :data:`MAX_CONFIG_BYTES`."""
        try:
            declared = self._declare("config.npy", ArraySpec("U", ()), "config", MAX_CONFIG_BYTES, {})
            value = self._read(declared, "config")
        except ModelFileError as err:
            reason = str(err).removeprefix(f"{self.name}: ")
            raise ModelFileError(f"{self.name} is not an sb3-adelta model file ({reason})") from err
        try:
            config = json.loads(str(value))
        except json.JSONDecodeError as err:
            raise ModelFileError(f"{self.name} is not an sb3-adelta model file (config is not JSON: {err})") from err
        except ValueError:  # an integer of more digits than Python converts
            raise ModelFileError(f"{self.name}: config holds an integer too long to read (more than "
                                 f"{sys.get_int_max_str_digits()} digits)") from None
        except RecursionError:
            raise ModelFileError(f"{self.name}: config nests deeper than JSON can be parsed here; a model's "
                                 f"config nests at most {MAX_CONFIG_DEPTH} levels") from None
        if not isinstance(config, dict):
            raise ModelFileError(f"{self.name} is not an sb3-adelta model file (its config is a "
                                 f"{type(config).__name__}, not an object)")
        if _depth(config) > MAX_CONFIG_DEPTH:  # deep values would recurse in whatever reads them next
            raise ModelFileError(f"{self.name}: config nests more than {MAX_CONFIG_DEPTH} levels deep")
        return config

    def arrays(self, specs: dict[str, ArraySpec]) -> dict[str, NDArray]:
        """Exactly the members ``specs`` names (no more, no fewer): every header is checked against
        its spec, the lengths the specs share and the budget, then the data is read."""
        names = {n.removesuffix(".npy") for n in self._members} - {"config"}
        extra, missing = sorted(names - set(specs)), sorted(set(specs) - names)
        if extra or missing:
            raise ModelFileError(f"{self.name} does not hold the arrays its config describes: "
                                 + ", ".join(p for p in (f"unexpected {extra}" if extra else "",
                                                         f"missing {missing}" if missing else "") if p))
        shared: dict[str, tuple[int, str]] = {}
        declared = {name: self._declare(name + ".npy", spec, name, MAX_MODEL_BYTES, shared)
                    for name, spec in specs.items()}
        total = sum(d.nbytes for d in declared.values())
        if total > MAX_MODEL_BYTES:  # each member agrees with the zip, whose total is bounded: kept as the rule
            raise ModelFileError(f"{self.name}: its arrays declare {total} bytes, more than the {MAX_MODEL_BYTES} "
                                 "allowed")
        return {name: self._read(d, name) for name, d in declared.items()}

    def _declare(self, member: str, spec: ArraySpec, what: str, limit: int,
                 shared: dict[str, tuple[int, str]]) -> _Declared:
        """Read only ``member``'s ``.npy`` header and check it against ``spec``, the lengths named in
        ``shared`` (first array to name a dimension: its length), ``limit`` and the zip's size."""
        info = self._members.get(member)
        if info is None:
            raise ModelFileError(f"{self.name} has no member {member}")
        try:
            with self._zip.open(info) as f:
                header_bytes, dtype, shape = _header(f)
        except (OSError, zipfile.BadZipFile, EOFError, ValueError, RuntimeError, SyntaxError) as err:
            raise ModelFileError(f"{self.name}: {what} is unreadable ({err})") from err
        if dtype.hasobject or dtype.kind not in spec.kinds or dtype.fields is not None or dtype.subdtype is not None:
            raise ModelFileError(f"{self.name}: {what} has dtype {dtype}, expected kind {spec.kinds!r} (an "
                                 "sb3-adelta model holds plain numbers and text, never objects)")
        if len(shape) != len(spec.shape) or any(
            (isinstance(want, int) and got != want) or (not isinstance(want, int) and got < spec.min_length)
            for got, want in zip(shape, spec.shape, strict=True)
        ):
            want = tuple("n" if s is None else s for s in spec.shape)
            raise ModelFileError(f"{self.name}: {what} has shape {shape}, its config allows {want}")
        for got, want in zip(shape, spec.shape, strict=True):
            if isinstance(want, str):
                length, first = shared.setdefault(want, (got, what))
                if got != length:
                    raise ModelFileError(f"{self.name}: {what} has {got} {want}, {first} has {length}; "
                                         "they must agree")
        nbytes = int(np.prod(shape, dtype=object)) * dtype.itemsize  # Python ints: no overflow on huge shapes
        if nbytes > limit:
            raise ModelFileError(f"{self.name}: {what} declares {nbytes:.3g} bytes, more than the {limit} allowed")
        if info.file_size != header_bytes + nbytes:  # the zip directory's size must agree
            raise ModelFileError(f"{self.name}: {what} declares {info.file_size} bytes, its .npy header "
                                 f"implies {header_bytes + nbytes}")
        return _Declared(info, header_bytes, dtype, shape)

    def _read(self, declared: _Declared, what: str) -> NDArray:
        """The data behind a checked header, read in pieces into the array it fills."""
        out = np.empty(declared.shape, dtype=declared.dtype)
        if out.nbytes == 0:
            return out
        buffer = memoryview(out.reshape(-1).view(np.uint8))
        done = 0
        try:
            with self._zip.open(declared.info) as f:
                f.read(declared.header_bytes)
                while done < len(buffer):
                    n = f.readinto(buffer[done : done + _CHUNK])
                    if not n:
                        break
                    done += n
        except (OSError, zipfile.BadZipFile, EOFError, ValueError, RuntimeError) as err:
            raise ModelFileError(f"{self.name}: {what} is unreadable ({err})") from err
        if done != len(buffer):
            raise ModelFileError(f"{self.name}: {what} is truncated ({done} of {len(buffer)} bytes)")
        return out


def _depth(value: Any) -> int:
    """How deep JSON ``value`` nests (a scalar is 0), without recursion; counting stops past the limit."""
    deepest, stack = 0, [(value, 0)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, (dict, list)):
            deepest = max(deepest, depth + 1)
            if deepest > MAX_CONFIG_DEPTH:
                break
            stack.extend((v, depth + 1) for v in (item.values() if isinstance(item, dict) else item))
    return deepest


def _header(f: BinaryIO) -> tuple[int, np.dtype, tuple[int, ...]]:
    """Parse an ``.npy`` header from a stream without reading past it: (header bytes, dtype, shape)."""
    fmt = np.lib.format
    version = fmt.read_magic(f)
    if version not in ((1, 0), (2, 0)):  # what np.savez writes for numbers and plain text
        raise ValueError(f"unsupported .npy version {version}")
    reader = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
    shape, fortran, dtype = reader(f, max_header_size=MAX_HEADER_BYTES)
    if fortran and len(shape) > 1:
        raise ValueError("Fortran-ordered arrays are not part of the format")
    return f.tell(), np.dtype(dtype), tuple(int(d) for d in shape)


def save_archive(
    path: str | os.PathLike | io.BufferedIOBase, config: dict[str, Any], arrays: dict[str, NDArray]
) -> None:
    """Write a model file the reader above accepts (".zip" appended if ``path`` has no suffix, as SB3).

    A path is written with :func:`sb3_adelta.files.write_atomic`: a reader (or a crash) sees the old
    file or the whole new one, and a symlink at the name is replaced, its target left alone."""
    members = {**arrays, "config": np.array(json.dumps(config))}
    if not isinstance(path, (str, os.PathLike)):
        np.savez(path, **members)
        return
    path = os.fspath(path)
    if not os.path.splitext(path)[1]:
        path += ".zip"
    buffer = io.BytesIO()
    np.savez(buffer, **members)
    data = buffer.getvalue()
    del buffer  # one copy of the archive in memory while it is written, not two
    write_atomic(path, data)


__all__ = ["ArraySpec", "ModelArchive", "ModelFileError", "save_archive", "MAX_COMPRESSION_RATIO",
           "MAX_CONFIG_BYTES", "MAX_CONFIG_DEPTH", "MAX_FILE_BYTES", "MAX_MEMBERS", "MAX_MODEL_BYTES"]
