"""The bounded reader of sb3-adelta model files (an ``.npz`` zip of ``.npy`` arrays plus a JSON config).

A model file may come from anyone, so nothing in it is trusted before it is checked: it must be a
regular file of at most :data:`MAX_FILE_BYTES` (a FIFO or a device is refused before it is read), the
archive may hold only the members its format defines, each member's declared size must match what its
``.npy`` header implies, and every header's dtype and shape is checked against what the config allows (and
against :data:`MAX_ARRAY_BYTES`) *before* any data is read. Nothing is unpickled. Every failure is a
``ValueError`` that names the file and the field.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from dataclasses import dataclass
from typing import Any, BinaryIO

import numpy as np
from numpy.typing import NDArray

from sb3_adelta.files import open_regular

MAX_CONFIG_BYTES = 1 << 20  # the JSON config of any real model is a few KB
MAX_ARRAY_BYTES = 1 << 30  # 1 GiB per array: the node arrays of an Extra-Trees FQI at the thesis's
# largest bicycle size (50 trees over 450000 mirrored samples) are ~0.4 GiB each
MAX_HEADER_BYTES = 1 << 16  # numpy writes .npy headers of at most a few hundred bytes
MAX_FILE_BYTES = 8 * MAX_ARRAY_BYTES  # the arrays of the largest model the format holds, plus the zip's headers


class ModelFileError(ValueError):
    """A model file that is not an sb3-adelta model, or is truncated or tampered with."""


@dataclass(frozen=True)
class ArraySpec:
    """What one member may hold: a dtype kind out of ``kinds`` (numpy's ``dtype.kind`` letters) and a
    shape, exact where ``shape`` gives a number, else any length ≥ ``min_length`` (None entries)."""

    kinds: str
    shape: tuple[int | None, ...]
    min_length: int = 0


def _describe(path: Any) -> str:
    return os.fspath(path) if isinstance(path, (str, os.PathLike)) else "the model file"


class ModelArchive:
    """An open model file: :meth:`config` first, then :meth:`arrays` with what the config allows."""

    def __init__(self, path: str | os.PathLike | BinaryIO) -> None:
        self.name = _describe(path)
        self._own = isinstance(path, (str, os.PathLike))
        self._file = self._open(path)
        try:
            self._zip = zipfile.ZipFile(self._file)
        except (OSError, zipfile.BadZipFile, EOFError, ValueError, TypeError, AttributeError) as err:
            self._close_file()
            raise ModelFileError(f"{self.name} is not a readable sb3-adelta model file "
                                 f"(not an .npz archive: {err})") from err
        self._members = {info.filename: info for info in self._zip.infolist()}
        if "config.npy" not in self._members:
            self.close()
            raise ModelFileError(f"{self.name} is not an sb3-adelta model file (it has no config.npy; members "
                                 f"{sorted(self._members)[:8]})")

    def _open(self, path: str | os.PathLike | BinaryIO) -> BinaryIO:
        """A path as a regular file of at most :data:`MAX_FILE_BYTES` (a FIFO would block and a device
        never end); a file object as it is."""
        if not self._own:
            return path  # type: ignore[return-value]
        try:
            return open_regular(path, MAX_FILE_BYTES, "model file")  # type: ignore[arg-type]
        except ValueError as err:  # not a regular file, or too large: the message names the path
            raise ModelFileError(str(err)) from err
        except OSError as err:
            raise ModelFileError(f"{self.name} is not a readable sb3-adelta model file ({err})") from err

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
            value = self._read("config.npy", ArraySpec("U", ()), MAX_CONFIG_BYTES, what="config")
        except ModelFileError as err:
            reason = str(err).removeprefix(f"{self.name}: ")
            raise ModelFileError(f"{self.name} is not an sb3-adelta model file ({reason})") from err
        try:
            config = json.loads(str(value))
        except json.JSONDecodeError as err:
            raise ModelFileError(f"{self.name} is not an sb3-adelta model file (config is not JSON: {err})") from err
        if not isinstance(config, dict):
            raise ModelFileError(f"{self.name} is not an sb3-adelta model file (its config is a "
                                 f"{type(config).__name__}, not an object)")
        return config

    def arrays(self, specs: dict[str, ArraySpec]) -> dict[str, NDArray]:
        """Exactly the members ``specs`` names (no more, no fewer), each checked before it is read."""
        names = {n.removesuffix(".npy") for n in self._members} - {"config"}
        extra, missing = sorted(names - set(specs)), sorted(set(specs) - names)
        if extra or missing:
            raise ModelFileError(f"{self.name} does not hold the arrays its config describes: "
                                 + ", ".join(p for p in (f"unexpected {extra}" if extra else "",
                                                         f"missing {missing}" if missing else "") if p))
        return {name: self._read(name + ".npy", spec, MAX_ARRAY_BYTES, what=name) for name, spec in specs.items()}

    def _read(self, member: str, spec: ArraySpec, limit: int, what: str) -> NDArray:
        info = self._members.get(member)
        if info is None:
            raise ModelFileError(f"{self.name} has no member {member}")
        try:
            with self._zip.open(info) as f:
                header_bytes, dtype, shape = _header(f)
                self._check(what, spec, dtype, shape, limit)
                nbytes = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
                if info.file_size != header_bytes + nbytes:  # the zip directory's size must agree
                    raise ModelFileError(f"{self.name}: {what} declares {info.file_size} bytes, its .npy header "
                                         f"implies {header_bytes + nbytes}")
                data = f.read(nbytes)  # bounded: at most what the checked header declares
        except ModelFileError:
            raise
        except (OSError, zipfile.BadZipFile, EOFError, ValueError, RuntimeError) as err:
            raise ModelFileError(f"{self.name}: {what} is unreadable ({err})") from err
        if len(data) != nbytes:
            raise ModelFileError(f"{self.name}: {what} is truncated ({len(data)} of {nbytes} bytes)")
        return np.frombuffer(data, dtype=dtype).reshape(shape).copy()

    def _check(self, what: str, spec: ArraySpec, dtype: np.dtype, shape: tuple[int, ...], limit: int) -> None:
        if dtype.hasobject or dtype.kind not in spec.kinds or dtype.fields is not None:
            raise ModelFileError(f"{self.name}: {what} has dtype {dtype}, expected kind {spec.kinds!r} (an "
                                 "sb3-adelta model holds plain numbers and text, never objects)")
        if len(shape) != len(spec.shape) or any(
            (want is not None and got != want) or (want is None and got < spec.min_length)
            for got, want in zip(shape, spec.shape, strict=True)
        ):
            want = tuple("n" if s is None else s for s in spec.shape)
            raise ModelFileError(f"{self.name}: {what} has shape {shape}, its config allows {want}")
        nbytes = int(np.prod(shape, dtype=np.float64)) * dtype.itemsize  # float: no overflow on huge shapes
        if nbytes > limit:
            raise ModelFileError(f"{self.name}: {what} declares {nbytes:.3g} bytes, more than the {limit} allowed")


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
    """Write a model file the reader above accepts (".zip" appended if ``path`` has no suffix, as SB3)."""
    members = {**arrays, "config": np.array(json.dumps(config))}
    if isinstance(path, (str, os.PathLike)):
        path = os.fspath(path)
        if not os.path.splitext(path)[1]:
            path += ".zip"
        os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
        with open(path, "wb") as f:
            np.savez(f, **members)
    else:
        np.savez(path, **members)


__all__ = ["ArraySpec", "ModelArchive", "ModelFileError", "save_archive", "MAX_ARRAY_BYTES", "MAX_CONFIG_BYTES"]
