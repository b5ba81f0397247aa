"""Env throughput: native vector pendulum and bicycle vs SyncVectorEnv, CartPole reference, front-end overhead.

Run: ``python benchmarks/bench_envs.py [--num-envs 1024] [--steps 2000] [--repeats 5]``.
Prints env-steps/s (median over repeats) and ratios measured in this one run. Actions are drawn
in advance so the timing is the env's own.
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--num-envs", type=int, default=1024)
    parser.add_argument("--steps", type=int, default=2000, help="vector steps per repeat (native envs)")
    parser.add_argument("--sync-steps", type=int, default=20, help="vector steps per repeat (SyncVectorEnv)")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args()
    n, rng = args.num_envs, np.random.default_rng(0)
    boxes = rng.uniform(-1, 1, size=(args.steps, n, 1)).astype(np.float32)
    newtons = 50.0 * boxes
    decisions = rng.integers(0, 2, size=(args.steps, n))
    boxes2 = rng.uniform(-1, 1, size=(args.steps, n, 2)).astype(np.float32)
    physical2 = (boxes2 * np.array([2.0, 0.02], dtype=np.float32)).astype(np.float32)
    decisions4 = rng.integers(0, 4, size=(args.steps, n))

    cases: dict[str, tuple[Callable[[], gym.vector.VectorEnv], np.ndarray]] = {
        "native vector ContinuousPendulum": (lambda: gym.make_vec("ContinuousPendulum-v0", num_envs=n), boxes),
        "SyncVectorEnv ContinuousPendulum": (
            lambda: gym.make_vec("ContinuousPendulum-v0", num_envs=n, vectorization_mode="sync"),
            boxes[: args.sync_steps],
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
            boxes2[: args.sync_steps],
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
    with tqdm(total=args.repeats * len(envs), desc="timing", unit="case", disable=args.no_progress,
              file=sys.stderr) as bar:  # on stderr: the numbers on stdout stay clean
        for _ in range(args.repeats):
            for name, env in envs.items():
                samples[name].append(time_block(env, cases[name][1]))
                bar.update()
    rates = {name: statistics.median(v) for name, v in samples.items()}
    print(f"num_envs={n}, median of {args.repeats} round-robin repeats")
    for name, rate in rates.items():
        print(f"  {name:42s} {rate / 1e6:8.3f} M env-steps/s")
    native, sync = rates["native vector ContinuousPendulum"], rates["SyncVectorEnv ContinuousPendulum"]
    base, adelta = rates["native vector pendulum (newtons)"], rates["native vector AdaptiveDeltaPendulum"]
    print(f"  native / SyncVectorEnv:            {native / sync:8.1f}x")
    print(f"  native / CartPoleVectorEnv:        {native / rates['gymnasium CartPoleVectorEnv (reference)']:8.2f}x")
    print(f"  adaptive-delta front-end overhead: {base / adelta - 1:8.1%} (time per step vs the same physics)")
    bike, bike_sync = rates["native vector ContinuousBicycle"], rates["SyncVectorEnv ContinuousBicycle"]
    bike_base = rates["native vector bicycle (physical units)"]
    bike_adelta = rates["native vector AdaptiveDeltaBicycle"]
    print(f"  bicycle native / SyncVectorEnv:    {bike / bike_sync:8.1f}x")
    print(f"  bicycle front-end overhead:        {bike_base / bike_adelta - 1:8.1%}")


if __name__ == "__main__":
    main()
