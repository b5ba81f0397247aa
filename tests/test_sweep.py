"""The resumable sweep runner: seeds, backends, kill/resume, validation, aggregation."""

from __future__ import annotations

import fcntl
import importlib
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from sb3_adelta.evaluation.episodes import mean_ci
from sb3_adelta.experiments.sweep import (
    ResultsFile,
    SweepWorkError,
    Unit,
    aggregate,
    load_records,
    make_units,
    run_sweep,
    success_distribution,
    to_jsonable,
    unit_seed,
)

# A cheap deterministic work function in a module of its own, so spawned workers, Ray workers and
# a `python -c` subprocess can import it (a function defined in this test file could not be).
WORK_MODULE = '''
import os
import time

import numpy as np


def work(config, units):
    """Per-episode metrics drawn from the unit's seed; optional sleep per unit, optional failure."""
    sleep = float(os.environ.get("SWEEP_WORK_SLEEP", 0))
    out = []
    for u in units:
        if config.get("fail") == [u.size, u.repeat]:
            raise ValueError(f"boom at size {u.size} repeat {u.repeat}")
        time.sleep(sleep)
        rng = np.random.default_rng(u.seed)
        n = config.get("episodes", 6)
        out.append({
            "size": np.int64(u.size), "repeat": u.repeat, "seed": np.uint32(u.seed),
            "success": rng.random(n) < u.size / (u.size + 10),
            "balancing_steps": rng.integers(0, 500, n),
            "mean_abs_action": rng.random((n, 2)),
            "score": np.float32(rng.random()),
        })
    return out[::-1]  # any order is allowed
'''


@pytest.fixture(scope="session")
def work_mod(tmp_path_factory):
    """The module above, importable here and (via PYTHONPATH) in every child process."""
    root = tmp_path_factory.mktemp("workmod")
    (root / "sweep_work_mod.py").write_text(WORK_MODULE)
    with pytest.MonkeyPatch.context() as mp:
        mp.syspath_prepend(str(root))
        mp.setenv("PYTHONPATH", os.pathsep.join(p for p in (str(root), os.environ.get("PYTHONPATH")) if p))
        mp.delenv("SWEEP_WORK_SLEEP", raising=False)
        yield importlib.import_module("sweep_work_mod")


def keys(records):
    return [(r["size"], r["repeat"]) for r in records]


def result_lines(out: Path) -> list[bytes]:
    path = out / "results.jsonl"
    return path.read_bytes().split(b"\n")[:-1] if path.exists() else []


# ---------------------------------------------------------------------------------------------- seeds


def test_unit_seed_deterministic_and_distinct():
    sizes, repeats = [1, 2, 5, 10, 20, 50, 100, 200], 100
    seeds = [unit_seed(7, s, r) for s in sizes for r in range(repeats)]
    assert seeds == [unit_seed(7, s, r) for s in sizes for r in range(repeats)]
    assert len(set(seeds)) == len(seeds)
    assert all(isinstance(x, int) and 0 <= x < 2**32 for x in seeds)
    assert unit_seed(7, 10, 3) == int(np.random.SeedSequence([7, 10, 3]).generate_state(1, np.uint32)[0])
    assert unit_seed(8, 10, 3) != unit_seed(7, 10, 3)
    # make_units: the same seeds, whatever other sizes are in the grid and in which order
    units = make_units([20, 5], 3, base_seed=7)
    assert [(u.size, u.repeat) for u in units] == [(20, 0), (20, 1), (20, 2), (5, 0), (5, 1), (5, 2)]
    assert {u.key: u.seed for u in units} == {u.key: u.seed for u in make_units([5, 20, 50], 4, base_seed=7)
                                              if u.repeat < 3 and u.size != 50}
    assert all(u.seed == unit_seed(7, u.size, u.repeat) for u in units)


# ---------------------------------------------------------------------------------------------- backends


def test_serial_and_process_records_identical_whatever_the_chunking(tmp_path, work_mod):
    sizes, repeats = [5, 20, 10], 4
    ref = load_records(run_sweep(work_mod.work, {}, sizes, repeats, tmp_path / "s1", backend="serial",
                                 chunk_size=1, progress=False))
    assert keys(ref) == sorted((s, r) for s in sizes for r in range(repeats))
    assert all(r["seed"] == unit_seed(0, r["size"], r["repeat"]) for r in ref)
    assert type(ref[0]["success"][0]) is bool and type(ref[0]["balancing_steps"][0]) is int
    assert np.shape(ref[0]["mean_abs_action"]) == (6, 2)
    serial_big = load_records(run_sweep(work_mod.work, {}, sizes, repeats, tmp_path / "s3", backend="serial",
                                        chunk_size=3, progress=False))
    process = load_records(run_sweep(work_mod.work, {}, sizes, repeats, tmp_path / "p", backend="process",
                                     workers=2, progress=False))
    assert serial_big == ref
    assert process == ref
    other_seed = load_records(run_sweep(work_mod.work, {}, sizes, repeats, tmp_path / "b1", base_seed=1,
                                        backend="serial", progress=False))
    assert [r["success"] for r in other_seed] != [r["success"] for r in ref]


def test_ray_backend_identical_records(tmp_path, work_mod):
    ray = pytest.importorskip("ray")
    sizes, repeats = [5, 10], 3
    ref = load_records(run_sweep(work_mod.work, {}, sizes, repeats, tmp_path / "s", backend="serial", progress=False))
    got = load_records(run_sweep(work_mod.work, {}, sizes, repeats, tmp_path / "r", backend="ray", workers=2,
                                 chunk_size=2, progress=False))
    assert got == ref
    assert not ray.is_initialized()  # the runner shuts down the local ray it started


def test_ray_missing_names_the_extra(tmp_path, work_mod, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # makes `import ray` raise ImportError
    with pytest.raises(ImportError, match=r"sb3-adelta\[ray\]"):
        run_sweep(work_mod.work, {}, [5], 2, tmp_path, backend="ray", progress=False)


# ---------------------------------------------------------------------------------------------- kill / resume


def test_kill_and_resume_loses_and_duplicates_nothing(tmp_path, work_mod):
    sizes, repeats, out = [5, 10, 20], 8, tmp_path / "killed"
    code = textwrap.dedent(f"""
        import sweep_work_mod
        from sb3_adelta.experiments.sweep import run_sweep
        run_sweep(sweep_work_mod.work, {{}}, {sizes}, {repeats}, {str(out)!r}, backend="process", workers=2,
                  chunk_size=1, progress=False)
    """)
    env = dict(os.environ, SWEEP_WORK_SLEEP="0.1")
    with open(tmp_path / "stderr.txt", "wb") as err:
        proc = subprocess.Popen([sys.executable, "-c", code], env=env, start_new_session=True, stderr=err)
        try:
            deadline = time.monotonic() + 60
            while len(result_lines(out)) < 4:
                assert proc.poll() is None, (tmp_path / "stderr.txt").read_text()
                assert time.monotonic() < deadline, "the sweep wrote no records in 60 s"
                time.sleep(0.02)
        finally:
            os.killpg(proc.pid, signal.SIGKILL)  # the group: the pool's workers die too
            proc.wait()
    n_killed = len(result_lines(out))
    assert 4 <= n_killed < len(sizes) * repeats, "the sweep finished before the kill: nothing was tested"
    with open(out / "results.jsonl", "ab") as f:  # as if killed in the middle of a write
        f.write(b'{"size":20,"repeat":7,"seed":12')

    path = run_sweep(work_mod.work, {}, sizes, repeats, out, backend="serial", progress=False)
    ref = load_records(run_sweep(work_mod.work, {}, sizes, repeats, tmp_path / "ref", backend="serial",
                                 progress=False))
    data = path.read_bytes()
    assert data.endswith(b"\n")
    lines = data.split(b"\n")[:-1]
    assert len(lines) == len(sizes) * repeats  # each unit exactly once
    parsed = [json.loads(line) for line in lines]  # every line whole
    assert len(set(keys(parsed))) == len(parsed)
    assert load_records(out) == ref


def _children(pid):
    """PIDs of ``pid``'s children (Linux /proc)."""
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as f:
            return [int(c) for c in f.read().split()]
    except FileNotFoundError:
        return []


def _alive(pid):
    """Running and not a zombie (PID 1 of a container may never reap an orphan)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not os.path.exists("/proc/self/task"), reason="reads child PIDs from Linux /proc")
@pytest.mark.parametrize("how", ["SIGKILL", "SIGTERM"])
def test_killing_the_main_process_leaves_no_worker_behind(how, tmp_path, work_mod):
    out = tmp_path / "killed"
    code = textwrap.dedent(f"""
        import signal, sweep_work_mod
        from sb3_adelta.cli import _terminate
        from sb3_adelta.experiments.sweep import run_sweep
        signal.signal(signal.SIGTERM, _terminate)  # as the command line does
        run_sweep(sweep_work_mod.work, {{}}, [5, 10], 4, {str(out)!r}, backend="process", workers=2, chunk_size=1,
                  progress=False)
    """)
    env = dict(os.environ, SWEEP_WORK_SLEEP="30")  # every unit outlives the test by far
    with open(tmp_path / "stderr.txt", "wb") as err:
        proc = subprocess.Popen([sys.executable, "-c", code], env=env, stderr=err)  # only the main gets the signal
        try:
            deadline = time.monotonic() + 60
            while len(_children(proc.pid)) < 3:  # the resource tracker and two workers
                assert proc.poll() is None, (tmp_path / "stderr.txt").read_text()
                assert time.monotonic() < deadline, "the pool did not start in 60 s"
                time.sleep(0.05)
            time.sleep(1.0)  # the workers are inside their first unit
            children = _children(proc.pid)
            proc.send_signal(getattr(signal, how))
            proc.wait(timeout=30)
            deadline = time.monotonic() + 15
            while any(_alive(c) for c in children) and time.monotonic() < deadline:
                time.sleep(0.1)
            assert not [c for c in children if _alive(c)], f"alive after {how} of the main process"
        finally:
            if proc.poll() is None:
                proc.kill()
    stderr = (tmp_path / "stderr.txt").read_text()
    if how == "SIGTERM":
        assert proc.returncode != -signal.SIGTERM and "leaked semaphore" not in stderr, stderr


def test_a_second_sweep_on_the_same_folder_is_refused(tmp_path, work_mod):
    import fcntl

    from sb3_adelta.experiments.sweep import LOCK_FILE, SweepBusyError

    out = tmp_path / "busy"
    run_sweep(work_mod.work, {}, [5], 1, out, backend="serial", progress=False)
    fd = os.open(out / LOCK_FILE, os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # as a running sweep holds it
        with pytest.raises(SweepBusyError, match="another sweep is running"):
            run_sweep(work_mod.work, {}, [5, 10], 1, out, backend="serial", progress=False)
    finally:
        os.close(fd)


def test_a_finished_sweep_says_it_is_complete(tmp_path, work_mod, capsys):
    run_sweep(work_mod.work, {}, [5], 2, tmp_path / "done", backend="serial", progress=False)
    run_sweep(work_mod.work, {}, [5], 2, tmp_path / "done", backend="serial", progress=True)
    assert "complete: all 2 units are done" in capsys.readouterr().err


def test_sweep_refuses_a_file_as_its_folder_and_absurd_grids(tmp_path, work_mod):
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="is a file"):
        run_sweep(work_mod.work, {}, [5], 1, tmp_path / "file", backend="serial", progress=False)
    with pytest.raises(ValueError, match="units"):
        make_units(list(range(1, 1001)), 10_000)
    with pytest.raises(ValueError, match="more than"):
        make_units(range(1, 2_000_001), 1)  # refused at once, not after an O(n²) duplicate check


def test_a_reader_leaves_a_partial_line_in_the_file_and_the_writer_cuts_it(tmp_path):
    rf = ResultsFile(tmp_path / "r.jsonl")
    assert rf.load() == {}
    rf.append([{"size": 5, "repeat": 0, "seed": 1, "x": np.arange(3)}, {"size": 5, "repeat": 1, "seed": 2}])
    with open(rf.path, "ab") as f:
        f.write(b'{"size": 5, "repeat": 2, "seed": 3}')  # whole JSON, but no newline yet: still being written
    torn = rf.path.read_bytes()
    assert sorted(rf.load()) == [(5, 0), (5, 1)]
    assert rf.path.read_bytes() == torn  # a reader never changes the file
    rf.append([{"size": 5, "repeat": 2, "seed": 3}])  # the writer cuts the fragment before it appends
    assert rf.path.read_bytes() == torn[: torn.rindex(b"\n") + 1] + b'{"size":5,"repeat":2,"seed":3}\n'
    assert rf.load()[(5, 0)]["x"] == [0, 1, 2] and sorted(rf.load()) == [(5, 0), (5, 1), (5, 2)]
    with open(rf.path, "ab") as f:
        f.write(b'{"size": 5, "repeat": 1, "seed": 2}\n')
    with pytest.raises(ValueError, match="size=5 repeat=1"):
        rf.load()
    bad = ResultsFile(tmp_path / "bad.jsonl")
    bad.path.write_bytes(b'{"size": 5, "repeat": 0, "seed": 1}\nnot json\n')
    with pytest.raises(ValueError, match="bad.jsonl:2"):
        bad.load()


def counting_work():
    """A serial work function recording which units it was called for."""
    calls: list[tuple[int, int]] = []

    def work(config, units):
        calls.extend(u.key for u in units)
        return [{"size": u.size, "repeat": u.repeat, "seed": u.seed, "success": [u.seed % 2 == 0]} for u in units]

    return work, calls


def test_resume_skips_done_units_and_grows_the_grid(tmp_path):
    work, calls = counting_work()
    cfg = {"lr": 0.1, "basis": (3, 3)}
    run_sweep(work, cfg, [5, 10], 3, tmp_path, backend="serial", progress=False)
    assert sorted(calls) == [(s, r) for s in (5, 10) for r in range(3)]
    calls.clear()
    run_sweep(work, cfg, [5, 10], 3, tmp_path, backend="serial", progress=False)
    assert calls == []
    run_sweep(work, cfg, [5, 10, 20], 4, tmp_path, backend="serial", progress=False)
    assert sorted(calls) == [(5, 3), (10, 3), (20, 0), (20, 1), (20, 2), (20, 3)]
    manifest = json.loads((tmp_path / "sweep.json").read_text())
    assert manifest == {"config": {"lr": 0.1, "basis": [3, 3]}, "sizes": [5, 10, 20], "repeats": 4, "base_seed": 0}
    calls.clear()
    run_sweep(work, cfg, [10], 2, tmp_path, backend="serial", progress=False)  # a sub-grid: all done
    assert calls == []
    assert json.loads((tmp_path / "sweep.json").read_text()) == manifest  # the grid never shrinks
    assert keys(load_records(tmp_path)) == [(s, r) for s in (5, 10, 20) for r in range(4)]

    with pytest.raises(ValueError, match=r"config\['lr'\].*0\.1.*0\.2"):
        run_sweep(work, {"lr": 0.2, "basis": (3, 3)}, [5], 1, tmp_path, backend="serial", progress=False)
    with pytest.raises(ValueError, match=r"config\['gamma'\] is new"):
        run_sweep(work, {**cfg, "gamma": 0.9}, [5], 1, tmp_path, backend="serial", progress=False)
    with pytest.raises(ValueError, match="base_seed"):
        run_sweep(work, cfg, [5], 1, tmp_path, base_seed=3, backend="serial", progress=False)
    assert calls == []
    assert json.loads((tmp_path / "sweep.json").read_text()) == manifest


def test_results_without_manifest_and_concurrent_sweeps_are_refused(tmp_path):
    work, calls = counting_work()
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "results.jsonl").write_text('{"size": 5, "repeat": 0, "seed": 1}\n')
    with pytest.raises(ValueError, match="without sweep.json"):
        run_sweep(work, {}, [5], 1, tmp_path / "a", backend="serial", progress=False)
    (tmp_path / "b").mkdir()
    fd = os.open(tmp_path / "b" / ".sweep.lock", os.O_RDWR | os.O_CREAT)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        with pytest.raises(RuntimeError, match="another sweep is running"):
            run_sweep(work, {}, [5], 1, tmp_path / "b", backend="serial", progress=False)
    finally:
        os.close(fd)
    run_sweep(work, {}, [5], 1, tmp_path / "b", backend="serial", progress=False)  # lock released: runs
    assert calls == [(5, 0)]


def test_progress_bar_counts_done_units(tmp_path, capsys):
    work, _ = counting_work()
    run_sweep(work, {}, [5], 2, tmp_path, backend="serial", progress=False)
    assert capsys.readouterr().err == ""
    run_sweep(work, {}, [5], 4, tmp_path, backend="serial", progress=True)
    err = capsys.readouterr().err
    assert "2/4" in err and "4/4" in err


# ------------------------------------------------------------------------------------ a reader beside the writer

# Appends records with ResultsFile.append, each line's os.write split in two with a pause between: the
# kernel may show a line that is being written part by part, and the pause widens that moment so that a
# reader meets it on most records instead of once in thousands.
SLOW_WRITER = """
import os, sys, time
from sb3_adelta.experiments.store import ResultsFile

write = os.write

def in_two_parts(fd, data):
    half = len(data) // 2
    done = write(fd, data[:half])
    time.sleep(0.003)
    return done + write(fd, data[half:])

os.write = in_two_parts
results = ResultsFile(sys.argv[1])
for i in range(int(sys.argv[2])):
    results.append([{"size": 5, "repeat": i, "seed": i, "pad": "x" * 5000}])
"""


def test_a_reader_loses_no_record_that_another_process_is_appending(tmp_path):
    path, n = tmp_path / "results.jsonl", 150
    writer = subprocess.Popen([sys.executable, "-c", SLOW_WRITER, str(path), str(n)], stderr=subprocess.PIPE)
    seen = torn = 0
    try:
        while writer.poll() is None:
            data = path.read_bytes() if path.exists() else b""
            torn += bool(data) and not data.endswith(b"\n")
            count = len(ResultsFile(path).load())
            assert count >= seen, "a record that was read before has gone"
            seen = count
    finally:
        writer.wait(timeout=60)
    assert writer.returncode == 0, writer.stderr.read().decode()[-2000:]
    assert torn > 0, "the reader never looked while a record was half-written: nothing was tested"
    assert sorted(ResultsFile(path).load()) == [(5, i) for i in range(n)]
    assert len(path.read_bytes().split(b"\n")) == n + 1  # every line whole, none glued to a fragment


# -------------------------------------------------------------------------------------------- tampered folders


def finished_sweep(out, sizes=(5, 10), repeats=2):
    """A sweep folder as run_sweep leaves it, for the tests to tamper with."""
    work, _ = counting_work()
    run_sweep(work, {"lr": 0.1}, list(sizes), repeats, out, backend="serial", progress=False)
    return work


def add_line(out, line: bytes):
    with open(out / "results.jsonl", "ab") as f:
        f.write(line + b"\n")


@pytest.mark.parametrize(
    "line, match",
    [
        (b'{"size":99,"repeat":0,"seed":%d,"success":[true]}' % unit_seed(0, 99, 0),
         r"results.jsonl:5: size=99 repeat=0 is not a unit of the sweep \(sizes \[5, 10\], repeats 0..1\)"),
        (b'{"size":5,"repeat":7,"seed":%d,"success":[true]}' % unit_seed(0, 5, 7),
         "results.jsonl:5: size=5 repeat=7 is not a unit of the sweep"),
        (b'{"size":5,"repeat":0,"seed":1,"success":[true]}', "results.jsonl:5: size=5 repeat=0 has seed 1"),
        (b'{"size":10,"repeat":1,"seed":%d,"success":[NaN]}' % unit_seed(0, 10, 1),
         "results.jsonl:5: NaN is not a JSON number; numbers must be finite"),
        (b'{"size":10,"repeat":1,"seed":%d,"success":[1e999]}' % unit_seed(0, 10, 1),
         "results.jsonl:5: 1e999 is beyond the range of a float; numbers must be finite"),
        (b'{"size":10,"repeat":1,"seed":%d,"success":"abc"}' % unit_seed(0, 10, 1),
         r"results.jsonl:5: 'success' holds \"abc\"; a metric is null, a number or a list of numbers"),
        (b'{"size":10,"repeat":1,"seed":%d,"success":[true,[false,{}]]}' % unit_seed(0, 10, 1),
         "results.jsonl:5: 'success' holds"),
        (b'{"size":"10","repeat":1,"seed":1}', "results.jsonl:5: a record needs int fields"),
        (b'[1, 2]', "results.jsonl:5: a record needs int fields"),
        (b'{"size":10,"repeat":1,"seed":1,"x":' + b"[" * 100_000 + b"]" * 100_000 + b"}",
         "results.jsonl:5: nested deeper than the 64 levels"),
        (b'{"size":10,"repeat":1,"seed":1,"x":"\xff"}', r"results.jsonl:5: not UTF-8 text \(byte 36"),
    ],
    ids=["size not in the grid", "repeat not in the grid", "wrong seed", "NaN", "1e999", "a string metric",
         "a dict in a metric", "a string size", "a list", "nested 10^5 deep", "not UTF-8"],
)
def test_a_tampered_record_is_refused_naming_the_file_and_line(tmp_path, line, match):
    out = tmp_path / "s"
    finished_sweep(out, repeats=2)
    add_line(out, line)
    before = (out / "results.jsonl").read_bytes()
    with pytest.raises(ValueError, match=match):
        load_records(out)
    work, calls = counting_work()
    with pytest.raises(ValueError, match=match):  # a resume refuses it too, before any unit runs
        run_sweep(work, {"lr": 0.1}, [5, 10], 3, out, backend="serial", progress=False)
    assert calls == [] and (out / "results.jsonl").read_bytes() == before


def test_a_record_that_is_not_finite_is_refused_when_written(tmp_path):
    def work(config, units):
        return [{"size": u.size, "repeat": u.repeat, "seed": u.seed, "success": np.array([np.nan])} for u in units]

    with pytest.raises(SweepWorkError, match=r"record\['success'\]: the array holds a number that is not finite"):
        run_sweep(work, {}, [5], 1, tmp_path, backend="serial", progress=False)
    with pytest.raises(ValueError, match="config must be JSON-serialisable.*not a finite number"):
        run_sweep(work, {"ridge": float("inf")}, [5], 1, tmp_path / "b", backend="serial", progress=False)


MANIFEST = {"config": {"lr": 0.1}, "sizes": [5, 10], "repeats": 2, "base_seed": 0}


@pytest.mark.parametrize(
    "content, match",
    [
        (b"not json", r"sweep.json: not valid JSON \(Expecting value: line 1 column 1"),
        (b"[1, 2]", "sweep.json: a sweep manifest is a JSON object with config, sizes, repeats, base_seed, got a "
                    "JSON list"),
        (b"\xff\xfe{}", r"sweep.json: not UTF-8 text \(byte 0"),
        (b"", "sweep.json: not valid JSON"),
        (json.dumps({**MANIFEST, "sizes": "abc"}).encode(), 'sweep.json: sizes must be a JSON list of distinct '
                                                           'positive ints, got "abc"'),
        (json.dumps({**MANIFEST, "sizes": [5, -1]}).encode(), r"sweep.json: sizes must be positive ints, got \[-1\]"),
        (json.dumps({**MANIFEST, "sizes": [5, 5]}).encode(), "sweep.json: sizes must not repeat"),
        (json.dumps({**MANIFEST, "repeats": "two"}).encode(), "sweep.json: repeats must be an integer >= 1, got 'two'"),
        (json.dumps({**MANIFEST, "repeats": None}).encode(), "sweep.json: repeats must be an integer >= 1, got None"),
        (json.dumps({**MANIFEST, "base_seed": 1.5}).encode(), "sweep.json: base_seed must be a non-negative int"),
        (json.dumps({k: v for k, v in MANIFEST.items() if k != "repeats"}).encode(),
         "sweep.json: a sweep manifest has the fields .*; repeats missing"),
        (json.dumps({**MANIFEST, "extra": 1}).encode(), "sweep.json: .*unknown 'extra'"),
        (b'{"config": {"lr": NaN}, "sizes": [5, 10], "repeats": 2, "base_seed": 0}',
         "sweep.json: NaN is not a JSON number"),
        (b'{"config": ' + b"[" * 100_000 + b"]" * 100_000 + b', "sizes": [5], "repeats": 1, "base_seed": 0}',
         "sweep.json: nested deeper than the 64 levels"),
    ],
    ids=["not JSON", "a list", "not UTF-8", "empty", "sizes a string", "a negative size", "a size twice",
         "repeats a string", "repeats null", "a float seed", "no repeats", "an unknown field", "NaN",
         "nested 10^5 deep"],
)
def test_a_broken_manifest_is_one_clear_error_and_is_left_as_it_is(tmp_path, content, match):
    out = tmp_path / "s"
    finished_sweep(out)
    (out / "sweep.json").write_bytes(content)
    work, calls = counting_work()
    with pytest.raises(ValueError, match=match):
        run_sweep(work, {"lr": 0.1}, [5, 10, 20], 2, out, backend="serial", progress=False)
    with pytest.raises(ValueError, match=match):
        load_records(out)
    assert calls == [] and (out / "sweep.json").read_bytes() == content


def test_a_manifest_that_is_a_fifo_or_too_large_is_refused_before_it_is_read(tmp_path, monkeypatch):
    import sb3_adelta.experiments.store as store

    out = tmp_path / "s"
    finished_sweep(out)
    (out / "sweep.json").unlink()
    os.mkfifo(out / "sweep.json")  # opening it to read would wait for a writer forever
    with pytest.raises(ValueError, match="sweep.json is not a regular file; a sweep manifest must be one"):
        load_records(out)
    (out / "sweep.json").unlink()
    (out / "sweep.json").write_text(json.dumps(MANIFEST))
    monkeypatch.setattr(store, "MANIFEST_LIMIT", 20)
    with pytest.raises(ValueError, match="sweep.json is .* bytes, more than the 20 bytes a sweep manifest may have"):
        load_records(out)


def test_a_reproduction_folder_with_a_broken_manifest_is_one_line_on_stderr(tmp_path, capsys):
    from sb3_adelta.cli import main
    from sb3_adelta.experiments.reproduce import folder_of

    folder = folder_of("pendulum-lspi-50", quick=True, symmetry=True, out=tmp_path)
    folder.mkdir(parents=True)
    (folder / "sweep.json").write_text('{"config": {}, "sizes": [100, 800], "repeats": null, "base_seed": 0}')
    assert main(["reproduce", "pendulum-lspi-50", "--quick", "--out", str(tmp_path), "--no-progress",
                 "--backend", "serial"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert f"{folder / 'sweep.json'}: repeats must be an integer >= 1, got None" in err


# ---------------------------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    "bug, match",
    [
        ("missing", r"no record for \[size=10 repeat=1\]"),
        ("seed", "size=10 repeat=0 has seed"),
        ("twice", "two records for size=10 repeat=0"),
        ("foreign", "size=99 repeat=0, not a unit of the chunk"),
        ("set", r"record\['x'\]: set"),
        ("no_seed", "needs int fields"),
        ("not_list", "expected a list of dicts"),
    ],
)
def test_bad_records_are_refused_and_earlier_ones_kept(tmp_path, bug, match):
    def work(config, units):
        recs = [{"size": u.size, "repeat": u.repeat, "seed": u.seed} for u in units]
        if units[0].size != 10:
            return recs
        if bug == "missing":
            recs.pop()
        elif bug == "seed":
            recs[0]["seed"] += 1
        elif bug == "twice":
            recs.append(dict(recs[0]))
        elif bug == "foreign":
            recs[0]["size"] = 99
        elif bug == "set":
            recs[0]["x"] = {1, 2}
        elif bug == "no_seed":
            del recs[0]["seed"]
        elif bug == "not_list":
            return recs[0]
        return recs

    with pytest.raises(RuntimeError, match=match) as info:
        run_sweep(work, {}, [5, 10, 20], 2, tmp_path, backend="serial", chunk_size=2, progress=False)
    assert isinstance(info.value, SweepWorkError) and {u.size for u in info.value.units} == {10}
    assert keys(load_records(tmp_path)) == [(5, 0), (5, 1)]  # written before; nothing after the bad chunk


def test_worker_exception_names_the_unit_keeps_records_and_resumes(tmp_path):
    fail = [True]

    def work(config, units):
        if fail[0] and any(u.key == (10, 1) for u in units):
            raise ZeroDivisionError("boom")
        return [{"size": u.size, "repeat": u.repeat, "seed": u.seed} for u in units]

    with pytest.raises(RuntimeError, match=r"size=10 repeat=1.*boom") as info:
        run_sweep(work, {}, [5, 10, 20], 3, tmp_path, backend="serial", chunk_size=1, progress=False)
    assert isinstance(info.value.__cause__, ZeroDivisionError)
    assert info.value.units == [Unit(10, 1, unit_seed(0, 10, 1))]
    assert keys(load_records(tmp_path)) == [(5, 0), (5, 1), (5, 2), (10, 0)]  # scheduling stopped
    fail[0] = False
    run_sweep(work, {}, [5, 10, 20], 3, tmp_path, backend="serial", chunk_size=1, progress=False)
    assert keys(load_records(tmp_path)) == [(s, r) for s in (5, 10, 20) for r in range(3)]


def test_worker_exception_in_a_process_pool(tmp_path, work_mod):
    with pytest.raises(RuntimeError, match=r"size=10 repeat=1.*boom at size 10 repeat 1") as info:
        run_sweep(work_mod.work, {"fail": [10, 1]}, [5, 10], 3, tmp_path, backend="process", workers=2,
                  chunk_size=1, progress=False)
    assert isinstance(info.value.__cause__, ValueError)
    done = keys(load_records(tmp_path))  # whatever completed is kept, the failed unit is not
    assert (10, 1) not in done and len(done) == len(set(done))
    with pytest.raises(ValueError, match="picklable"):
        run_sweep(lambda c, u: [], {}, [5], 1, tmp_path / "lambda", backend="process", progress=False)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"sizes": []}, "sizes"),
        ({"sizes": [0, 5]}, "sizes must be positive"),
        ({"sizes": [5, 2.5]}, "sizes must be positive ints"),
        ({"sizes": [5, 10, 5]}, "sizes must not repeat"),
        ({"sizes": 5}, "sizes must be a non-empty sequence"),
        ({"repeats": 0}, "repeats"),
        ({"workers": 0}, "workers"),
        ({"chunk_size": 0}, "chunk_size"),
        ({"backend": "thread"}, "backend must be one of 'serial', 'process', 'ray'"),
        ({"base_seed": -1}, "base_seed"),
        ({"start_method": "fork"}, "start_method"),
        ({"config": {"x": object()}}, "config must be JSON-serialisable"),
    ],
)
def test_bad_inputs(tmp_path, kwargs, match):
    work, calls = counting_work()
    args = {"config": {}, "sizes": [5, 10], "repeats": 2, "out": tmp_path / "out", **kwargs}
    with pytest.raises(ValueError, match=match):
        run_sweep(work, backend=kwargs.get("backend", "serial"), progress=False,
                  **{k: v for k, v in args.items() if k != "backend"})
    assert calls == [] and not (tmp_path / "out" / "results.jsonl").exists()


def test_to_jsonable():
    rec = {"a": np.float32(0.5), "b": np.array([[1, 2]], np.int16), "c": (np.bool_(True), None), "d": "x"}
    out = to_jsonable(rec)
    assert out == {"a": 0.5, "b": [[1, 2]], "c": [True, None], "d": "x"}
    assert type(out["a"]) is float and type(out["b"][0][0]) is int and type(out["c"][0]) is bool
    with pytest.raises(TypeError, match=r"record\['e'\]"):
        to_jsonable({"e": {1}})
    with pytest.raises(TypeError, match="key 1"):
        to_jsonable({1: 2})


# ---------------------------------------------------------------------------------------------- aggregation

T_975_2, T_975_1 = 4.302652729749462, 12.706204736174694  # Student-t quantiles, 2 and 1 degrees of freedom

RECORDS = [
    {"size": 10, "repeat": 0, "seed": 0, "success": [True, False, True, True], "steps_to_goal": [-1, 30, 50, -1],
     "mean_abs_action": [[1, 3], [2, 2], [0, 4], [1, 1]], "closest_distance": [1.0, 2.0, 3.0, 6.0]},
    {"size": 10, "repeat": 1, "seed": 0, "success": [False, False, True, True], "steps_to_goal": [-1, -1, -1, -1],
     "mean_abs_action": [0.5, 0.5, 1.0, 1.0], "closest_distance": [0.0, 0.0, 0.0, 0.0]},
    {"size": 10, "repeat": 2, "seed": 0, "success": [True, True, True, True], "steps_to_goal": [10, 20, 30, 40],
     "mean_abs_action": [[2, 2], [2, 2], [2, 2], [2, 2]], "closest_distance": [1.0, 1.0, 1.0, 1.0]},
    {"size": 20, "repeat": 0, "seed": 0, "success": [True, False], "steps_to_goal": [-1, -1],
     "mean_abs_action": [[0.0, 1.0, 2.0]] * 2},
]


def test_aggregate_against_hand_computed_values():
    agg = aggregate(RECORDS)
    assert sorted(agg) == [10, 20]
    a = agg[10]
    assert a["units"] == 3
    # success: unit means 0.75, 0.5, 1.0 → mean 0.75, sd 0.25
    assert a["success"] == pytest.approx(0.75)
    assert a["success_ci"] == pytest.approx(T_975_2 * 0.25 / math.sqrt(3))
    # steps_to_goal: −1 left out → 40, (none: dropped), 25
    assert a["steps_to_goal"] == pytest.approx(32.5) and a["steps_to_goal_units"] == 2
    assert a["steps_to_goal_ci"] == pytest.approx(T_975_1 * np.std([40, 25], ddof=1) / math.sqrt(2))
    # mean_abs_action: variables averaged per episode → (2 + 2 + 2 + 1) / 4 = 1.75, 0.75, 2.0
    assert a["mean_abs_action"] == pytest.approx((1.75 + 0.75 + 2.0) / 3)
    assert a["mean_abs_action_ci"] == pytest.approx(T_975_2 * np.std([1.75, 0.75, 2.0], ddof=1) / math.sqrt(3))
    assert a["closest_distance"] == pytest.approx(4 / 3)  # unit means 3, 0, 1
    assert "crashed" not in a and "balancing_steps_ci" not in a  # not in the records: skipped
    b = agg[20]
    assert b["units"] == 1 and b["success"] == 0.5 and b["success_ci"] == 0.0
    assert b["mean_abs_action"] == pytest.approx(1.0)
    assert b["steps_to_goal_units"] == 0 and math.isnan(b["steps_to_goal"])
    assert "closest_distance" not in b
    only = aggregate(RECORDS, metrics=["success"], confidence=0.9)
    assert set(only[10]) == {"units", "success", "success_ci", "success_low", "success_high"}  # a fraction: Wilson
    assert only[10]["success_ci"] == pytest.approx(2.9199855803537242 * 0.25 / math.sqrt(3))


def test_aggregate_matches_a_per_unit_loop_on_random_records(work_mod):
    units = make_units([5, 10], 7)
    records = to_jsonable(work_mod.work({"episodes": 9}, units))
    agg = aggregate(records)
    for size in (5, 10):
        recs = [r for r in records if r["size"] == size]
        for m in ("success", "balancing_steps", "mean_abs_action"):
            mean, half = mean_ci([np.mean([np.mean(e) for e in r[m]]) for r in recs])
            assert agg[size][m] == pytest.approx(mean) and agg[size][f"{m}_ci"] == pytest.approx(half)


def test_success_distribution():
    counts, edges = success_distribution(RECORDS, 10, bins=4)
    np.testing.assert_allclose(edges, [0, 0.25, 0.5, 0.75, 1.0])
    assert counts.tolist() == [0, 0, 1, 2]  # rates 0.5, 0.75 and 1.0 (the last bin holds 1.0)
    counts, _ = success_distribution(RECORDS, 20)
    assert counts.sum() == 1 and counts[5] == 1
    with pytest.raises(ValueError, match=r"size 30 has no records; sizes present: \[10, 20\]"):
        success_distribution(RECORDS, 30)


def test_the_sweep_api_keeps_its_home_and_the_split_modules_hold_the_work():
    import sb3_adelta.evaluation.episodes as evaluation
    import sb3_adelta.evaluation.stats as stats
    import sb3_adelta.experiments.runners as runners
    import sb3_adelta.experiments.store as store
    import sb3_adelta.experiments.sweep as sweep

    assert evaluation.mean_ci is stats.mean_ci is mean_ci
    assert (sweep.aggregate, sweep.success_distribution) == (stats.aggregate, stats.success_distribution)
    assert (sweep.ResultsFile, sweep.load_records, sweep.to_jsonable, sweep.SweepBusyError) == (
        store.ResultsFile, store.load_records, store.to_jsonable, store.SweepBusyError)
    assert (sweep.BACKENDS, sweep.SweepWorkError) == (runners.BACKENDS, runners.SweepWorkError)
    for name in sweep.__all__:
        assert hasattr(sweep, name), name
    # every backend has the shape the scheduler drives
    for runner in (runners.SerialRunner, runners.ProcessRunner, runners.RayRunner):
        assert all(callable(getattr(runner, m)) for m in ("submit", "wait", "result", "stop", "close", "abort"))
