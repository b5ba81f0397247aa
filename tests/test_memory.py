"""The allocator setting that keeps a batched step's temporaries in the process."""

import platform
import sys

import numpy as np
import pytest

from sb3_adelta.evaluation import memory as _memory
from sb3_adelta.evaluation.rollout import evaluate_linear_policies


@pytest.mark.skipif(not sys.platform.startswith("linux") or platform.libc_ver()[0] != "glibc",
                    reason="mallopt is glibc's")
def test_retain_freed_memory_applies_once_on_glibc(monkeypatch):
    monkeypatch.setattr(_memory, "_applied", None)
    assert _memory.retain_freed_memory() is True
    assert _memory.retain_freed_memory() is True  # again: a no-op that still says applied


def test_retain_freed_memory_is_a_no_op_off_linux(monkeypatch):
    monkeypatch.setattr(_memory, "_applied", None)
    monkeypatch.setattr(_memory.sys, "platform", "win32")
    assert _memory.retain_freed_memory() is False
    monkeypatch.setattr(_memory, "_applied", None)  # let the next caller apply it for real


def test_the_rollout_asks_for_it(monkeypatch):
    calls = []
    monkeypatch.setattr("sb3_adelta.evaluation.rollout.retain_freed_memory", lambda: calls.append(1) or True)
    from sb3_adelta.linear.basis import pendulum_basis

    evaluate_linear_policies("DiscretePendulum-v0", np.zeros((1, 30)), pendulum_basis(False), 1, horizon=3)
    assert calls == [1]
