"""Resumable experiment sweeps: a grid of training-set sizes × independent repeats.

A *unit* is one (size, repeat) pair with its own seed (:func:`unit_seed`). :func:`run_sweep` groups
the pending units into chunks of one size, hands each chunk to a user-supplied work function
(training + evaluation) on a runner (:mod:`sb3_adelta.experiments.runners`: serially, in worker processes or on
Ray) and appends every finished unit's record to ``out/results.jsonl`` as soon as its chunk
completes (:mod:`sb3_adelta.experiments.store`: the folder's layout, its manifest and lock). A killed sweep
restarts where it stopped: finished units are skipped, a half-written last line is left out,
nothing runs twice.

This module is the sweep's public home: it also exports the store's :class:`Unit` and
:func:`unit_seed`, :func:`load_records`, :class:`ResultsFile` and :func:`to_jsonable`, the runners' :data:`BACKENDS` and
:class:`SweepWorkError`, and the statistics (:func:`aggregate`, :func:`success_distribution`, the
per-size means with confidence intervals and the success histograms of the thesis) of
:mod:`sb3_adelta.evaluation.stats`.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from sb3_adelta.envs.checks import require_int
from sb3_adelta.evaluation.stats import DEFAULT_METRICS, aggregate, success_distribution
from sb3_adelta.experiments.runners import (
    BACKENDS,
    START_METHODS,
    ProcessRunner,
    RayRunner,
    Runner,
    SerialRunner,
    SweepWorkError,
    WorkFn,
    default_workers,
    drive,
)
from sb3_adelta.experiments.store import (
    LOCK_FILE,
    RESULTS_FILE,
    SWEEP_FILE,
    ResultsFile,
    SweepBusyError,
    Unit,
    check_grid,
    hold_lock,
    json_roundtrip,
    load_records,
    to_jsonable,
    unit_seed,
    update_manifest,
)
from sb3_adelta.files import make_folder

__all__ = [
    "BACKENDS",
    "DEFAULT_METRICS",
    "LOCK_FILE",
    "RESULTS_FILE",
    "SWEEP_FILE",
    "ResultsFile",
    "SweepBusyError",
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

def make_units(sizes: Sequence[int], repeats: int, base_seed: int = 0) -> list[Unit]:
    """All units of the grid, size by size (in the order given), repeats 0..repeats-1 within a size."""
    sizes, repeats, base_seed = check_grid(sizes, repeats, base_seed)
    return [Unit(s, r, unit_seed(base_seed, s, r)) for s in sizes for r in range(repeats)]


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


def _check_work(work: WorkFn, config: dict) -> None:
    if not callable(work):
        raise ValueError(f"work must be a callable (config, units) -> records, got {work!r}")
    if not isinstance(config, dict):
        raise ValueError(f"config must be a dict, got {type(config).__name__}")


def _check_backend(backend: str, start_method: str) -> None:
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(map(repr, BACKENDS))}, got {backend!r}")
    if start_method not in START_METHODS:
        raise ValueError(f"start_method must be one of {', '.join(map(repr, START_METHODS))}, got {start_method!r}")


@dataclass(frozen=True)
class _Schedule:
    """Where a sweep's chunks run and how large they are: the backend and its workers (Ray: at
    ``ray_address``; processes: started by ``start_method``, each capped at ``worker_threads``)."""

    backend: str
    workers: int | None
    chunk_size: int | None
    ray_address: str | None
    start_method: str
    worker_threads: int | None


def _plan(work: WorkFn, config: dict, pending: list[Unit], schedule: _Schedule) -> tuple[Runner, list[list[Unit]]]:
    """The runner and the chunks it runs (about 4 chunks per worker unless ``chunk_size`` is given)."""
    backend, chunk_size = schedule.backend, schedule.chunk_size
    workers = default_workers(backend, schedule.workers)
    runner: Runner | None = RayRunner(work, config, workers, schedule.ray_address) if backend == "ray" else None
    try:
        if isinstance(runner, RayRunner):
            workers = runner.workers  # ray: known once connected
        if chunk_size is None:
            chunk_size = max(1, math.ceil(len(pending) / (4 * workers)))
        chunks = _chunks(pending, chunk_size)
        if backend != "serial":
            # Larger training sets take longer: start them first so no worker is left with a big
            # chunk at the end while the others idle (longest-processing-time-first).
            chunks.sort(key=lambda c: -c[0].size)
        if backend == "serial":
            runner = SerialRunner(work, config)
        elif backend == "process":
            runner = ProcessRunner(work, config, min(workers, len(chunks)), schedule.start_method,
                                   schedule.worker_threads)
    except BaseException:
        if runner is not None:
            runner.close()
        raise
    return runner, chunks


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
    _check_work(work, config)
    workers = require_int("workers", workers, allow_none=True)
    chunk_size = require_int("chunk_size", chunk_size, allow_none=True)
    _check_backend(backend, start_method)
    worker_threads = require_int("worker_threads", worker_threads, allow_none=True)
    sizes, repeats, base_seed = check_grid(sizes, repeats, base_seed)
    units = make_units(sizes, repeats, base_seed)
    stored_config = json_roundtrip(config, "config")

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"out must be a folder (new or a sweep's), but {out} is a file")
    make_folder(out)
    with hold_lock(out):
        manifest, done = update_manifest(out, stored_config, sizes, repeats, base_seed)
        results = ResultsFile(out / RESULTS_FILE, manifest)
        pending = [u for u in units if u.key not in done]
        if not pending:
            if progress:
                print(f"sweep in {out} is complete: all {len(units)} units are done, nothing to run", file=sys.stderr)
            return results.path
        schedule = _Schedule(backend, workers, chunk_size, ray_address, start_method, worker_threads)
        runner, chunks = _plan(work, config, pending, schedule)
        drive(runner, chunks, results, total=len(units), initial=len(units) - len(pending), progress=progress)
    return results.path
