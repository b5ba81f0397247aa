"""Evaluation throughput of the batched evaluator, and the full pendulum LSPI protocol's wall time.

Run: ``python benchmarks/bench_sweep.py [--env bicycle] [--repeats 5] [--protocol]``.

1. Env-steps/s *including the policy* (features, Q, greedy decision, controller, physics) of
   :func:`sb3_adelta.evaluation.rollout.evaluate_linear_policies` on P policies × E episodes, against SB3's
   ``evaluate_policy`` run one policy at a time on the single env, measured in the same run on
   the same learned LSPI policy (which balances, so every episode lasts the horizon): the
   pendulum's (1000 episodes, the shipped YAML) or the bicycle's (6000 random 15-step episodes
   and their mirror image, γ = 0.8; 29 polynomial terms). Medians of round-robin repeats.
2. ``--protocol``: the thesis's full pendulum LSPI protocol (``sb3-adelta reproduce
   pendulum-lspi-50``: 10 sizes × 100 sample sets × 100 test episodes of ≤ 15000 steps) on every
   core, into a temporary folder, and its wall time (aim: ≤ 15 min on 2 cores).
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

import gymnasium as gym
import numpy as np

import sb3_adelta  # noqa: F401  (registers the ids)
from sb3_adelta import LSPI
from sb3_adelta.evaluation.rollout import evaluate_linear_policies


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--env", choices=("pendulum", "bicycle"), default="pendulum")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--policies", type=int, default=100)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--horizon", type=int, default=500)
    parser.add_argument("--sb3-episodes", type=int, default=2)
    parser.add_argument("--protocol", action="store_true", help="also time the full pendulum LSPI protocol")
    args = parser.parse_args()

    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor

    if args.env == "pendulum":
        env_id = "AdaptiveDeltaPendulum-v0"
        model = LSPI(env=env_id, seed=0).learn(0, n_episodes=1000)
    else:
        env_id = "AdaptiveDeltaBicycle-v0"
        model = LSPI(env=env_id, seed=0, gamma=0.8, symmetry="mirror").learn(0, n_episodes=6000)
    w = np.repeat(model.policy.weights[None], args.policies, axis=0)
    basis = model.policy.basis
    single = Monitor(gym.make(env_id, max_episode_steps=args.horizon))

    batched_rates, sb3_rates = [], []
    for _ in range(args.repeats):  # round robin: both see the same machine load
        start = time.perf_counter()
        r = evaluate_linear_policies(env_id, w, basis, args.episodes, seed=0, horizon=args.horizon)
        batched_rates.append(r.balancing_steps.sum() / (time.perf_counter() - start))
        start = time.perf_counter()
        _, lengths = evaluate_policy(model, single, n_eval_episodes=args.sb3_episodes, return_episode_rewards=True)
        sb3_rates.append(sum(lengths) / (time.perf_counter() - start))
    batched, sb3 = statistics.median(batched_rates), statistics.median(sb3_rates)
    print(f"{env_id}: evaluation of {args.policies} policies x {args.episodes} episodes x {args.horizon} steps "
          f"(medians of {args.repeats}):")
    print(f"  batched evaluate_linear_policies   {batched / 1e6:8.3f} M env-steps/s (policy included)")
    print(f"  SB3 evaluate_policy, one at a time {sb3 / 1e6:8.3f} M env-steps/s")
    print(f"  ratio                              {batched / sb3:8.0f}x")

    if args.protocol:
        from sb3_adelta.experiments.reproduce import run_reproduction

        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            report = run_reproduction("pendulum-lspi-50", quick=False, out=out, progress=False)
            wall = time.perf_counter() - start
            print(f"full pendulum LSPI protocol on {os.cpu_count()} cores: {wall / 60:.1f} min "
                  f"(aim: <= 15 min on 2 cores)")
            print(report.read_text())


if __name__ == "__main__":
    main()
