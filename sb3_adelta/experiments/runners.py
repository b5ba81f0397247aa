"""Where a sweep's chunks run: in this process, in a pool of worker processes, or on Ray.

Every runner has the shape of :class:`Runner`: ``submit`` a chunk of units, ``wait`` for some to
complete, take their ``result`` (the work function's records), ``stop`` the ones not started when a
chunk fails, ``close`` when done and ``abort`` on Ctrl-C/SIGTERM. :func:`drive` keeps up to
``max_in_flight`` chunks running and appends each chunk's checked records to the results file as
soon as it completes; the records are the same whichever runner computed them.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.connection
import os
import pickle
import signal
import threading
from collections import deque
from collections.abc import Callable, Hashable, Sequence
from concurrent import futures
from typing import Any, Protocol

from sb3_adelta.experiments.store import ResultsFile, Unit, record_key, to_jsonable

__all__ = [
    "BACKENDS",
    "START_METHODS",
    "ProcessRunner",
    "RayRunner",
    "Runner",
    "SerialRunner",
    "SweepWorkError",
    "WorkFn",
    "default_workers",
    "drive",
    "run_chunk",
    "validate_records",
]

BACKENDS = ("serial", "process", "ray")
START_METHODS = ("spawn", "forkserver")  # fork is refused: torch's threads and fork don't mix

WorkFn = Callable[[dict, list[Unit]], list[dict]]


class SweepWorkError(RuntimeError):
    """The work function failed (or returned bad records) on a chunk; ``units`` names the chunk."""

    def __init__(self, message: str, units: Sequence[Unit]):
        super().__init__(message)
        self.units = list(units)


class Runner(Protocol):
    """What :func:`drive` needs of a backend; a handle names one submitted chunk."""

    max_in_flight: int  # chunks submitted at once

    def submit(self, units: list[Unit]) -> Hashable: ...

    def wait(self, handles: list[Hashable]) -> list[Hashable]:
        """Block until at least one of ``handles`` is done; return the done ones."""

    def result(self, handle: Hashable) -> list[dict]:
        """The chunk's records; raises what the work function raised."""

    def stop(self, handles: list[Hashable]) -> list[Hashable]:
        """Cancel what has not started; return the cancelled handles."""

    def close(self) -> None:
        """Let what runs finish, then release the workers."""

    def abort(self) -> None:
        """Stop now: the running chunks are lost, the completed ones are on disk."""


def _describe(units: Sequence[Unit]) -> str:
    by_size: dict[int, list[int]] = {}
    for u in units:
        by_size.setdefault(u.size, []).append(u.repeat)
    return "; ".join(f"size={s} repeat={','.join(map(str, r))}" for s, r in by_size.items())


def run_chunk(work: WorkFn, config: dict, units: list[Unit]) -> list[dict]:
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
    from sb3_adelta.evaluation.memory import retain_freed_memory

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


def validate_records(records: Any, units: list[Unit]) -> list[dict]:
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
            key = record_key(rec, "record")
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


class SerialRunner:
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
        return run_chunk(self.work, self.config, self.jobs.pop(handle))

    def stop(self, handles: list[Hashable]) -> list[Hashable]:
        return []  # nothing runs in the background

    def close(self) -> None:
        pass

    def abort(self) -> None:
        pass


class ProcessRunner:
    """Runs chunks in a pool of worker processes (``start_method``: spawn or forkserver)."""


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
        return self.pool.submit(run_chunk, self.work, self.config, units)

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


class RayRunner:
    """Runs chunks as Ray tasks, on a local Ray or the cluster at ``ray_address``."""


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
        self.remote = ray.remote(num_cpus=1, max_retries=0)(run_chunk)  # a failure is a bug: don't retry it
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

    def abort(self) -> None:
        self.close()


def default_workers(backend: str, workers: int | None) -> int | None:
    if workers is not None or backend == "ray":
        return workers  # ray: None = the cluster's CPUs, known after ray.init
    return 1 if backend == "serial" else (os.cpu_count() or 2)


def drive(runner: Runner, chunks: list[list[Unit]], results: ResultsFile, total: int, initial: int,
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
                    records = validate_records(records, chunk)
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
        runner.abort()
        raise
    bar.close()
    runner.close()
    if failure is not None:
        raise failure
