"""Step cost of the controller's Δ rules relative to thesis Fig. 4.4, measured in one run.

Run: ``python benchmarks/bench_controller.py [--rows 1024] [--repeats 7]``. Each rule (and deciding one
variable at a time, picking one of three magnitudes, a skewed grid) steps the same random decision
stream (rows × 2 action variables, the bicycle's shape) for 2000 steps; the table gives the median time
per step over round-robin repeats and its ratio to Fig. 4.4 (K = 2, the integer path).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from sb3_adelta import AdaptiveDelta

RULES = {
    "Fig. 4.4 (K = 2, integer path)": {},
    "Fig. 4.4, float path": {"integer_path": False},
    "K_up = 4, K_down = 2 (integer path)": {"K_up": 4.0, "K_down": 2.0},
    "K_up = 1.5, K_down = 3 (float path)": {"K_up": 1.5, "K_down": 3.0},
    "CVSD run_length = 3 (integer path)": {"run_length": 3},
    "constant Δ": {"mode": "constant", "initial_delta": 4.0},
    "one variable at a time": {},  # Fig. 4.4 on the variable each row picks (the ``active`` mask)
    "magnitudes (1, 4, 16) (integer path)": {"magnitudes": (1, 4, 16)},
    "skewed grid, mu-law 255 (integer path)": {"skew": ("mu-law", 255.0)},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=1024)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--steps", type=int, default=2000)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    e = np.where(rng.random((args.steps, args.rows, 2)) < 0.5, -1, 1).astype(np.int64)
    active = rng.integers(0, 2, size=(args.steps, args.rows))[..., None] == np.arange(2)
    magnitude = rng.integers(0, 3, size=(args.steps, args.rows, 2))
    times: dict[str, list[float]] = {name: [] for name in RULES}
    for _ in range(args.repeats):
        for name, kwargs in RULES.items():  # round robin: every rule meets the same machine load
            ctrl = AdaptiveDelta([-2.0, -0.02], [2.0, 0.02], **kwargs)
            ctrl.reset(args.rows)
            masks = active if name == "one variable at a time" else [None] * args.steps
            picks = magnitude if "magnitudes" in kwargs else [None] * args.steps
            start = time.perf_counter()
            for t in range(args.steps):
                ctrl.step(e[t], validate=False, active=masks[t], magnitude=picks[t])
            times[name].append((time.perf_counter() - start) / args.steps)
    base = float(np.median(times["Fig. 4.4 (K = 2, integer path)"]))
    print(f"controller step, {args.rows} rows × 2 variables (medians of {args.repeats}):")
    for name, ts in times.items():
        median = float(np.median(ts))
        print(f"  {name:38s} {median * 1e6:8.1f} µs/step   {median / base:5.2f}× Fig. 4.4")


if __name__ == "__main__":
    main()
