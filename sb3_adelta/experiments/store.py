"""The results store of a sweep: its folder, the manifest, the results file and the lock, and the
:class:`Unit` each record belongs to (its size, repeat and seed: a record's identity).

Layout of a sweep folder ``out``::

    sweep.json      {"config": ..., "sizes": [...], "repeats": R, "base_seed": s}
    results.jsonl   one JSON record per finished unit ("size", "repeat", "seed", metrics ...)
    .sweep.lock     held (flock) while a sweep runs in the folder

Only the sweep's main process writes here (:func:`sb3_adelta.experiments.sweep.run_sweep`). A record is
appended as one line per ``os.write``, so a kill leaves whole lines and at most a partial last
line: a reader ignores it and never changes the file, the next append cuts it under the file's lock,
and a killed sweep resumes with nothing lost or doubled. Everything read back is checked: the
manifest's fields, and each record against the manifest's grid and seeds (one error naming the file,
and the line of a record); nothing is read or appended through a symlink, and the manifest is
written atomically as strict JSON (:mod:`sb3_adelta.files`).
"""

from __future__ import annotations

import errno
import json
import math
import os
import stat
from collections import Counter
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from sb3_adelta.envs.checks import is_int, require_int
from sb3_adelta.evaluation.episodes import RECORD_FIELDS
from sb3_adelta.files import append_lines, parse_json, read_json, read_regular, refuse_symlink, write_json

__all__ = [
    "KEY_FIELDS",
    "LOCK_FILE",
    "MAX_UNITS",
    "RESULTS_FILE",
    "SWEEP_FILE",
    "Manifest",
    "ResultsFile",
    "SweepBusyError",
    "Unit",
    "check_grid",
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
MAX_UNITS = 1_000_000  # sizes × repeats: each unit is a training run; far beyond, a typo in a size range
MANIFEST_LIMIT = 64 << 20  # bytes of sweep.json: a config and up to MAX_UNITS sizes
RESULTS_LIMIT = 4 << 30  # bytes of results.jsonl: it is read whole, and held in memory as records
METRIC_FIELDS = frozenset((*RECORD_FIELDS, "action_histogram", "delta_histogram"))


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

    Raises TypeError naming where in the record an unsupported value sits, and ValueError for a
    number that is not finite (strict JSON has no NaN or infinity)."""
    if obj is None or isinstance(obj, (bool, int, str)):
        return obj
    if isinstance(obj, float):
        if not math.isfinite(obj):
            raise ValueError(f"{_where}: {obj} is not a finite number; records hold finite numbers only")
        return obj
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind not in "biuf":
            raise TypeError(f"{_where}: numpy array of dtype {obj.dtype} is not JSON-serialisable")
        if obj.dtype.kind == "f" and not np.isfinite(obj).all():
            raise ValueError(f"{_where}: the array holds a number that is not finite; records hold finite numbers only")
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


def check_grid(sizes: Any, repeats: Any, base_seed: Any) -> tuple[list[int], int, int]:
    """A sweep's grid: distinct positive int sizes, repeats >= 1, base_seed >= 0, at most
    :data:`MAX_UNITS` units; ValueError naming the field."""
    if isinstance(sizes, (str, bytes)) or not isinstance(sizes, Sequence | np.ndarray):
        raise ValueError(f"sizes must be a non-empty sequence of positive ints, got {sizes!r:.100}")
    sizes = list(sizes)
    if not sizes:
        raise ValueError("sizes must be a non-empty sequence of positive ints, got an empty one")
    if len(sizes) > MAX_UNITS:  # before looking at each one: refused at once, not after an O(n) scan
        raise ValueError(f"sizes lists {len(sizes)} training sizes, more than the {MAX_UNITS} units a sweep may hold")
    bad = [s for s in sizes if not is_int(s) or s < 1]
    if bad:
        raise ValueError(f"sizes must be positive ints, got {bad[:10]!r} in {str(sizes)[:200]}")
    sizes = [int(s) for s in sizes]
    dups = sorted(s for s, count in Counter(sizes).items() if count > 1)
    if dups:
        raise ValueError(f"sizes must not repeat, got {dups[:10]!r} more than once in {str(sizes)[:200]}")
    repeats = require_int("repeats", repeats)
    if not is_int(base_seed) or base_seed < 0:
        raise ValueError(f"base_seed must be a non-negative int, got {base_seed!r}")
    if len(sizes) * repeats > MAX_UNITS:
        raise ValueError(f"{len(sizes)} sizes × {repeats} repeats = {len(sizes) * repeats} units, more than the "
                         f"{MAX_UNITS} a sweep may hold")
    return sizes, repeats, int(base_seed)


@dataclass(frozen=True)
class Manifest:
    """``sweep.json``: the sweep's config (JSON), its grid (sizes × repeats) and base seed, which
    decide every unit a record may belong to."""

    config: Any
    sizes: tuple[int, ...]
    repeats: int
    base_seed: int

    FIELDS = ("config", "sizes", "repeats", "base_seed")

    @classmethod
    def read(cls, path: str | os.PathLike) -> Manifest:
        """The manifest at ``path``, checked; one ValueError naming the file and the field."""
        path = Path(path)
        data = read_json(path, MANIFEST_LIMIT, "sweep manifest")
        if not isinstance(data, dict):
            raise ValueError(f"{path}: a sweep manifest is a JSON object with {', '.join(cls.FIELDS)}, "
                             f"got a JSON {type(data).__name__}")
        missing = [k for k in cls.FIELDS if k not in data]
        unknown = sorted(set(data) - set(cls.FIELDS))
        if missing or unknown:
            raise ValueError(f"{path}: a sweep manifest has the fields {', '.join(cls.FIELDS)}"
                             + (f"; {', '.join(missing)} missing" if missing else "")
                             + (f"; unknown {', '.join(map(repr, unknown))}" if unknown else ""))
        if not isinstance(data["sizes"], list):  # a string is a sequence too: refuse it as the JSON it is
            raise ValueError(f"{path}: sizes must be a JSON list of distinct positive ints, got "
                             f"{json.dumps(data['sizes'])[:100]}")
        try:
            sizes, repeats, base_seed = check_grid(data["sizes"], data["repeats"], data["base_seed"])
        except ValueError as err:
            raise ValueError(f"{path}: {err}") from None
        return cls(data["config"], tuple(sizes), repeats, base_seed)

    @cached_property
    def _size_set(self) -> frozenset[int]:
        return frozenset(self.sizes)

    def write(self, path: str | os.PathLike) -> None:
        """Write the manifest to ``path`` (atomically, as strict JSON)."""
        write_json(path, {"config": self.config, "sizes": list(self.sizes), "repeats": self.repeats,
                          "base_seed": self.base_seed})

    def check_record(self, rec: Any, where: str) -> tuple[int, int]:
        """The (size, repeat) of a record read back, if it is a unit of this grid with the unit's seed
        and its metrics are numbers; else ValueError naming ``where``."""
        size, repeat = record_key(rec, where)
        if size not in self._size_set or not 0 <= repeat < self.repeats:
            raise ValueError(f"{where}: size={size} repeat={repeat} is not a unit of the sweep (sizes "
                             f"{list(self.sizes)[:20]}, repeats 0..{self.repeats - 1}); the results file was "
                             "changed by hand or belongs to another sweep")
        if rec["seed"] != unit_seed(self.base_seed, size, repeat):
            raise ValueError(f"{where}: size={size} repeat={repeat} has seed {rec['seed']}, not the seed of "
                             f"base_seed={self.base_seed}; the file belongs to another sweep")
        for name, value in rec.items():
            _check_metric(name, value, where)
        return size, repeat


def _check_metric(name: str, value: Any, where: str) -> None:
    """A record field is null, a number, a list nesting numbers, or (not a metric) a string label."""
    if value is None or isinstance(value, (bool, int, float)) or (isinstance(value, str) and name not in METRIC_FIELDS):
        return
    if isinstance(value, list) and _numbers(value):
        return
    shown = json.dumps(value)
    raise ValueError(f"{where}: {name!r} holds {shown[:80]}{'...' if len(shown) > 80 else ''}; a metric is null, a "
                     "number or a list of numbers")


def _numbers(value: list) -> bool:
    """Whether every leaf of the nested lists is a number (or bool)."""
    try:  # the usual rectangular list of numbers: one C conversion
        if np.asarray(value).dtype.kind in "biuf":
            return True
    except (ValueError, OverflowError):  # ragged
        pass
    stack = [value]
    while stack:
        for item in stack.pop():
            if isinstance(item, list):
                stack.append(item)
            elif not isinstance(item, (bool, int, float)):
                return False
    return True


class ResultsFile:
    """JSON-lines results: one record (dict) per finished unit, keys include "size", "repeat", "seed".

    Only one process writes it (the sweep's main process). Each record is one line written by a
    single ``os.write`` to an ``O_APPEND`` descriptor. A reader sees whole lines and, while a record
    is being written or after a kill in the middle of one, a last line without its newline, which
    :meth:`load` leaves out and leaves in the file; :meth:`append` cuts it under the file's lock
    before it writes. With a ``manifest`` every record read is checked against its grid and seeds."""

    def __init__(self, path: str | os.PathLike, manifest: Manifest | None = None):
        self.path = Path(path)
        self.manifest = manifest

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
            rec = parse_json(line, where)
            key = self.manifest.check_record(rec, where) if self.manifest is not None else record_key(rec, where)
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
        lines = [(json.dumps(to_jsonable(r), separators=(",", ":"), allow_nan=False) + "\n").encode()
                 for r in records]
        append_lines(self.path, lines, repair=True)


def load_records(out: str | os.PathLike) -> list[dict]:
    """The records of a sweep (``out`` directory or its results.jsonl), sorted by (size, repeat),
    each checked against the manifest ``sweep.json`` beside them."""
    path = Path(out)
    if path.is_dir():
        path = path / RESULTS_FILE
    if not os.path.lexists(path):
        raise FileNotFoundError(f"no results file at {path}")
    manifest_path = path.parent / SWEEP_FILE
    if not os.path.lexists(manifest_path):
        raise ValueError(f"{path} has no {SWEEP_FILE} beside it: cannot tell which sweep its records belong to")
    recs = ResultsFile(path, Manifest.read(manifest_path)).load()
    return [recs[k] for k in sorted(recs)]


def json_roundtrip(obj: Any, name: str) -> Any:
    """What ``obj`` looks like after being stored and read back (tuples become lists, ...)."""
    try:
        return json.loads(json.dumps(to_jsonable(obj, name), allow_nan=False))
    except (TypeError, ValueError) as exc:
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


def update_manifest(out: Path, config: Any, sizes: list[int], repeats: int,
                    base_seed: int) -> tuple[Manifest, dict[tuple[int, int], dict]]:
    """Write sweep.json, or check it against the given sweep and grow its grid; return the manifest and
    the records done, which are checked against the stored manifest before its grid grows."""
    path, results = out / SWEEP_FILE, out / RESULTS_FILE
    if os.path.lexists(path):
        stored = Manifest.read(path)
        problems = _diff(stored.config, config)
        if stored.base_seed != base_seed:
            problems.append(f"base_seed: stored {stored.base_seed!r}, given {base_seed!r}")
        if problems:
            raise ValueError(
                f"{path} belongs to a different sweep: " + "; ".join(problems)
                + ". Use another out directory (only sizes and repeats may grow)."
            )
        done = ResultsFile(results, stored).load()
        known = set(stored.sizes)
        grown = Manifest(stored.config, (*stored.sizes, *(s for s in sizes if s not in known)),
                         max(stored.repeats, repeats), base_seed)
        if grown == stored:
            return stored, done
        check_grid(grown.sizes, grown.repeats, base_seed)
    else:
        if os.path.lexists(results):
            raise ValueError(f"{results} exists without {SWEEP_FILE}: cannot tell which sweep it belongs to")
        grown, done = Manifest(config, tuple(sizes), repeats, base_seed), {}
    grown.write(path)
    return grown, done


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
