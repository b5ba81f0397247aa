"""Gradient-step cost of Q-learning/ER: SB3 DQN with LinearDQNPolicy against the batched engine.

Run: ``python benchmarks/bench_qlearning.py [--repeats 3] [--policies 100] [--episodes 1000]``.

Samples are random-policy pendulum episodes (``collect_random`` on 64 vector-entry-point envs),
one independent set per policy. SB3: ``DQN.train`` on a replay buffer filled with one set, as the
sweeps run it. Engine: :func:`sb3_adelta.learners.qlearning.linear_q_learning` on 1 and on P sets; its
setup (the features of every sample, once) is timed apart from the gradient steps. Both run on
``--threads`` BLAS/torch threads (default 1, as the sweep's workers do). Times are medians of the
repeats; the ratios compare seconds per policy-gradient-step.
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym

import sb3_adelta  # noqa: F401  (registers the ids)
from sb3_adelta.experiments.units import QER_DEFAULTS
from sb3_adelta.learners.qlearning import linear_q_learning
from sb3_adelta.linear.basis import basis_for_env
from sb3_adelta.linear.transitions import collect_random

ENV_ID = "AdaptiveDeltaPendulum-v0"
HP = {k: QER_DEFAULTS[k] for k in ("gamma", "learning_rate", "batch_size", "target_update_interval")}


def sb3_step_seconds(samples, steps: int, repeats: int) -> float:
    from stable_baselines3 import DQN
    from stable_baselines3.common.logger import configure

    from sb3_adelta.learners.dqn_linear import LinearDQNPolicy

    n = len(samples)
    model = DQN(LinearDQNPolicy, gym.make(ENV_ID), learning_rate=HP["learning_rate"], buffer_size=n,
                batch_size=HP["batch_size"], gamma=HP["gamma"], learning_starts=0, device="cpu", seed=0)
    buffer = model.replay_buffer
    buffer.observations[:n, 0], buffer.next_observations[:n, 0] = samples.obs, samples.next_obs
    buffer.actions[:n, 0, 0], buffer.rewards[:n, 0], buffer.dones[:n, 0] = (
        samples.actions, samples.rewards, samples.terminated)
    buffer.pos, buffer.full = 0, True
    model.set_logger(configure(None, [""]))
    model.train(gradient_steps=10, batch_size=HP["batch_size"])  # warm-up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        model.train(gradient_steps=steps, batch_size=HP["batch_size"])
        times.append((time.perf_counter() - start) / steps)
    return statistics.median(times)


def engine_seconds(sets, basis, steps: int, repeats: int) -> tuple[float, float]:
    """(setup seconds, seconds per gradient step of all the sets together)."""
    run = lambda n_updates: linear_q_learning(  # noqa: E731
        sets, basis, 2, n_updates=n_updates, seeds=range(len(sets)), **HP)
    setups, per_step = [], []
    for _ in range(repeats):  # 1 step ≈ the setup; the difference is the gradient steps
        start = time.perf_counter()
        run(1)
        setups.append(time.perf_counter() - start)
        start = time.perf_counter()
        run(1 + steps)
        per_step.append((time.perf_counter() - start - setups[-1]) / steps)
    return statistics.median(setups), statistics.median(per_step)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--policies", type=int, default=100, help="P, sample sets trained together")
    parser.add_argument("--episodes", type=int, default=1000, help="random episodes per sample set")
    parser.add_argument("--sb3-steps", type=int, default=500)
    parser.add_argument("--engine-steps", type=int, default=2000)
    parser.add_argument("--threads", type=int, default=1, help="BLAS and torch threads")
    args = parser.parse_args()

    import torch as th

    th.set_num_threads(args.threads)
    try:  # numpy's BLAS (the engine's small matrix products)
        from threadpoolctl import threadpool_limits

        threadpool_limits(args.threads)
    except ImportError:
        pass
    collect = gym.make_vec(ENV_ID, num_envs=64, vectorization_mode="vector_entry_point")
    sets = [collect_random(collect, n_episodes=args.episodes, seed=i) for i in range(args.policies)]
    collect.close()
    basis = basis_for_env(gym.make(ENV_ID))
    n_mean = statistics.mean(len(s) for s in sets)
    print(f"{ENV_ID}: {args.policies} sample sets of {args.episodes} random episodes ({n_mean:.0f} samples "
          f"each), {basis.n_features} features x 2 actions, batch {HP['batch_size']}, {args.threads} thread(s), "
          f"medians of {args.repeats}")

    sb3 = sb3_step_seconds(sets[0], args.sb3_steps, args.repeats)
    setup_1, step_1 = engine_seconds(sets[:1], basis, args.engine_steps, args.repeats)
    setup_p, step_p = engine_seconds(sets, basis, args.engine_steps, args.repeats)
    per_policy_p = step_p / args.policies
    print(f"{'':34s} {'s/step':>10s} {'s/policy-step':>14s} {'vs SB3':>8s} {'setup':>8s}")
    print(f"{'SB3 DQN + LinearDQNPolicy':34s} {sb3:10.2e} {sb3:14.2e} {1:7.0f}x")
    print(f"{'engine, P = 1':34s} {step_1:10.2e} {step_1:14.2e} {sb3 / step_1:7.0f}x {setup_1:7.2f}s")
    print(f"{f'engine, P = {args.policies}':34s} {step_p:10.2e} {per_policy_p:14.2e} {sb3 / per_policy_p:7.0f}x "
          f"{setup_p:7.2f}s")
    steps = 10 * 100 * 10_000  # the thesis's protocol: 10 sizes x 100 sample sets x 10000 gradient steps
    print(f"protocol's {steps:.0e} policy-gradient-steps: SB3 {steps * sb3 / 3600:.1f} h, "
          f"engine (P = {args.policies}, this sample-set size) {steps * per_policy_p / 60:.1f} min")


if __name__ == "__main__":
    main()
