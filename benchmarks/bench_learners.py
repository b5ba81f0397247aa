"""Fit time of LSPI and FQI on the thesis's sample-set sizes.

Run: ``python benchmarks/bench_learners.py [--repeats 5]``. LSPI is forced to run all 20
iterations (ε = 0: a settled policy repeats its weights exactly, a change of 0 is not < 0) so sizes
compare, and is timed against a reference LSTDQ that rebuilds Φᵀ Φ' from fresh gathers and solves
every iteration, round-robin in the same run ("ratio" = reference / current; the weights are checked
equal). FQI runs 20 (pendulum) / 50 (bicycle) iterations as in the thesis. Times are medians;
"prepare" (basis evaluation and sorting) is reported separately from the iterations. Samples come
from random-policy collection on the registered ids.
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np

import sb3_adelta  # noqa: F401  (registers the ids)
from sb3_adelta.learners.fqi import fqi_linear
from sb3_adelta.learners.lspi import LSTDQ, lspi
from sb3_adelta.linear.basis import basis_for_env
from sb3_adelta.linear.features import prepare
from sb3_adelta.linear.transitions import collect_random

TARGET_SAMPLES, TARGET_SECONDS = 30_000, 0.100  # LSPI's 20 iterations on the pendulum's 30k samples


def median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def median_times(fns, repeats: int) -> list[float]:
    """Medians of round-robin repeats, so load on the machine hits every function alike."""
    times: list[list[float]] = [[] for _ in fns]
    for _ in range(repeats):
        for fn, out in zip(fns, times, strict=True):
            start = time.perf_counter()
            fn()
            out.append(time.perf_counter() - start)
    return [statistics.median(t) for t in times]


class ReferenceLSTDQ(LSTDQ):
    """LSTDQ that rebuilds every block of Φᵀ Φ' with fresh boolean gathers and solves for each policy."""

    def evaluate(self, next_actions):
        p, k, n_act = self.p, self.p.k, self.p.n_actions
        C = np.zeros((k * n_act, k * n_act))
        for a in range(n_act):
            lo, hi = p.bounds[a], p.bounds[a + 1]
            rows = slice(a * k, (a + 1) * k)
            if next_actions is None:
                C[rows] = np.tile(self.H[a] / n_act, (1, n_act))
                continue
            rest = self.H[a].copy()
            F, F_next, chosen = p.F[lo:hi], p.F_next[lo:hi], next_actions[lo:hi]
            for a_next in range(n_act - 1):
                pick = chosen == a_next
                block = F[pick].T @ F_next[pick]
                C[rows, a_next * k : (a_next + 1) * k] = block
                rest -= block
            C[rows, (n_act - 1) * k :] = rest
        A = self.G - self.gamma * C
        return np.linalg.solve(A, self.b) if np.linalg.cond(A) < 1e12 else np.linalg.lstsq(A, self.b, rcond=None)[0]


def reference_lspi(prepared, gamma: float, n_iterations: int) -> np.ndarray:
    """:func:`lspi`'s loop from the uniform policy with :class:`ReferenceLSTDQ`, no stopping rule."""
    solver, policy = ReferenceLSTDQ(prepared, gamma), None
    for _ in range(n_iterations):
        w = solver.evaluate(policy)
        policy = np.argmax(prepared.F_next @ w.reshape(prepared.n_actions, -1).T, axis=1)
    return w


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
    target_line = ""
    print(f"median of {args.repeats} repeats")
    print(f"{'env':26s} {'samples':>8s} {'features':>8s} {'prepare':>9s} {'LSPI x20':>9s} {'ref x20':>9s} "
          f"{'ratio':>6s} {'settled':>7s} {'FQI':>12s}")
    for env_id, make_kwargs, options, n, fqi_iterations in cases:
        env = gym.make_vec(env_id, num_envs=256, **make_kwargs)
        transitions = collect_random(env, n_transitions=n, options=options, seed=0)
        basis = basis_for_env(gym.make(env_id))
        n_actions = int(env.single_action_space.n)
        prepared = prepare(transitions, basis, n_actions)
        t_prepare = median_time(lambda: prepare(transitions, basis, n_actions), args.repeats)  # noqa: B023
        w, log, _ = lspi(prepared, 0.95, epsilon=0.0, max_iterations=20)
        assert len(log) == 20 and np.array_equal(w, reference_lspi(prepared, 0.95, 20))
        # the iteration after which the policy stayed the same (what the reuse saves), or "-"
        settled = next((str(e.iteration) for e in log if e.policy_changes == 0), "-")
        t_lspi, t_ref = median_times(
            [lambda: lspi(prepared, 0.95, epsilon=0.0, max_iterations=20),  # noqa: B023
             lambda: reference_lspi(prepared, 0.95, 20)],  # noqa: B023
            args.repeats,
        )
        t_fqi = median_time(lambda: fqi_linear(prepared, 0.95, fqi_iterations), args.repeats)  # noqa: B023
        features = basis.n_features * n_actions
        print(f"{env_id:26s} {n:8d} {features:8d} {t_prepare:8.3f}s {t_lspi:8.3f}s {t_ref:8.3f}s "
              f"{t_ref / t_lspi:5.1f}x {settled:>7s} {t_fqi:8.3f}s x{fqi_iterations}")
        if n == TARGET_SAMPLES and env_id.startswith("AdaptiveDeltaPendulum"):
            target_line = (f"target <= {TARGET_SECONDS * 1e3:.0f} ms for LSPI x20 on {n} samples x {features} "
                           f"features: {t_lspi * 1e3:.0f} ms, {'met' if t_lspi <= TARGET_SECONDS else 'not met'}")
    print(target_line)


if __name__ == "__main__":
    main()
