"""Fit time of LSPI and FQI on the thesis's sample-set sizes.

Run: ``python benchmarks/bench_learners.py [--repeats 5]``. LSPI is forced to run all 20
iterations (ε → 0) so sizes compare; FQI runs 20 (pendulum) / 50 (bicycle) iterations as in the
thesis. Times are medians; "prepare" (basis evaluation and sorting) is reported separately from
the iterations. Samples come from random-policy collection on the registered ids.
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym

import sb3_adelta  # noqa: F401  (registers the ids)
from sb3_adelta.learners.fqi import fqi_linear
from sb3_adelta.learners.lspi import lspi
from sb3_adelta.linear.basis import basis_for_env
from sb3_adelta.linear.features import prepare
from sb3_adelta.linear.transitions import collect_random


def median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    cases = [
        ("AdaptiveDeltaPendulum-v0", {}, {}, 10_000, 20),
        ("AdaptiveDeltaPendulum-v0", {}, {}, 30_000, 20),
        ("AdaptiveDeltaPendulum-v0", {}, {}, 100_000, 20),
        ("AdaptiveDeltaBicycle-v0", {"max_episode_steps": 15}, {"start": "random"}, 225_000, 50),
    ]
    print(f"median of {args.repeats} repeats")
    print(f"{'env':26s} {'samples':>8s} {'features':>8s} {'prepare':>9s} {'LSPI x20':>9s} {'FQI':>12s}")
    for env_id, make_kwargs, options, n, fqi_iterations in cases:
        env = gym.make_vec(env_id, num_envs=256, **make_kwargs)
        transitions = collect_random(env, n_transitions=n, options=options, seed=0)
        basis = basis_for_env(gym.make(env_id))
        n_actions = int(env.single_action_space.n)
        prepared = prepare(transitions, basis, n_actions)
        t_prepare = median_time(lambda: prepare(transitions, basis, n_actions), args.repeats)  # noqa: B023
        t_lspi = median_time(lambda: lspi(prepared, 0.95, epsilon=1e-300, max_iterations=20), args.repeats)  # noqa: B023
        t_fqi = median_time(lambda: fqi_linear(prepared, 0.95, fqi_iterations), args.repeats)  # noqa: B023
        features = basis.n_features * n_actions
        print(f"{env_id:26s} {n:8d} {features:8d} {t_prepare:8.3f}s {t_lspi:8.3f}s {t_fqi:8.3f}s x{fqi_iterations}")


if __name__ == "__main__":
    main()
