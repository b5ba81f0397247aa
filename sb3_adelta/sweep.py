"""Resumable experiment sweeps: a grid of training-set sizes × independent repeats.

A *unit* is one (size, repeat) pair with its own seed. :func:`run_sweep` groups the pending units
into chunks, hands each chunk to a user-supplied work function (training + evaluation, serially,
in worker processes or on Ray) and appends every finished unit's record to ``out/results.jsonl``
as soon as its chunk completes. A killed sweep restarts where it stopped: finished units are
skipped, a half-written last line is dropped, nothing runs twice.

Layout of ``out``::

    sweep.json      {"config": ..., "sizes": [...], "repeats": R, "base_seed": s}
    results.jsonl   one JSON record per finished unit ("size", "repeat", "seed", metrics ...)

:func:`load_records`, :func:`aggregate` and :func:`success_distribution` turn the records into
the thesis's per-size means with confidence intervals and its success-rate histograms.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import multiprocessing.connection
import os
import pickle
import signal
import sys
import tempfile
import threading
from collections import Counter, deque
from collections.abc import Callable, Hashable, Iterator, Mapping, Sequence
from concurrent import futures
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sb3_adelta.envs.checks import is_int
from sb3_adelta.evaluation import mean_ci

__all__ = [
    "BACKENDS",
    "DEFAULT_METRICS",
    "ResultsFile",
    "SweepWorkError",
    "Unit",
    "WorkFn",
    "aggregate",
    "load_records",
    "make_units",
    "run_sweep",
    "success_distribution",
    "to_jsonable",
    "unit_seed",
]

BACKENDS = ("serial", "process", "ray")
START_METHODS = ("spawn", "forkserver")  # fork is refused: torch's threads and fork don't mix
DEFAULT_METRICS = (
    "success", "balancing_steps", "crashed", "steps_to_goal", "closest_distance", "discounted_return",
    "mean_abs_action",
)
SWEEP_FILE = "sweep.json"
RESULTS_FILE = "results.jsonl"
LOCK_FILE = ".sweep.lock"
MAX_UNITS = 1_000_000  # sizes × repeats: each unit is a training run; far beyond, a typo in a size range
_KEY_FIELDS = ("size", "repeat", "seed")


@dataclass(frozen=True)
class Unit:
    """One cell of the sweep: a training-set size and the index of an independent sample set."""

    size: int  # training-set size (e.g. number of episodes)
    repeat: int  # index of the independent sample set, 0..repeats-1
    seed: int  # unit_seed(base_seed, size, repeat)

    @property
    def key(self) -> tuple[int, int]:
        return self.size, self.repeat


WorkFn = Callable[[dict, list[Unit]], list[dict]]


class SweepBusyError(RuntimeError):
    """Another sweep holds the output folder's lock."""


class SweepWorkError(RuntimeError):
    """The work function failed (or returned bad records) on a chunk; ``units`` names the chunk."""

    def __init__(self, message: str, units: Sequence[Unit]):
        super().__init__(message)
        self.units = list(units)


def unit_seed(base_seed: int, size: int, repeat: int) -> int:
    """The seed of unit (size, repeat): a hash of the three numbers only, so it does not depend on
    the order units run in, on chunking, on workers or on which other sizes are in the sweep."""
    return int(np.random.SeedSequence([int(base_seed), int(size), int(repeat)]).generate_state(1, np.uint32)[0])


def _check_sizes(sizes: Sequence[int]) -> list[int]:
    if isinstance(sizes, (str, bytes)) or not isinstance(sizes, Sequence | np.ndarray):
        raise ValueError(f"sizes must be a non-empty sequence of positive ints, got {sizes!r}")
    sizes = list(sizes)
    if not sizes:
        raise ValueError("sizes must be a non-empty sequence of positive ints, got an empty one")
    bad = [s for s in sizes if not is_int(s) or s < 1]
    if bad:
        raise ValueError(f"sizes must be positive ints, got {bad!r} in {sizes!r}")
    sizes = [int(s) for s in sizes]
    if len(sizes) > MAX_UNITS:
        raise ValueError(f"sizes lists {len(sizes)} training sizes, more than the {MAX_UNITS} units a sweep may hold")
    dups = sorted(s for s, count in Counter(sizes).items() if count > 1)
    if dups:
        raise ValueError(f"sizes must not repeat, got {dups!r} more than once in {sizes!r}")
    return sizes


def _check_positive(name: str, value: Any, allow_none: bool = False) -> int | None:
    if value is None and allow_none:
        return None
    if not is_int(value) or value < 1:
        allowed = "a positive int or None" if allow_none else "a positive int"
        raise ValueError(f"{name} must be {allowed} (≥ 1), got {value!r}")
    return int(value)


def make_units(sizes: Sequence[int], repeats: int, base_seed: int = 0) -> list[Unit]:
    """All units of the grid, size by size (in the order given), repeats 0..repeats-1 within a size."""
    sizes = _check_sizes(sizes)
    repeats = _check_positive("repeats", repeats)
    if not is_int(base_seed) or base_seed < 0:
        raise ValueError(f"base_seed must be a non-negative int, got {base_seed!r}")
    if len(sizes) * repeats > MAX_UNITS:
        raise ValueError(f"{len(sizes)} sizes × {repeats} repeats = {len(sizes) * repeats} units, more than the "
                         f"{MAX_UNITS} a sweep may hold")
    return [Unit(s, r, unit_seed(base_seed, s, r)) for s in sizes for r in range(repeats)]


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


def _record_key(rec: Any, where: str) -> tuple[int, int]:
    if not isinstance(rec, dict) or any(not is_int(rec.get(f)) for f in _KEY_FIELDS):
        raise ValueError(f"{where}: a record needs int fields {_KEY_FIELDS}, got {str(rec)[:200]}")
    return rec["size"], rec["repeat"]


class ResultsFile:
    """JSON-lines results: one record (dict) per finished unit, keys include "size", "repeat", "seed".

    Only one process writes it (the sweep's main process). Each record is one line written by a
    single ``os.write`` to an ``O_APPEND`` descriptor, so a kill leaves whole lines and at most a
    partial last line, which :meth:`load` drops and truncates away."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)

    def load(self) -> dict[tuple[int, int], dict]:
        """(size, repeat) -> record. Drops (and truncates away) a trailing partial line."""
        try:
            data = self.path.read_bytes()
        except FileNotFoundError:
            return {}
        end = data.rfind(b"\n") + 1
        if end < len(data):
            # A kill mid-write: the unit's record is incomplete, so the unit is simply pending again.
            # Truncate so the next append starts on a fresh line instead of gluing onto the fragment.
            os.truncate(self.path, end)
            data = data[:end]
        records: dict[tuple[int, int], dict] = {}
        for lineno, line in enumerate(data.split(b"\n")[:-1], 1):
            if not line.strip():
                continue
            where = f"{self.path}:{lineno}"
            try:
                rec = json.loads(line)
            except json.JSONDecodeError as exc:
                raise ValueError(f"{where}: not a JSON record ({exc}); the results file is corrupt") from exc
            key = _record_key(rec, where)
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
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            for line in lines:
                n = os.write(fd, line)
                if n != len(line):  # a short write on a regular file means a full disk or similar
                    raise OSError(f"short write to {self.path} ({n} of {len(line)} bytes)")
            os.fsync(fd)
        finally:
            os.close(fd)


def load_records(out: str | os.PathLike) -> list[dict]:
    """The records of a sweep (``out`` directory or its results.jsonl), sorted by (size, repeat)."""
    path = Path(out)
    if path.is_dir():
        path = path / RESULTS_FILE
    if not path.exists():
        raise FileNotFoundError(f"no results file at {path}")
    recs = ResultsFile(path).load()
    return [recs[k] for k in sorted(recs)]


# --------------------------------------------------------------------------------------------
# sweep.json


def _json_roundtrip(obj: Any, name: str) -> Any:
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


def _write_json_atomic(path: Path, obj: Any) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(obj, f, indent=1)
            f.write("\n")
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)  # readers see the old or the new file, never a half-written one
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _update_manifest(out: Path, config: Any, sizes: list[int], repeats: int, base_seed: int) -> None:
    """Write sweep.json, or check it against the given sweep and grow its grid."""
    path = out / SWEEP_FILE
    if path.exists():
        stored = json.loads(path.read_text())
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
        if (out / RESULTS_FILE).exists():
            raise ValueError(f"{out / RESULTS_FILE} exists without {SWEEP_FILE}: cannot tell which sweep it belongs to")
        grid_sizes, grid_repeats = sizes, repeats
    _write_json_atomic(path, {"config": config, "sizes": grid_sizes, "repeats": grid_repeats, "base_seed": base_seed})


@contextmanager
def _exclusive(out: Path) -> Iterator[None]:
    """Hold a lock on ``out`` so two sweeps can't append the same units (the kernel frees it on a kill)."""
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock, don't run two sweeps on one directory
        yield
        return
    fd = os.open(out / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SweepBusyError(f"another sweep is running in {out} (it holds {out / LOCK_FILE}); wait for it "
                                 "to finish, or stop it, then re-run to resume") from None
        yield
    finally:
        os.close(fd)


# --------------------------------------------------------------------------------------------
# scheduling


def _chunks(units: list[Unit], chunk_size: int) -> list[list[Unit]]:
    """Split the units size by size into chunks of at most ``chunk_size``, of near-equal length
    (100 units at chunk_size 30 → 4 × 25, not 30 + 30 + 30 + 10), never mixing sizes, so the
    work function can batch a chunk and the chunks of one size cost about the same."""
    by_size: dict[int, list[Unit]] = {}
    for u in units:
        by_size.setdefault(u.size, []).append(u)
    out = []
    for group in by_size.values():
        q, r = divmod(len(group), math.ceil(len(group) / chunk_size))  # r chunks of q + 1, the rest of q
        start = 0
        for i in range(math.ceil(len(group) / chunk_size)):
            stop = start + q + (i < r)
            out.append(group[start:stop])
            start = stop
    return out


def _describe(units: Sequence[Unit]) -> str:
    by_size: dict[int, list[int]] = {}
    for u in units:
        by_size.setdefault(u.size, []).append(u.repeat)
    return "; ".join(f"size={s} repeat={','.join(map(str, r))}" for s, r in by_size.items())


def _run_chunk(work: WorkFn, config: dict, units: list[Unit]) -> list[dict]:
    """What a worker runs (top level, so it pickles by reference)."""
    return work(config, units)


def _exit_with_parent() -> None:
    """In a worker: exit as soon as the sweep's main process is gone, however it ended (a SIGKILL
    gives it no chance to stop us), instead of computing on, re-parented to PID 1, for nobody."""
    parent = multiprocessing.parent_process()
    if parent is None:
        return

    def watch() -> None:
        multiprocessing.connection.wait([parent.sentinel])  # readable once the parent has died
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="exit-with-parent").start()


def _limit_threads(n: int | None) -> None:
    """Worker initializer: keep freed memory for reuse (see ``_memory``) and one BLAS/OpenMP/torch
    thread per worker, else 2 workers × all cores oversubscribe the machine. Env vars cover
    libraries imported later (torch reads them at import), threadpoolctl the BLAS that numpy
    already loaded."""
    from ._memory import retain_freed_memory

    retain_freed_memory()
    _exit_with_parent()
    # Ctrl-C reaches the whole process group: the main process stops the workers, and a worker's
    # own KeyboardInterrupt would only add its traceback to the one-line message
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if n is None:
        return
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = str(n)
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(n)
    except ImportError:
        pass


def _validate(records: Any, units: list[Unit]) -> list[dict]:
    """Exactly one JSON-able record per unit of the chunk, with the unit's size, repeat and seed."""
    what = f"work returned bad records for the chunk [{_describe(units)}]"
    if not isinstance(records, (list, tuple)):
        raise SweepWorkError(f"{what}: expected a list of dicts, got {type(records).__name__}", units)
    expected = {u.key: u for u in units}
    seen: set[tuple[int, int]] = set()
    out = []
    for rec in records:
        try:
            rec = to_jsonable(rec)
            key = _record_key(rec, "record")
        except (TypeError, ValueError) as exc:
            raise SweepWorkError(f"{what}: {exc}", units) from exc
        if key not in expected:
            raise SweepWorkError(f"{what}: a record for size={key[0]} repeat={key[1]}, not a unit of the chunk", units)
        if key in seen:
            raise SweepWorkError(f"{what}: two records for size={key[0]} repeat={key[1]}", units)
        if rec["seed"] != expected[key].seed:
            raise SweepWorkError(
                f"{what}: size={key[0]} repeat={key[1]} has seed {rec['seed']}, the unit's is {expected[key].seed}",
                units,
            )
        seen.add(key)
        out.append(rec)
    missing = [u for u in units if u.key not in seen]
    if missing:
        raise SweepWorkError(f"{what}: no record for [{_describe(missing)}]", units)
    return out


class _Serial:
    """Runs a chunk when it's waited for: one at a time, in this process."""

    max_in_flight = 1

    def __init__(self, work: WorkFn, config: dict):
        self.work, self.config, self.jobs, self.next = work, config, {}, 0

    def submit(self, units: list[Unit]) -> Hashable:
        self.next += 1
        self.jobs[self.next] = units
        return self.next

    def wait(self, handles: list[Hashable]) -> list[Hashable]:
        return handles[:1]

    def result(self, handle: Hashable) -> list[dict]:
        return _run_chunk(self.work, self.config, self.jobs.pop(handle))

    def stop(self, handles: list[Hashable]) -> list[Hashable]:
        return []  # nothing runs in the background

    def close(self) -> None:
        pass


class _Process:
    def __init__(self, work: WorkFn, config: dict, workers: int, start_method: str, worker_threads: int | None):
        try:
            pickle.dumps(work)
        except Exception as exc:
            raise ValueError(
                f"work must be a picklable top-level function importable in worker processes (got {work!r}: {exc})"
            ) from exc
        self.work, self.config, self.max_in_flight = work, config, 2 * workers  # 2×: no worker waits for the next chunk
        self.pool = futures.ProcessPoolExecutor(
            workers, mp_context=multiprocessing.get_context(start_method),
            initializer=_limit_threads, initargs=(worker_threads,),
        )

    def submit(self, units: list[Unit]) -> futures.Future:
        return self.pool.submit(_run_chunk, self.work, self.config, units)

    def wait(self, handles: list[futures.Future]) -> list[futures.Future]:
        return list(futures.wait(handles, return_when=futures.FIRST_COMPLETED).done)

    def result(self, handle: futures.Future) -> list[dict]:
        return handle.result()

    def stop(self, handles: list[futures.Future]) -> list[futures.Future]:
        return [h for h in handles if h.cancel()]  # chunks not started yet; running ones finish and are kept

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)

    def abort(self) -> None:
        """Stop now (Ctrl-C, SIGTERM): the running chunks are lost, the completed ones are on disk."""
        for process in list((getattr(self.pool, "_processes", None) or {}).values()):
            process.terminate()
        self.pool.shutdown(wait=True, cancel_futures=True)


class _Ray:
    def __init__(self, work: WorkFn, config: dict, workers: int | None, ray_address: str | None):
        try:
            import ray
        except ImportError as exc:
            raise ImportError('backend="ray" needs ray: pip install "sb3-adelta[ray]"') from exc
        self.ray, self.started = ray, False
        if not ray.is_initialized():
            if ray_address is not None:
                ray.init(address=ray_address)
            else:
                ray.init(num_cpus=workers or os.cpu_count() or 2, include_dashboard=False)
            self.started = True
        if workers is None:
            workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
        self.workers, self.max_in_flight = workers, 2 * workers
        self.remote = ray.remote(num_cpus=1, max_retries=0)(_run_chunk)  # a failure is a bug: don't retry it
        self.work, self.config = ray.put(work), ray.put(config)

    def submit(self, units: list[Unit]) -> Any:
        return self.remote.remote(self.work, self.config, units)

    def wait(self, handles: list[Any]) -> list[Any]:
        return self.ray.wait(handles, num_returns=1)[0]

    def result(self, handle: Any) -> list[dict]:
        try:
            return self.ray.get(handle)
        except self.ray.exceptions.RayTaskError as exc:
            cause = getattr(exc, "cause", None)  # the worker's own exception, not ray's wrapper
            raise (cause if isinstance(cause, BaseException) else exc) from exc

    def stop(self, handles: list[Any]) -> list[Any]:
        return []  # queued tasks are few (2 × workers): let them finish and keep their records

    def close(self) -> None:
        if self.started:
            self.ray.shutdown()


def _default_workers(backend: str, workers: int | None) -> int | None:
    if workers is not None or backend == "ray":
        return workers  # ray: None = the cluster's CPUs, known after ray.init
    return 1 if backend == "serial" else (os.cpu_count() or 2)


def run_sweep(
    work: WorkFn,
    config: dict,
    sizes: Sequence[int],
    repeats: int,
    out: str | os.PathLike,
    *,
    base_seed: int = 0,
    workers: int | None = None,
    backend: str = "process",
    chunk_size: int | None = None,
    progress: bool = True,
    ray_address: str | None = None,
    start_method: str = "spawn",
    worker_threads: int | None = 1,
) -> Path:
    """Run every unit of sizes × range(repeats) not yet in ``out/results.jsonl``; return that path.

    ``work(config, units)`` returns one record (dict with the unit's "size", "repeat", "seed" and
    its metrics) per unit; for the process and ray backends it must be a picklable top-level
    function that the workers can import. Chunks hold units of one size; each chunk's records are
    appended as soon as it completes, so a killed sweep resumes losing at most the running chunks.

    Re-running with the same ``out`` resumes; ``config`` and ``base_seed`` must match the stored
    ones, ``sizes`` and ``repeats`` may grow (only the new units run). ``workers`` defaults to the
    CPU count (serial: 1; ray: the cluster's CPUs); ``chunk_size`` to about 4 chunks per worker.
    ``worker_threads`` caps BLAS/OpenMP/torch threads in process workers (None: leave alone).
    A failing chunk stops the scheduling; the records of chunks that completed are kept and a
    :class:`SweepWorkError` (a RuntimeError) naming the chunk's units is raised from the error.
    """
    if not callable(work):
        raise ValueError(f"work must be a callable (config, units) -> records, got {work!r}")
    if not isinstance(config, dict):
        raise ValueError(f"config must be a dict, got {type(config).__name__}")
    sizes = _check_sizes(sizes)
    repeats = _check_positive("repeats", repeats)
    workers = _check_positive("workers", workers, allow_none=True)
    chunk_size = _check_positive("chunk_size", chunk_size, allow_none=True)
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(map(repr, BACKENDS))}, got {backend!r}")
    if start_method not in START_METHODS:
        raise ValueError(f"start_method must be one of {', '.join(map(repr, START_METHODS))}, got {start_method!r}")
    worker_threads = _check_positive("worker_threads", worker_threads, allow_none=True)
    units = make_units(sizes, repeats, base_seed)
    stored_config = _json_roundtrip(config, "config")

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"out must be a folder (new or a sweep's), but {out} is a file")
    out.mkdir(parents=True, exist_ok=True)
    results = ResultsFile(out / RESULTS_FILE)
    with _exclusive(out):
        _update_manifest(out, stored_config, sizes, repeats, int(base_seed))
        done = results.load()
        for key, rec in done.items():
            if rec["seed"] != unit_seed(base_seed, *key):
                raise ValueError(f"{results.path}: size={key[0]} repeat={key[1]} has seed {rec['seed']}, "
                                 f"not the seed of base_seed={base_seed}; the file belongs to another sweep")
        pending = [u for u in units if u.key not in done]
        if not pending:
            if progress:
                print(f"sweep in {out} is complete: all {len(units)} units are done, nothing to run", file=sys.stderr)
            return results.path
        workers = _default_workers(backend, workers)
        runner: Any = _Ray(work, config, workers, ray_address) if backend == "ray" else None
        try:
            if runner is not None:
                workers = runner.workers  # ray: known once connected
            if chunk_size is None:
                chunk_size = max(1, math.ceil(len(pending) / (4 * workers)))
            chunks = _chunks(pending, chunk_size)
            if backend != "serial":
                # Larger training sets take longer: start them first so no worker is left with a big
                # chunk at the end while the others idle (longest-processing-time-first).
                chunks.sort(key=lambda c: -c[0].size)
            if backend == "serial":
                runner = _Serial(work, config)
            elif backend == "process":
                runner = _Process(work, config, min(workers, len(chunks)), start_method, worker_threads)
        except BaseException:
            if runner is not None:
                runner.close()
            raise
        _drive(runner, chunks, results, total=len(units), initial=len(units) - len(pending), progress=progress)
    return results.path


def _drive(runner: Any, chunks: list[list[Unit]], results: ResultsFile, total: int, initial: int,
           progress: bool) -> None:
    """Keep up to ``runner.max_in_flight`` chunks running; write each one's records as it completes."""
    from tqdm.auto import tqdm

    queue = deque(chunks)
    in_flight: dict[Hashable, list[Unit]] = {}
    failure: SweepWorkError | None = None
    bar = tqdm(total=total, initial=initial, unit="unit", desc="sweep", disable=not progress, dynamic_ncols=True)
    try:
        while in_flight or (queue and failure is None):
            while queue and failure is None and len(in_flight) < runner.max_in_flight:
                chunk = queue.popleft()
                in_flight[runner.submit(chunk)] = chunk
            for handle in runner.wait(list(in_flight)):
                chunk = in_flight.pop(handle)
                try:
                    records = runner.result(handle)
                except Exception as exc:
                    if failure is None:
                        failure = SweepWorkError(f"work failed on [{_describe(chunk)}]: {exc!r}", chunk)
                        failure.__cause__ = exc
                        for cancelled in runner.stop(list(in_flight)):
                            in_flight.pop(cancelled)
                    continue
                try:
                    records = _validate(records, chunk)
                except SweepWorkError as exc:
                    if failure is None:
                        failure = exc
                        for cancelled in runner.stop(list(in_flight)):
                            in_flight.pop(cancelled)
                    continue
                results.append(records)
                bar.update(len(chunk))
    except BaseException:  # Ctrl-C, SIGTERM (the CLI raises KeyboardInterrupt): don't wait for running chunks
        bar.close()
        getattr(runner, "abort", runner.close)()
        raise
    bar.close()
    runner.close()
    if failure is not None:
        raise failure


# --------------------------------------------------------------------------------------------
# aggregation


def _unit_means(values: list[Any], metric: str) -> np.ndarray:
    """Each unit's mean over its episodes (and over action variables), one number per unit.

    steps_to_goal: −1 (never reached) is left out; a unit that never reached the goal gives NaN."""
    try:
        x = np.asarray(values, dtype=np.float64)  # (units, episodes[, vars]), one C conversion
    except ValueError:  # ragged: the units differ in episodes or action variables
        return np.array([_unit_mean(v, metric) for v in values])
    # Rectangular, so the flat mean over episodes × variables equals the mean over variables, then episodes.
    x = x.reshape(len(x), -1)
    if metric == "steps_to_goal":
        ok = x >= 0
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(ok, x, 0.0).sum(axis=1) / ok.sum(axis=1)
    return x.mean(axis=1)


def _unit_mean(value: Any, metric: str) -> float:
    try:
        x = np.asarray(value, dtype=np.float64)
    except ValueError:  # episodes with different numbers of action variables: average each one's variables
        x = np.array([np.mean(e) for e in value])
    return float(_unit_means([x], metric)[0])


def aggregate(
    records: list[dict], metrics: Sequence[str] = DEFAULT_METRICS, confidence: float = 0.95
) -> dict[int, dict[str, float]]:
    """Per size: for each metric the mean over units of each unit's episode mean, and the half-width
    of its Student-t confidence interval ("<metric>", "<metric>_ci"), plus "units" (the count).

    A record holds per-episode lists under the metric's names ("success": [true, false, ...]);
    mean_abs_action may hold a list per action variable per episode (the variables are averaged);
    steps_to_goal == −1 (never) is excluded, and "steps_to_goal_units" counts the units that reached
    the goal at least once. A scalar is taken as the unit's value. Missing metrics are skipped."""
    by_size: dict[int, list[dict]] = {}
    for rec in records:
        by_size.setdefault(int(rec["size"]), []).append(rec)
    out: dict[int, dict[str, float]] = {}
    for size in sorted(by_size):
        recs = by_size[size]
        row: dict[str, float] = {"units": len(recs)}
        for m in metrics:
            values = [r[m] for r in recs if m in r]
            if not values:
                continue
            means = _unit_means(values, m)
            if m == "steps_to_goal":
                means = means[~np.isnan(means)]  # units that never reached the goal contribute nothing
                row["steps_to_goal_units"] = len(means)
            row[m], row[f"{m}_ci"] = mean_ci(means, confidence)
        out[size] = row
    return out


def success_distribution(records: list[dict], size: int, bins: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Histogram (counts, edges over [0, 1]) of the per-policy success rates at one size."""
    recs = [r for r in records if r["size"] == size]
    if not recs:
        raise ValueError(f"size {size!r} has no records; sizes present: {sorted({r['size'] for r in records})}")
    rates = _unit_means([r["success"] for r in recs], "success")
    return np.histogram(rates, bins=bins, range=(0.0, 1.0))
