"""The file helpers every output goes through: atomic writes that replace (never follow) a symlink,
appends and reads that refuse a symlink, and inputs that must be regular files of a known size."""

from __future__ import annotations

import os
import threading

import pytest

from sb3_adelta.files import (
    SymlinkError,
    append_lines,
    open_regular,
    parse_json,
    read_json,
    read_regular,
    write_atomic,
    write_json,
)


def test_write_atomic_replaces_a_symlink_and_leaves_its_target_alone(tmp_path):
    target = tmp_path / "precious.txt"
    target.write_text("keep me\n")
    link = tmp_path / "out" / "adelta.h"
    link.parent.mkdir()
    link.symlink_to(target)
    write_atomic(link, "new\n")
    assert target.read_text() == "keep me\n"
    assert not link.is_symlink() and link.read_text() == "new\n"
    assert sorted(p.name for p in link.parent.iterdir()) == ["adelta.h"]  # no temporary left behind


def test_write_atomic_leaves_the_old_file_when_the_write_fails(tmp_path, monkeypatch):
    path = tmp_path / "summary.json"
    path.write_text("old\n")

    def full_disk(fd):
        raise OSError(28, "No space left on device")

    with monkeypatch.context() as m:
        m.setattr(os, "fsync", full_disk)
        with pytest.raises(OSError, match="No space left"):
            write_atomic(path, "new\n")
    assert path.read_text() == "old\n"

    with pytest.raises(TypeError):
        write_atomic(path, 12345)  # neither text nor bytes-like
    assert path.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.json"]


def test_append_refuses_a_symlink_and_a_fifo(tmp_path):
    target = tmp_path / "elsewhere.jsonl"
    target.write_bytes(b'{"a":1}\n')
    link = tmp_path / "results.jsonl"
    link.symlink_to(target)
    with pytest.raises(SymlinkError, match="results.jsonl is a symbolic link"):
        append_lines(link, [b'{"b":2}\n'])
    assert target.read_bytes() == b'{"a":1}\n'
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    done = threading.Event()

    def reader():  # keep the FIFO's read end open so that opening it for writing does not block
        with open(fifo, "rb"):
            done.wait(5)

    t = threading.Thread(target=reader)
    t.start()
    try:
        with pytest.raises(ValueError, match="not a regular file"):
            append_lines(fifo, [b"x\n"])
    finally:
        done.set()
        t.join()


def test_a_repairing_append_cuts_a_torn_line_and_waits_for_the_lock(tmp_path):
    import fcntl

    path = tmp_path / "results.jsonl"
    path.write_bytes(b'{"a":1}\n{"b":')  # a writer killed in the middle of its line
    append_lines(path, [b'{"c":3}\n'])
    assert path.read_bytes() == b'{"a":1}\n{"b":{"c":3}\n'  # a plain append glues onto the fragment
    path.write_bytes(b'{"a":1}\n' + b"x" * 200_000)  # a fragment longer than one block of the backward scan
    append_lines(path, [b'{"c":3}\n'], repair=True)
    assert path.read_bytes() == b'{"a":1}\n{"c":3}\n'
    path.write_bytes(b"no newline at all")
    append_lines(path, [b"d\n"], repair=True)
    assert path.read_bytes() == b"d\n"
    fd = os.open(path, os.O_RDONLY)
    fcntl.flock(fd, fcntl.LOCK_EX)  # another writer holds the file
    appender = threading.Thread(target=append_lines, args=(path, [b"e\n"]), kwargs={"repair": True})
    appender.start()
    try:
        appender.join(0.3)
        assert appender.is_alive() and path.read_bytes() == b"d\n"  # it waits
    finally:
        os.close(fd)
    appender.join(5)
    assert path.read_bytes() == b"d\ne\n"


def test_write_json_is_strict_and_parse_json_refuses_what_json_does_not_hold(tmp_path):
    import json

    path = write_json(tmp_path / "m.json", {"a": float("nan"), "b": [1.5, {"c": None}]})
    assert json.loads(path.read_text()) == {"a": None, "b": [1.5, {"c": None}]}
    with pytest.raises(ValueError, match=r"\$\['b'\]\[0\] is -inf; JSON numbers must be finite"):
        write_json(path, {"b": [float("-inf")]})
    assert read_json(path, 100) == {"a": None, "b": [1.5, {"c": None}]}
    for data, match in [(b"[Infinity]", "x.json: Infinity is not a JSON number"),
                        (b"[-1e400]", "x.json: -1e400 is beyond the range of a float"),
                        (b'{"k": [1, {"z": 1e999}]}', "x.json: 1e999 is beyond"),
                        (b"\xc3\x28", r"x.json: not UTF-8 text \(byte 0"), (b"{", "x.json: not valid JSON"),
                        (b"[" * 65 + b"]" * 65, "x.json: nested deeper than the 64 levels"),
                        (b"[" * 100_000 + b"]" * 100_000, "x.json: nested deeper than the 64 levels"),
                        (b"1" * 5000, "x.json: not valid JSON"), (b"1e999", "x.json: 1e999 is beyond")]:
        with pytest.raises(ValueError, match=match):
            parse_json(data, "x.json")
    assert parse_json(b"[" * 64 + b"]" * 64, "x.json") is not None
    # brackets inside strings (an escaped quote too) are text, not nesting
    assert parse_json(b'[' * 63 + b'"\\"' + b"[" * 100 + b'"' + b']' * 63, "x.json") is not None
    link = tmp_path / "link.json"
    link.symlink_to(path)
    with pytest.raises(SymlinkError):
        read_json(link, 100)


def test_open_regular_refuses_fifos_devices_directories_and_oversized_files(tmp_path):
    fifo = tmp_path / "model.zip"
    os.mkfifo(fifo)
    with pytest.raises(ValueError, match="model.zip is not a regular file"):
        open_regular(fifo, 1 << 20, "model file")  # returns at once: no writer is waited for
    with pytest.raises(ValueError, match="/dev/zero is not a regular file"):
        read_regular("/dev/zero", 1 << 20, "model file")
    with pytest.raises(ValueError, match="is not a regular file"):
        read_regular(tmp_path, 1 << 20)
    big = tmp_path / "big.bin"
    big.write_bytes(b"x" * 101)
    with pytest.raises(ValueError, match="101 bytes, more than the 100 bytes a model file may have"):
        read_regular(big, 100, "model file")
    assert read_regular(big, 101) == b"x" * 101


def test_reads_follow_a_symlink_only_when_asked(tmp_path):
    target = tmp_path / "t.json"
    target.write_text("{}")
    link = tmp_path / "sweep.json"
    link.symlink_to(target)
    assert read_regular(link, 10) == b"{}"
    with pytest.raises(SymlinkError, match="sweep.json is a symbolic link"):
        read_regular(link, 10, follow_symlinks=False)
