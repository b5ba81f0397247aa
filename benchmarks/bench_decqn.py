"""Cost of one DecQN update against the number of action variables, on the pendulum array.

Run: ``python benchmarks/bench_decqn.py [--repeats 200]``. For each n, DecQN is built from its shipped
entry for ``AdaptiveDeltaPendulumArray-v0`` (a 64 × 64 torso, batch 64, a reward per pendulum, 3-step
returns), its buffer filled by 2000 steps of uniform decisions, and one gradient update (``train(1)``,
sampling included) is timed round-robin over the n's in the same run, so load on the machine hits
every n alike. Printed: the median update in ms, the parameters, and the ratio to n = 1. One torch
thread, as the sweeps run.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch as th

import sb3_adelta  # noqa: F401  (registers the ids)
from sb3_adelta import zoo

ENV_ID, NS, FILL = "AdaptiveDeltaPendulumArray-v0", (1, 2, 4, 8, 17), 2000


def model_for(n: int):
    """DecQN from the shipped entry at n pendulums, with a buffer of FILL uniform-decision steps."""
    hp = zoo.resolve("decqn", ENV_ID, params={"learning_starts": FILL}, env_kwargs={"n": n}, n_timesteps=FILL)
    model, n_timesteps, _ = zoo.make_model("decqn", ENV_ID, hp, 0)
    model.learn(n_timesteps)  # all warm-up: uniform decisions, no update yet
    return model


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()
    th.set_num_threads(1)
    models = [model_for(n) for n in NS]
    for m in models:  # warm the allocator and the optimiser's state
        m.train(gradient_steps=5, batch_size=m.batch_size)
    times: list[list[float]] = [[] for _ in NS]
    for _ in range(args.repeats):
        for m, out in zip(models, times, strict=True):
            start = time.perf_counter()
            m.train(gradient_steps=1, batch_size=m.batch_size)
            out.append(time.perf_counter() - start)
    base = statistics.median(times[0])
    print(f"DecQN update on {ENV_ID}, median of {args.repeats} round-robin repeats")
    print(f"{'n':>3} {'update (ms)':>12} {'parameters':>11} {'ratio to n = 1':>15}")
    for n, m, t in zip(NS, models, times, strict=True):
        params = sum(p.numel() for p in m.q_net.parameters())
        print(f"{n:>3} {1000 * statistics.median(t):>12.3f} {params:>11} {statistics.median(t) / base:>15.2f}")


if __name__ == "__main__":
    main()
