"""The thesis's Appendix A figures for a run, and side-by-side comparisons of runs (PNG files).

For one pendulum episode of a saved model: the angle over time (Fig. A.1), angular velocity and
acceleration over time (A.2), and the histograms of the applied force, with the mean |F| in the
title, and of Δ (A.3).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray


@dataclass
class Trace:
    """One recorded episode: per-step angle, velocity, applied force and Δ (NaN when not reported)."""

    label: str
    dt: float
    theta: NDArray[np.float64]
    theta_dot: NDArray[np.float64]
    force: NDArray[np.float64]
    delta: NDArray[np.float64]

    @property
    def theta_ddot(self) -> NDArray[np.float64]:
        """Angular acceleration from the recorded velocities (finite differences)."""
        return np.diff(self.theta_dot, prepend=self.theta_dot[:1]) / self.dt


def record(model: Any, env_id: str, env_kwargs: dict[str, Any] | None = None, horizon: int = 3000,
           seed: int = 0, label: str = "") -> Trace:
    """Run one episode of ``model`` on a pendulum id and record what the figures show."""
    env = gym.make(env_id, **(env_kwargs or {}))
    obs, info = env.reset(seed=seed)
    rows: list[tuple[float, float, float, float]] = []
    for _ in range(horizon):
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        theta, theta_dot = env.unwrapped.state
        force = float(np.ravel(info.get("action", [np.nan]))[0])
        delta = float(np.ravel(info.get("delta", [np.nan]))[0])
        rows.append((theta, theta_dot, force, delta))
        if terminated or truncated:
            break
    data = np.array(rows, dtype=np.float64)
    return Trace(label or env_id, env.unwrapped.dt, data[:, 0], data[:, 1], data[:, 2], data[:, 3])


def plot_run(trace: Trace, out_dir: str | Path) -> list[Path]:
    """Write the three Appendix A figures of one run; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    steps = np.arange(1, len(trace.theta) + 1)
    paths = []

    fig, ax = plt.subplots(figsize=(8, 3))
    ax.plot(steps, trace.theta, lw=0.8)
    ax.set(xlabel="step (0.02 s)" if trace.dt == 0.02 else f"step ({trace.dt} s)", ylabel="angle θ (rad)",
           title=f"{trace.label}: angle over time")
    paths.append(_save(fig, out / "angle.png"))

    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    axes[0].plot(steps, trace.theta_dot, lw=0.8)
    axes[0].set(ylabel="θ̇ (rad/s)", title=f"{trace.label}: angular velocity and acceleration")
    axes[1].plot(steps, trace.theta_ddot, lw=0.8, color="tab:orange")
    axes[1].set(xlabel="step", ylabel="θ̈ (rad/s²)")
    paths.append(_save(fig, out / "velocity_acceleration.png"))

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5))
    axes[0].hist(trace.force, bins=51)
    axes[0].set(xlabel="applied force (N)", ylabel="steps",
                title=f"mean force magnitude: {np.nanmean(np.abs(trace.force)):.4f}")
    if np.all(np.isfinite(trace.delta)):
        values, counts = np.unique(trace.delta, return_counts=True)
        axes[1].bar([str(int(v)) for v in values], counts)
        axes[1].set(xlabel="Δ (levels)", ylabel="steps", title="use of deltas")
    else:
        axes[1].set_axis_off()
    paths.append(_save(fig, out / "force_delta_histograms.png"))
    return paths


def plot_comparison(traces: list[Trace], path: str | Path) -> Path:
    """Angle traces and force histograms of several runs side by side, one column per run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(traces), figsize=(4.5 * len(traces), 6), squeeze=False)
    for col, trace in enumerate(traces):
        axes[0, col].plot(trace.theta, lw=0.8)
        axes[0, col].set(title=trace.label, xlabel="step", ylabel="θ (rad)" if col == 0 else None)
        axes[1, col].hist(trace.force, bins=51)
        axes[1, col].set(xlabel="force (N)", title=f"mean |F| {np.nanmean(np.abs(trace.force)):.3f}")
    return _save(fig, Path(path))


def plot_sweep(agg: dict[int, dict[str, float]], metric: str, path: str | Path, title: str,
               ylabel: str) -> Path:
    """A thesis-style curve: the metric's mean over sample sets per training-set size, 95 % CI band."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sizes = np.array(sorted(agg))
    mean = np.array([agg[s].get(metric, np.nan) for s in sizes], dtype=np.float64)
    ci = np.array([agg[s].get(f"{metric}_ci", np.nan) for s in sizes], dtype=np.float64)
    fig, ax = plt.subplots(figsize=(6.5, 4))
    ax.plot(sizes, mean, marker="o", lw=1.2)
    ax.fill_between(sizes, mean - np.nan_to_num(ci), mean + np.nan_to_num(ci), alpha=0.25, label="95 % CI")
    ax.set(xlabel="training episodes", ylabel=ylabel, title=title)
    if metric in ("success", "crashed"):
        ax.set_ylim(-0.02, 1.02)
    ax.legend(loc="best")
    ax.grid(alpha=0.3)
    return _save(fig, Path(path))


def plot_success_distribution(counts: NDArray, edges: NDArray, path: str | Path, title: str) -> Path:
    """Histogram of per-policy success rates (thesis Figs 5.42–5.44, 5.57)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4))
    ax.bar(edges[:-1], counts, width=np.diff(edges), align="edge", edgecolor="black")
    ax.set(xlabel="policy success rate", ylabel="policies", title=title)
    return _save(fig, Path(path))


def _save(fig: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path
