"""Env throughput: native vector pendulum and bicycle vs SyncVectorEnv, CartPole reference, front-end overhead;
the pendulum array at n pendulums; and the single env's step time through ``gym.make`` against gymnasium's
Pendulum-v1.

Run: ``python benchmarks/bench_envs.py [--num-envs 256 1024 4096] [--steps N] [--repeats 5] [--single-steps 5000]
[--array-sizes 1 17]``.
Prints env-steps/s (median over repeats) per size, single-env µs per step, ratios measured in this one run and
whether the targets are met (the native pendulum >= 8 M env-steps/s at 1024 envs, the adaptive-delta front end
<= 15 % of the time per step). The pendulum array's lines give env-steps/s and pendulum-steps/s (env-steps × n)
against the native pendulum's, at the first of ``--num-envs``.
Actions are drawn in advance so the timing is the env's own.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np
from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv
from tqdm.auto import tqdm

import sb3_adelta  # noqa: F401  (registers the ids)


def time_block(env: gym.vector.VectorEnv, actions: np.ndarray) -> float:
    """Env-steps/s of one pass of ``env`` through ``actions`` (shape (steps, num_envs, ...))."""
    start = time.perf_counter()
    for a in actions:
        env.step(a)
    return actions.shape[0] * env.num_envs / (time.perf_counter() - start)


def interleaved_overhead(base: gym.vector.VectorEnv, base_actions: np.ndarray, env: gym.vector.VectorEnv,
                         actions: np.ndarray, blocks: int = 150, block: int = 20) -> float:
    """The time per step of ``env`` over that of ``base``, minus 1, from the CPU time of alternating blocks of
    ``block`` steps: the 25th percentile of each env's blocks, the ones other work disturbed least, so both
    envs are timed under the same conditions (a shared machine moves medians of long runs by tens of %)."""
    times: tuple[list[float], list[float]] = ([], [])
    span = len(actions) - block
    for b in range(blocks):
        start = (b * block) % span if span > 0 else 0
        for timed, (e, acts) in zip(times, ((base, base_actions), (env, actions)), strict=True):
            t0 = time.process_time()
            for a in acts[start:start + block]:
                e.step(a)
            timed.append(time.process_time() - t0)
    base_time, env_time = (float(np.percentile(t, 25)) for t in times)
    return env_time / base_time - 1


def time_single(env: gym.Env, actions: np.ndarray) -> float:
    """µs per step of one pass of a single env through ``actions``; an ended episode is reset (timed
    too: rare, as a training loop does)."""
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return (time.perf_counter() - start) / len(actions) * 1e6


def bench_single(steps: int, repeats: int, progress: bool) -> None:
    """Single-env steps through gym.make (its wrappers included) and their ratio to Pendulum-v1's."""
    rng = np.random.default_rng(1)
    cases = {
        "Pendulum-v1 (gymnasium, reference)": rng.uniform(-2, 2, size=(steps, 1)).astype(np.float32),
        "ContinuousPendulum-v0": rng.uniform(-1, 1, size=(steps, 1)).astype(np.float32),
        "AdaptiveDeltaPendulum-v0": rng.integers(0, 2, size=steps),
        "ContinuousBicycle-v0": rng.uniform(-1, 1, size=(steps, 2)).astype(np.float32),
        "AdaptiveDeltaBicycle-v0": rng.integers(0, 4, size=steps),
    }
    envs = {name: gym.make(name.split()[0]) for name in cases}
    for name, env in envs.items():
        env.reset(seed=0)
        env.step(cases[name][0])  # warm-up (and the env checker's first-step checks)
    samples: dict[str, list[float]] = {name: [] for name in cases}
    with tqdm(total=repeats * len(envs), desc="single env", unit="case", disable=not progress,
              file=sys.stderr) as bar:
        for _ in range(repeats):
            for name, env in envs.items():
                samples[name].append(time_single(env, cases[name]))
                bar.update()
    times = {name: statistics.median(v) for name, v in samples.items()}
    base = times["Pendulum-v1 (gymnasium, reference)"]
    print(f"single env through gym.make, {steps} steps, median of {repeats} round-robin repeats")
    for name, t in times.items():
        print(f"  {name:42s} {t:8.1f} µs/step {t / base:6.2f}x Pendulum-v1")


NATIVE_TARGET = 8e6  # env-steps/s of the native vector pendulum at TARGET_SIZE envs
TARGET_SIZE = 1024
OVERHEAD_TARGET = 0.15  # the adaptive-delta front end's time per step over the same physics


def bench_vector(n: int, steps: int, sync_steps: int, repeats: int, progress: bool) -> None:
    """The native vector envs at ``n`` envs: env-steps/s, ratios and whether the targets are met."""
    rng = np.random.default_rng(0)
    boxes = rng.uniform(-1, 1, size=(steps, n, 1)).astype(np.float32)
    newtons = 50.0 * boxes
    decisions = rng.integers(0, 2, size=(steps, n))
    boxes2 = rng.uniform(-1, 1, size=(steps, n, 2)).astype(np.float32)
    physical2 = (boxes2 * np.array([2.0, 0.02], dtype=np.float32)).astype(np.float32)
    decisions4 = rng.integers(0, 4, size=(steps, n))

    cases: dict[str, tuple[Callable[[], gym.vector.VectorEnv], np.ndarray]] = {
        "native vector ContinuousPendulum": (lambda: gym.make_vec("ContinuousPendulum-v0", num_envs=n), boxes),
        "SyncVectorEnv ContinuousPendulum": (
            lambda: gym.make_vec("ContinuousPendulum-v0", num_envs=n, vectorization_mode="sync"),
            boxes[:sync_steps],
        ),
        "native vector pendulum (newtons)": (
            lambda: sb3_adelta.envs.PendulumVectorEnv(n, action_units="physical"), newtons
        ),
        "native vector AdaptiveDeltaPendulum": (
            lambda: gym.make_vec("AdaptiveDeltaPendulum-v0", num_envs=n), decisions
        ),
        "gymnasium CartPoleVectorEnv (reference)": (lambda: CartPoleVectorEnv(n), decisions),
        "native vector ContinuousBicycle": (lambda: gym.make_vec("ContinuousBicycle-v0", num_envs=n), boxes2),
        "SyncVectorEnv ContinuousBicycle": (
            lambda: gym.make_vec("ContinuousBicycle-v0", num_envs=n, vectorization_mode="sync"),
            boxes2[:sync_steps],
        ),
        "native vector bicycle (physical units)": (
            lambda: sb3_adelta.envs.BicycleVectorEnv(n, action_units="physical"), physical2
        ),
        "native vector AdaptiveDeltaBicycle": (
            lambda: gym.make_vec("AdaptiveDeltaBicycle-v0", num_envs=n), decisions4
        ),
    }
    envs = {name: make() for name, (make, _) in cases.items()}
    for name, env in envs.items():
        env.reset(seed=0)
        env.step(cases[name][1][0])  # warm-up
    # Round-robin repeats: every case sees the same machine conditions; medians per case.
    samples: dict[str, list[float]] = {name: [] for name in cases}
    with tqdm(total=repeats * len(envs), desc=f"timing {n} envs", unit="case", disable=not progress,
              file=sys.stderr) as bar:  # on stderr: the numbers on stdout stay clean
        for _ in range(repeats):
            for name, env in envs.items():
                samples[name].append(time_block(env, cases[name][1]))
                bar.update()
    rates = {name: statistics.median(v) for name, v in samples.items()}
    print(f"num_envs={n}, {steps} steps, median of {repeats} round-robin repeats")
    for name, rate in rates.items():
        print(f"  {name:42s} {rate / 1e6:8.3f} M env-steps/s")
    native, sync = rates["native vector ContinuousPendulum"], rates["SyncVectorEnv ContinuousPendulum"]
    base, adelta = rates["native vector pendulum (newtons)"], rates["native vector AdaptiveDeltaPendulum"]
    overhead = base / adelta - 1
    print(f"  native / SyncVectorEnv:            {native / sync:8.1f}x")
    print(f"  native / CartPoleVectorEnv:        {native / rates['gymnasium CartPoleVectorEnv (reference)']:8.2f}x")
    print(f"  adaptive-delta front-end overhead: {overhead:8.1%} (time per step vs the same physics)")
    bike, bike_sync = rates["native vector ContinuousBicycle"], rates["SyncVectorEnv ContinuousBicycle"]
    bike_base = rates["native vector bicycle (physical units)"]
    bike_adelta = rates["native vector AdaptiveDeltaBicycle"]
    print(f"  bicycle native / SyncVectorEnv:    {bike / bike_sync:8.1f}x")
    print(f"  bicycle front-end overhead:        {bike_base / bike_adelta - 1:8.1%}")
    slowest = min(native, base)  # both spellings of the native pendulum must reach the target
    if n == TARGET_SIZE:
        met = "met" if slowest >= NATIVE_TARGET else "not met"
        print(f"  target >= {NATIVE_TARGET / 1e6:g} M at {TARGET_SIZE} (native pendulum, both action units): "
              f"{slowest / 1e6:.3f} M, {met}")
    interleaved = interleaved_overhead(envs["native vector pendulum (newtons)"], newtons,
                                       envs["native vector AdaptiveDeltaPendulum"], decisions)
    print(f"  front-end overhead, interleaved:   {interleaved:8.1%} (CPU time, 25th percentile of 150 blocks "
          "of 20 steps each)")
    print(f"  target <= {OVERHEAD_TARGET:.0%} front-end overhead: median {overhead:.1%}, "
          f"{'met' if overhead <= OVERHEAD_TARGET else 'not met'}; interleaved {interleaved:.1%}, "
          f"{'met' if interleaved <= OVERHEAD_TARGET else 'not met'}")


def bench_array(num_envs: int, sizes: list[int], steps: int, repeats: int, progress: bool) -> None:
    """The native vector pendulum array at n pendulums per env: env-steps/s, pendulum-steps/s and their ratio to
    the native pendulum's (n = 1 is the pendulum itself, through the array's code)."""
    rng = np.random.default_rng(2)
    cases: dict[str, tuple[gym.vector.VectorEnv, np.ndarray, int]] = {
        "native vector pendulum (newtons)": (sb3_adelta.envs.PendulumVectorEnv(num_envs, action_units="physical"),
                                             rng.uniform(-50, 50, size=(steps, num_envs, 1)), 1),
    }
    for n in sizes:
        cases[f"pendulum array n={n} (newtons)"] = (
            sb3_adelta.envs.PendulumArrayVectorEnv(num_envs, n=n, action_units="physical"),
            rng.uniform(-50, 50, size=(steps, num_envs, n)), n)
        cases[f"AdaptiveDeltaPendulumArray n={n}"] = (
            gym.make_vec("AdaptiveDeltaPendulumArray-v0", num_envs=num_envs, n=n),
            rng.integers(0, 2, size=(steps, num_envs, n)), n)
    for env, actions, _ in cases.values():
        env.reset(seed=0)
        env.step(actions[0])  # warm-up
    samples: dict[str, list[float]] = {name: [] for name in cases}
    with tqdm(total=repeats * len(cases), desc=f"pendulum array, {num_envs} envs", unit="case", disable=not progress,
              file=sys.stderr) as bar:
        for _ in range(repeats):
            for name, (env, actions, _) in cases.items():
                samples[name].append(time_block(env, actions))
                bar.update()
    rates = {name: statistics.median(v) for name, v in samples.items()}
    base = rates["native vector pendulum (newtons)"]
    print(f"pendulum array, num_envs={num_envs}, {steps} steps, median of {repeats} round-robin repeats")
    for name, rate in rates.items():
        n = cases[name][2]
        print(f"  {name:42s} {rate / 1e6:8.3f} M env-steps/s {rate * n / 1e6:8.3f} M pendulum-steps/s "
              f"{rate * n / base:6.2f}x the pendulum's")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--num-envs", type=int, nargs="+", default=[256, 1024, 4096], help="one or more sizes")
    parser.add_argument("--steps", type=int, default=None,
                        help="vector steps per repeat (native envs); default 2 M env-steps / num_envs")
    parser.add_argument("--sync-steps", type=int, default=None,
                        help="vector steps per repeat (SyncVectorEnv); default 20480 env-steps / num_envs, at least 5")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--single-steps", type=int, default=5000, help="steps per repeat (single envs)")
    parser.add_argument("--no-single", action="store_true", help="skip the single envs")
    parser.add_argument("--no-vector", action="store_true", help="skip the pendulum and bicycle vector envs")
    parser.add_argument("--array-sizes", type=int, nargs="*", default=[1, 17],
                        help="pendulums per env of the pendulum array (none: skip it)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args()
    if not args.no_single:
        bench_single(args.single_steps, args.repeats, not args.no_progress)
    for n in [] if args.no_vector else args.num_envs:
        steps = args.steps if args.steps is not None else max(100, 2_000_000 // n)
        sync_steps = args.sync_steps if args.sync_steps is not None else max(5, 20480 // n)
        bench_vector(n, steps, min(sync_steps, steps), args.repeats, not args.no_progress)
    if args.array_sizes:
        n = args.num_envs[0]
        steps = args.steps if args.steps is not None else max(100, 2_000_000 // n)
        bench_array(n, args.array_sizes, max(20, steps // max(args.array_sizes)), args.repeats, not args.no_progress)


if __name__ == "__main__":
    main()
