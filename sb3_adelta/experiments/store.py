"""The results store of a sweep: its folder, the manifest, the results file and the lock, and the
:class:`Unit` each record belongs to (its size, repeat and seed: a record's identity).

Layout of a sweep folder ``out``::

    sweep.json      {"config": ..., "sizes": [...], "repeats": R, "base_seed": s}
    results.jsonl   one JSON record per finished unit ("size", "repeat", "seed", metrics ...)
    .sweep.lock     held (flock) while a sweep runs in the folder

Only the sweep's main process writes here (:func:`sb3_adelta.experiments.sweep.run_sweep`). A record is
appended as one line per ``os.write``, so a kill leaves whole lines and at most a partial last
line: a reader ignores it and never changes the file, the next append cuts it under the file's lock,
and a killed sweep resumes with nothing lost or doubled. Nothing is read, appended or locked through a
symlink, and the manifest is written atomically (:mod:`sb3_adelta.files`).
"""

from __future__ import annotations

import errno
import json
import os
import stat
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sb3_adelta.envs.checks import is_int
from sb3_adelta.files import append_lines, read_regular, refuse_symlink, write_atomic

__all__ = [
    "KEY_FIELDS",
    "LOCK_FILE",
    "RESULTS_FILE",
    "SWEEP_FILE",
    "ResultsFile",
    "SweepBusyError",
    "Unit",
    "hold_lock",
    "json_roundtrip",
    "load_records",
    "record_key",
    "to_jsonable",
    "unit_seed",
    "update_manifest",
]

SWEEP_FILE = "sweep.json"
RESULTS_FILE = "results.jsonl"
LOCK_FILE = ".sweep.lock"
KEY_FIELDS = ("size", "repeat", "seed")  # every record has them: they name its unit
MANIFEST_LIMIT = 64 << 20  # bytes of sweep.json: a config and up to a million sizes
RESULTS_LIMIT = 4 << 30  # bytes of results.jsonl: it is read whole, and held in memory as records


@dataclass(frozen=True)
class Unit:
    """One cell of the sweep: a training-set size and the index of an independent sample set."""

    size: int  # training-set size (e.g. number of episodes)
    repeat: int  # index of the independent sample set, 0..repeats-1
    seed: int  # unit_seed(base_seed, size, repeat)

    @property
    def key(self) -> tuple[int, int]:
        return self.size, self.repeat


def unit_seed(base_seed: int, size: int, repeat: int) -> int:
    """The seed of unit (size, repeat): a hash of the three numbers only, so it does not depend on
    the order units run in, on chunking, on workers or on which other sizes are in the sweep."""
    return int(np.random.SeedSequence([int(base_seed), int(size), int(repeat)]).generate_state(1, np.uint32)[0])


class SweepBusyError(RuntimeError):
    """Another sweep holds the output folder's lock."""


def to_jsonable(obj: Any, _where: str = "record") -> Any:
    """``obj`` with numpy scalars/arrays and tuples turned into plain Python numbers and lists.

    Raises TypeError naming where in the record an unsupported value sits."""
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind not in "biuf":
            raise TypeError(f"{_where}: numpy array of dtype {obj.dtype} is not JSON-serialisable")
        return obj.tolist()  # one C call, not a Python loop over the elements
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item(), _where)
    if isinstance(obj, Mapping):
        out = {}
        for k, v in obj.items():
            k = k.item() if isinstance(k, np.generic) else k
            if not isinstance(k, str):
                # json would silently turn the key into a string and a reload would not match
                raise TypeError(f"{_where}: key {k!r} is not a string")
            out[k] = to_jsonable(v, f"{_where}[{k!r}]")
        return out
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v, f"{_where}[{i}]") for i, v in enumerate(obj)]
    raise TypeError(f"{_where}: {type(obj).__name__} {obj!r} is not JSON-serialisable")


def record_key(rec: Any, where: str) -> tuple[int, int]:
    """The (size, repeat) of a record; ValueError naming ``where`` if it lacks its int key fields."""
    if not isinstance(rec, dict) or any(not is_int(rec.get(f)) for f in KEY_FIELDS):
        raise ValueError(f"{where}: a record needs int fields {KEY_FIELDS}, got {str(rec)[:200]}")
    return rec["size"], rec["repeat"]


class ResultsFile:
    """JSON-lines results: one record (dict) per finished unit, keys include "size", "repeat", "seed".

    Only one process writes it (the sweep's main process). Each record is one line written by a
    single ``os.write`` to an ``O_APPEND`` descriptor. A reader sees whole lines and, while a record
    is being written or after a kill in the middle of one, a last line without its newline, which
    :meth:`load` leaves out and leaves in the file; :meth:`append` cuts it under the file's lock
    before it writes."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)

    def load(self) -> dict[tuple[int, int], dict]:
        """(size, repeat) -> record, of every whole line; the file is not changed."""
        try:
            data = read_regular(self.path, RESULTS_LIMIT, "results file", follow_symlinks=False)
        except FileNotFoundError:
            return {}
        records: dict[tuple[int, int], dict] = {}
        start, lineno = 0, 0
        while (stop := data.find(b"\n", start)) >= 0:  # a last line without its newline is still being written
            line, start, lineno = data[start:stop], stop + 1, lineno + 1
            if not line.strip():
                continue
            where = f"{self.path}:{lineno}"
            try:
                rec = json.loads(line)
            except json.JSONDecodeError as exc:
                raise ValueError(f"{where}: not a JSON record ({exc}); the results file is corrupt") from exc
            key = record_key(rec, where)
            if key in records:
                raise ValueError(
                    f"{where}: unit size={key[0]} repeat={key[1]} appears twice in the results file; "
                    "it must appear once (was the sweep run twice at the same time?)"
                )
            records[key] = rec
        return records

    def append(self, records: list[dict]) -> None:
        """Append the records, one line each, and fsync so they survive a crash of the machine."""
        if not records:
            return
        lines = [(json.dumps(to_jsonable(r), separators=(",", ":")) + "\n").encode() for r in records]
        append_lines(self.path, lines, repair=True)


def load_records(out: str | os.PathLike) -> list[dict]:
    """The records of a sweep (``out`` directory or its results.jsonl), sorted by (size, repeat)."""
    path = Path(out)
    if path.is_dir():
        path = path / RESULTS_FILE
    if not os.path.lexists(path):
        raise FileNotFoundError(f"no results file at {path}")
    recs = ResultsFile(path).load()
    return [recs[k] for k in sorted(recs)]


def json_roundtrip(obj: Any, name: str) -> Any:
    """What ``obj`` looks like after being stored and read back (tuples become lists, ...)."""
    try:
        return json.loads(json.dumps(to_jsonable(obj, name)))
    except TypeError as exc:
        raise ValueError(f"{name} must be JSON-serialisable: {exc}") from exc


def _diff(stored: Any, given: Any, where: str = "config") -> list[str]:
    if isinstance(stored, dict) and isinstance(given, dict):
        out = []
        for k in sorted(set(stored) | set(given)):
            if k not in given:
                out.append(f"{where}[{k!r}] missing (stored {stored[k]!r})")
            elif k not in stored:
                out.append(f"{where}[{k!r}] is new (given {given[k]!r})")
            else:
                out += _diff(stored[k], given[k], f"{where}[{k!r}]")
        return out
    return [] if stored == given else [f"{where}: stored {stored!r}, given {given!r}"]


def update_manifest(out: Path, config: Any, sizes: list[int], repeats: int, base_seed: int) -> None:
    """Write sweep.json, or check it against the given sweep and grow its grid."""
    path = out / SWEEP_FILE
    if os.path.lexists(path):
        stored = json.loads(read_regular(path, MANIFEST_LIMIT, "sweep manifest", follow_symlinks=False))
        problems = _diff(stored.get("config"), config)
        if stored.get("base_seed") != base_seed:
            problems.append(f"base_seed: stored {stored.get('base_seed')!r}, given {base_seed!r}")
        if problems:
            raise ValueError(
                f"{path} belongs to a different sweep: " + "; ".join(problems)
                + ". Use another out directory (only sizes and repeats may grow)."
            )
        old_sizes = list(stored["sizes"])
        known = set(old_sizes)
        grid_sizes = old_sizes + [s for s in sizes if s not in known]
        grid_repeats = max(int(stored["repeats"]), repeats)
        if grid_sizes == old_sizes and grid_repeats == stored["repeats"]:
            return
    else:
        if os.path.lexists(out / RESULTS_FILE):
            raise ValueError(f"{out / RESULTS_FILE} exists without {SWEEP_FILE}: cannot tell which sweep it belongs to")
        grid_sizes, grid_repeats = sizes, repeats
    manifest = {"config": config, "sizes": grid_sizes, "repeats": grid_repeats, "base_seed": base_seed}
    write_atomic(path, json.dumps(manifest, indent=1) + "\n")


@contextmanager
def hold_lock(out: Path) -> Iterator[None]:
    """Hold a lock on ``out`` so two sweeps can't append the same units (the kernel frees it on a kill)."""
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock, don't run two sweeps on one directory
        yield
        return
    path = out / LOCK_FILE
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
    except OSError as err:
        if err.errno == errno.ELOOP:
            refuse_symlink(path)
        raise
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise ValueError(f"{path} is not a regular file; a sweep's lock must be one (remove it)")
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SweepBusyError(f"another sweep is running in {out} (it holds {out / LOCK_FILE}); wait for it "
                                 "to finish, or stop it, then re-run to resume") from None
        yield
    finally:
        os.close(fd)
