"""What an exported controller costs on a device, and its step time here against the Python step.

Run: ``python benchmarks/bench_export.py [--repeats 7]`` (needs gcc and size). For the pendulum (RBF
basis, LSPI on 1000 episodes with the mirror) and the bicycle (polynomial basis, 15000 episodes), it
exports the float32 build and prints: the object's text/data/bss bytes at -O2 and -Os (``size``), the
state struct's RAM (``sizeof``), the arithmetic per step counted from the generated code, and the
median ns per step of the C step (over states of one episode, in a loop in C) against the Python
step of one env row (front-end observation, Q-values, argmax, controller step), in one run.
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
from sb3_adelta.export import export_c
from sb3_adelta.rollout import linear_weights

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
double NAME_bench(const float *obs, int32_t n, int32_t loops, int32_t repeats, volatile float *sink) {
    double best[64];
    int32_t r, l, i, j;
    NAME_state s;
    float a[UNAME_N_VARS];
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
        ex = export_c(model, env, work, "ctl")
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
        (work / "timer.c").write_text(TIMER.replace("UNAME", "CTL").replace("NAME", "ctl"))
        lib = work / "libctl.so"
        subprocess.run([gcc, "-std=c99", "-O2", "-shared", "-fPIC", f"-I{work}", str(work / "timer.c"),
                        str(ex.source), "-lm", "-o", str(lib)], check=True)
        states, py_times = _episode_states(env, model, args.steps)
        bench = ctypes.CDLL(str(lib)).ctl_bench
        bench.restype = ctypes.c_double
        sink = ctypes.c_float(0)
        flat = np.ascontiguousarray(states, dtype=np.float32)
        c_ns = bench(flat.ctypes.data_as(ctypes.POINTER(ctypes.c_float)), len(flat), 20, args.repeats,
                     ctypes.byref(sink))
        py_ns = float(np.median(py_times)) * 1e9
        print(f"{label}: {ex.n_actions} decisions, {ex.obs_dim} observation floats")
        for opt, (text, data, bss) in sizes.items():
            print(f"  object at {opt}: text {text} B, data {data} B, bss {bss} B")
        print(f"  state struct: {ram} B of RAM")
        for part, ops in ex.operations.items():
            print(f"  {part}: " + ", ".join(f"{n} {kind}" for kind, n in ops.items()))
        print(f"  step: C {c_ns:.0f} ns, Python {py_ns:.0f} ns (one row; median of {len(py_times)}), "
              f"ratio {py_ns / c_ns:.0f}×")


if __name__ == "__main__":
    main()
