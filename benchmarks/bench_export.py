"""What an exported controller costs on a device, how well it agrees with Python, and its step time.

Run: ``python benchmarks/bench_export.py [--repeats 7]`` (needs gcc and size). For the pendulum (RBF
basis, LSPI on 1000 episodes with the mirror) and the bicycle (polynomial basis, 15000 episodes), in
both numeric builds, it prints: the object's text/data/bss bytes at -O2 and -Os (``size``; the constant
tables count as text), the state struct's RAM (``sizeof``), the arithmetic per step counted from the
generated code, the decisions' agreement with Python on 10^5 states of real episodes and, for the
pendulum, 20 closed-loop episodes of 15000 steps (:mod:`sb3_adelta.export.verify`), and the median ns per
step of the C step (over states of one episode, in a loop in C) against the Python step of one env row
(front-end observation, Q-values, argmax, controller step), in one run.
"""

from __future__ import annotations

import argparse
import ctypes
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import sb3_adelta  # noqa: F401  (registers the ids)
from sb3_adelta import LSPI
from sb3_adelta.evaluation.rollout import linear_weights
from sb3_adelta.export import NUMERIC_BUILDS, export_c
from sb3_adelta.export.verify import closed_loop, compile_library, decision_agreement

CASES = {
    "pendulum (RBF 1 + 3×3×3)": ("AdaptiveDeltaPendulum-v0", 1000, {"ridge": 0.03}),
    "bicycle (29 polynomial terms)": ("AdaptiveDeltaBicycle-v0", 15000,
                                      {"gamma": 0.8, "collection_envs": 1024, "collection_max_episode_steps": 15,
                                       "collection_options": {"start": "random"}}),
}
TIMER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdint.h>
#include <time.h>
#include "NAME.h"
/* ns per NAME_step over n observations, the median of `repeats` passes of `loops` sweeps each */
double NAME_bench(const OBS_T *obs, int32_t n, int32_t loops, int32_t repeats, volatile OBS_T *sink) {
    double best[64];
    int32_t r, l, i, j;
    NAME_state s;
    OBS_T a[UNAME_N_VARS];
    for (r = 0; r < repeats && r < 64; ++r) {
        struct timespec t0, t1;
        NAME_reset(&s);
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (l = 0; l < loops; ++l)
            for (i = 0; i < n; ++i) { NAME_step(&s, obs + (int64_t)i * UNAME_OBS_DIM, a); *sink += a[0]; }
        clock_gettime(CLOCK_MONOTONIC, &t1);
        best[r] = ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / ((double)loops * n);
    }
    for (i = 1; i < r; ++i)  /* insertion sort, for the median */
        for (j = i; j > 0 && best[j] < best[j - 1]; --j) { double t = best[j]; best[j] = best[j - 1]; best[j - 1] = t; }
    return best[r / 2];
}
"""


def _episode_states(env: gym.Env, model: LSPI, steps: int) -> tuple[np.ndarray, list[float]]:
    """The plant observations of one greedy episode (restarted where it ends) and the Python step times."""
    basis, w, b = linear_weights(model)
    front = env.get_wrapper_attr("front_end").fresh(1)
    obs, _ = env.reset(seed=0)
    plant = env.get_wrapper_attr("front_end").observation_space.shape[0] - front.n_vars * len(front.observe)
    states, times = [], []
    for _ in range(steps):
        states.append(np.asarray(obs[:plant], dtype=np.float32))
        start = time.perf_counter()  # the Python step the C step replaces, on one row
        full = front.observation(states[-1][None])
        action = int((basis.q_values(full, w) + b).argmax(axis=1)[0])
        front.step(np.array([action]))
        times.append(time.perf_counter() - start)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset()
            front = front.fresh(1)
    return np.array(states), times


def _size(obj: Path) -> tuple[int, int, int]:
    line = subprocess.run(["size", str(obj)], check=True, capture_output=True, text=True).stdout.splitlines()[1]
    text, data, bss = (int(v) for v in line.split()[:3])
    return text, data, bss


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--steps", type=int, default=5000, help="states of the episode the steps are timed on")
    args = parser.parse_args()
    gcc = shutil.which("gcc")
    if gcc is None or shutil.which("size") is None:
        raise SystemExit("needs gcc and size")
    work = Path(tempfile.mkdtemp())
    for label, (env_id, n_episodes, hyperparams) in CASES.items():
        env = gym.make(env_id)
        model = LSPI("LinearQPolicy", env, seed=0, symmetry="mirror", **hyperparams).learn(0, n_episodes=n_episodes)
        states, py_times = _episode_states(env, model, args.steps)
        py_ns = float(np.median(py_times)) * 1e9
        for numeric in NUMERIC_BUILDS:
            _one_build(label, env_id, env, model, numeric, work / numeric, gcc, states, py_ns, args.repeats)
    print("(the Python step is the same for both builds: one row through the front end and the Q-values)")


def _one_build(label: str, env_id: str, env: gym.Env, model: LSPI, numeric: str, work: Path, gcc: str,
               states: np.ndarray, py_ns: float, repeats: int) -> None:
    ex = export_c(model, env, work, "ctl", numeric=numeric)
    sizes = {}
    for opt in ("-O2", "-Os"):
        obj = work / f"ctl{opt}.o"
        subprocess.run([gcc, "-std=c99", "-Wall", "-Wextra", "-Werror", opt, "-c", str(ex.source), "-o", str(obj)],
                       check=True)
        sizes[opt] = _size(obj)
    probe = work / "sizeof.c"
    probe.write_text('#include <stdio.h>\n#include "ctl.h"\nint main(void) { printf("%zu", sizeof(ctl_state)); '
                     "return 0; }\n")
    subprocess.run([gcc, "-std=c99", f"-I{work}", str(probe), "-o", str(work / "sizeof")], check=True)
    ram = int(subprocess.run([str(work / "sizeof")], check=True, capture_output=True, text=True).stdout)
    library = compile_library(ex, gcc)
    agreement = decision_agreement(model, env_id, {}, library)
    obs_t = "float" if numeric == "float32" else "int32_t"
    (work / "timer.c").write_text(TIMER.replace("UNAME", "CTL").replace("NAME", "ctl").replace("OBS_T", obs_t))
    lib = work / "libbench.so"
    subprocess.run([gcc, "-std=c99", "-O2", "-shared", "-fPIC", f"-I{work}", str(work / "timer.c"), str(ex.source),
                    "-lm", "-o", str(lib)], check=True)
    bench = ctypes.CDLL(str(lib)).ctl_bench
    bench.restype = ctypes.c_double
    flat = library.observation(states)
    sink = (ctypes.c_float if numeric == "float32" else ctypes.c_int32)(0)
    pointer = ctypes.POINTER(ctypes.c_float if numeric == "float32" else ctypes.c_int32)
    c_ns = bench(flat.ctypes.data_as(pointer), len(flat), 20, repeats, ctypes.byref(sink))
    print(f"{label}, {numeric} build: {ex.n_actions} decisions, {ex.obs_dim} observation entries")
    for opt, (text, data, bss) in sizes.items():
        print(f"  object at {opt}: text {text} B, data {data} B, bss {bss} B")
    print(f"  state struct: {ram} B of RAM")
    for part, ops in ex.operations.items():
        print(f"  {part}: " + ", ".join(f"{n} {kind}" for kind, n in ops.items()))
    print(f"  decisions: {agreement.same} of {agreement.states} as Python ({100 * agreement.rate:.3f} %), "
          f"largest disagreeing gap {agreement.worst_gap_over_bound:.3g} of the bound")
    if "Pendulum" in env_id:
        loop = closed_loop(model, env_id, {}, library)
        change = 100 * (loop.c_mean_abs_action / loop.python_mean_abs_action - 1)
        print(f"  closed loop, {len(loop.c_success)} episodes × 15000 steps: C balances {int(loop.c_success.sum())}, "
              f"Python {int(loop.python_success.sum())}; mean |F| {loop.c_mean_abs_action:.4f} N against "
              f"{loop.python_mean_abs_action:.4f} N ({change:+.2f} %)")
    print(f"  step: C {c_ns:.0f} ns, Python {py_ns:.0f} ns (one row), ratio {py_ns / c_ns:.0f}×")


if __name__ == "__main__":
    main()
