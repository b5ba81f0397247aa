"""Runs rl_zoo3's train for tests/test_rl_zoo.py: one job (a JSON line on stdin) at a time, each answered by a
JSON line on stdout. One process imports rl_zoo3 once for all the jobs, and never the test process itself:
importing rl_zoo3 patches gymnasium's TimeLimit for the whole process.

A job is ``{"via": "rl_zoo3" | "sb3_adelta", "argv": [...], "log": path}``: ``python -m rl_zoo3.train ARGV``
or ``python -m sb3_adelta.rl_zoo ARGV``, its output into ``log``; the answer is ``{"ok": bool}``.
"""

from __future__ import annotations

import contextlib
import json
import sys
import traceback

import rl_zoo3.train
import torch

from sb3_adelta import rl_zoo


def run(job: dict) -> bool:
    with open(job["log"], "w") as log, contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
        try:
            if job["via"] == "rl_zoo3":
                sys.argv = ["rl_zoo3.train", *job["argv"]]
                rl_zoo3.train.train()
            else:
                rl_zoo.main(job["argv"])
            return True
        except (Exception, SystemExit):  # argparse exits on a bad option
            traceback.print_exc()
            return False


if __name__ == "__main__":
    torch.set_num_threads(1)  # tiny networks: more threads only contend for the shared cores
    answers = sys.stdout
    for line in sys.stdin:
        answers.write(json.dumps({"ok": run(json.loads(line))}) + "\n")
        answers.flush()
