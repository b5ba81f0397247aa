"""What AdaptiveDeltaWrapper adds to a single env's step, and what it costs SB3's DQN, measured in one run.

Run: ``python benchmarks/bench_overhead.py [--steps 20000] [--repeats 7] [--dqn-steps 3000]``.

1. ``Pendulum-v1`` alone, inside ``AdaptiveDeltaWrapper`` (the one-row path) and inside the wrapper
   stepping the batched numpy path step the same random decisions, round robin by episode; the table
   gives the median time per step, each wrapper's overhead and its ratio to the env's own step.
2. SB3 ``DQN("MlpPolicy")`` (one torch thread) trains for ``--dqn-steps`` steps on Pendulum-v1 with
   ``AdaptiveDeltaWrapper`` and with gymnasium's ``DiscretizeAction(bins=2)`` (both ``Discrete(2)``);
   the table gives steps per second (medians) and their ratio.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

from sb3_adelta import AdaptiveDeltaWrapper

TARGET_OVERHEAD = 0.30  # what the wrapper may add to a step, as a fraction of Pendulum-v1's own step
TARGET_DQN = 0.95  # DQN's training speed with the wrapper, as a fraction of DiscretizeAction's


class _BatchedPathWrapper(AdaptiveDeltaWrapper):
    """AdaptiveDeltaWrapper stepping its one row through the batched numpy path, for comparison."""

    def step(self, action):
        base_action = self.front_end.step(action)
        obs, reward, terminated, truncated, info = self.env.step(base_action[0])
        observation = self.front_end.observation(np.asarray(obs)[None])[0]
        return observation, reward, terminated, truncated, {
            **info, **{k: v[0] for k, v in self.front_end.info(base_action).items()}}


def _time_episode(env: gym.Env, actions: list) -> float:
    """Seconds per step over one episode's ``actions`` (the reset before it is not timed)."""
    env.reset()
    start, cpu = time.perf_counter(), time.process_time()
    for a in actions:
        env.step(a)
    return (time.perf_counter() - start) / len(actions), (time.process_time() - cpu) / len(actions)


def _dqn_rate(make_env, steps: int, seed: int) -> float:
    from stable_baselines3 import DQN

    model = DQN("MlpPolicy", make_env(), learning_starts=500, seed=seed, verbose=0, device="cpu")
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--dqn-steps", type=int, default=3000)
    parser.add_argument("--dqn-repeats", type=int, default=3)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    decisions = rng.integers(0, 2, size=args.steps)
    forces = [np.array([2.0 * d - 1.0], dtype=np.float32) for d in decisions]  # what the env is given
    ints = [int(d) for d in decisions]
    envs = {
        "Pendulum-v1": (gym.make("Pendulum-v1"), forces),
        "AdaptiveDeltaWrapper(Pendulum-v1)": (AdaptiveDeltaWrapper(gym.make("Pendulum-v1")), ints),
        "  the same, batched numpy path": (_BatchedPathWrapper(gym.make("Pendulum-v1")), ints),
    }
    for env, _ in envs.values():
        env.reset(seed=0)
    times: dict[str, list[float]] = {name: [] for name in envs}
    cpu_times: dict[str, list[float]] = {name: [] for name in envs}
    for _ in range(args.repeats):
        for start in range(0, args.steps, 200):  # round robin by episode (Pendulum-v1 truncates at 200 steps)
            for name, (env, actions) in envs.items():
                wall, cpu = _time_episode(env, actions[start:start + 200])
                times[name].append(wall)
                cpu_times[name].append(cpu)
    env_step, wrapper_step, batched_step = (float(np.median(t)) for t in times.values())
    print(f"one step, medians over episodes of 200 steps ({args.repeats} × {args.steps} steps each):")
    for name, value in zip(times, (env_step, wrapper_step, batched_step), strict=True):
        print(f"  {name:36s} {value * 1e6:7.2f} µs")
    overhead = wrapper_step - env_step
    print(f"  {'overhead of the wrapper':36s} {overhead * 1e6:7.2f} µs   {overhead / env_step:5.2f}× the env's step"
          f"   (target <= {TARGET_OVERHEAD:.2f}×: {'met' if overhead / env_step <= TARGET_OVERHEAD else 'not met'})")
    # the episodes other work disturbed least: CPU time at its 25th percentile (a shared machine moves medians)
    env_cpu, wrapper_cpu = (float(np.percentile(cpu_times[name], 25)) for name in list(envs)[:2])
    quiet = wrapper_cpu / env_cpu - 1
    print(f"  {'  the same in CPU time, 25th pct.':36s} {(wrapper_cpu - env_cpu) * 1e6:7.2f} µs   {quiet:5.2f}× the "
          f"env's step   (target <= {TARGET_OVERHEAD:.2f}×: {'met' if quiet <= TARGET_OVERHEAD else 'not met'})")
    batched = batched_step - env_step
    print(f"  {'  overhead of the batched path':36s} {batched * 1e6:7.2f} µs   "
          f"{batched / env_step:5.2f}× the env's step"
          f"   ({batched / overhead:4.1f}× the wrapper's)")

    if args.dqn_repeats < 1:
        return
    import torch

    torch.set_num_threads(1)
    makers = {
        "AdaptiveDeltaWrapper": lambda: AdaptiveDeltaWrapper(gym.make("Pendulum-v1")),
        "DiscretizeAction(bins=2)": lambda: gym.wrappers.DiscretizeAction(gym.make("Pendulum-v1"), bins=2),
    }
    rates: dict[str, list[float]] = {name: [] for name in makers}
    for r in range(args.dqn_repeats):
        for name, make_env in makers.items():
            rates[name].append(_dqn_rate(make_env, args.dqn_steps, seed=r))
    ours, theirs = (float(np.median(v)) for v in rates.values())
    print(f"DQN('MlpPolicy') training, one torch thread, medians of {args.dqn_repeats} × {args.dqn_steps} steps:")
    print(f"  {'AdaptiveDeltaWrapper':36s} {ours:7.0f} steps/s")
    print(f"  {'DiscretizeAction(bins=2)':36s} {theirs:7.0f} steps/s")
    print(f"  ratio AdaptiveDeltaWrapper / DiscretizeAction: {ours / theirs:5.3f}×"
          f"   (target >= {TARGET_DQN:.2f}×: {'met' if ours / theirs >= TARGET_DQN else 'not met'})")


if __name__ == "__main__":
    main()
