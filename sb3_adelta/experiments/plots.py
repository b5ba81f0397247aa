"""The thesis's Appendix A figures for a run, and side-by-side comparisons of runs (PNG files).

For one pendulum episode of a saved model: the angle over time (Fig. A.1), angular velocity and
acceleration over time (A.2), and the histograms of the applied force, with the mean |F| in the
title, and of Δ where the controller has one (A.3).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from sb3_adelta.files import save_figure
from sb3_adelta.registration import PENDULUM_ACTION_VARIABLES, find_env_spec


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
        force = float(np.ravel(info["action"])[0])  # every id reports its commanded force, in N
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
    ax.set(xlabel=f"step ({trace.dt:g} s)", ylabel="angle θ (rad)",
           title=f"{trace.label}: angle over time")
    paths.append(_save(fig, out / "angle.png"))

    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    axes[0].plot(steps, trace.theta_dot, lw=0.8)
    axes[0].set(ylabel="θ̇ (rad/s)", title=f"{trace.label}: angular velocity and acceleration")
    axes[1].plot(steps, trace.theta_ddot, lw=0.8, color="tab:orange")
    axes[1].set(xlabel=f"step ({trace.dt:g} s)", ylabel="θ̈ (rad/s²)")
    paths.append(_save(fig, out / "velocity_acceleration.png"))

    # a front end without Δ (k actions, continuous actions) reports NaN: its figure has the force panel only
    has_delta = bool(np.all(np.isfinite(trace.delta)))
    fig, axes = plt.subplots(1, 2 if has_delta else 1, figsize=(10 if has_delta else 5.5, 3.5), squeeze=False)
    axes = axes[0]
    axes[0].hist(trace.force, bins=51)
    axes[0].set(xlabel="applied force (N)", ylabel="steps",
                title=f"mean force magnitude: {np.nanmean(np.abs(trace.force)):.4f} N")
    if has_delta:
        values, counts = np.unique(trace.delta, return_counts=True)
        axes[1].bar([str(int(v)) for v in values], counts)
        axes[1].set(xlabel="Δ (levels)", ylabel="steps", title="use of deltas")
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
        axes[0, col].set(title=trace.label, xlabel=f"step ({trace.dt:g} s)", ylabel="θ (rad)" if col == 0 else None)
        axes[1, col].hist(trace.force, bins=51)
        axes[1, col].set(xlabel="force (N)", ylabel="steps" if col == 0 else None,
                         title=f"mean |F| {np.nanmean(np.abs(trace.force)):.3f} N")
    return _save(fig, Path(path))


# Axis labels, with units, and the range each aggregated metric can take (None: the horizon).
METRIC_LABELS = {
    "success": "probability of success", "balancing_steps": "balancing steps", "crashed": "probability of crash",
    "steps_to_goal": "steps to the goal", "closest_distance": "closest distance to the goal (m)",
    "discounted_return": "discounted reward", "mean_abs_action": "mean |F| (N)",
}


def metric_units(env_id: str) -> dict[str, str]:
    """The unit of each per-episode metric on ``env_id``, from its action variables in the id table (the
    bicycle's actions are τ in N·m and d in m; its action metrics average both variables). An id that is
    not ours gets the pendulum's."""
    spec = find_env_spec(env_id)
    variables = PENDULUM_ACTION_VARIABLES if spec is None else spec.actions
    if len(variables) == 1:
        a, rate = variables[0].unit, f"{variables[0].unit}/s"
    else:
        a = ", ".join(f"{v.symbol} {v.unit}" for v in variables)
        rate = ", ".join(f"{v.symbol} {v.unit}/s" for v in variables)
    return {"balancing_steps": "steps", "mean_abs_action": a, "mean_action": a, "action_tv_per_second": rate,
                    "mean_squared_action_rate": f"({rate})²", "mean_angle": "rad", "steps_to_goal": "steps",
                    "closest_distance": "m", "switch_rate": "per step"}


def metric_label(metric: str, env_id: str = "") -> str:
    """The label of an aggregated metric, with its unit."""
    spec = find_env_spec(env_id)
    if metric == "mean_abs_action" and spec is not None and len(spec.actions) > 1:
        return f"mean |action| ({metric_units(env_id)[metric]})"
    return METRIC_LABELS.get(metric, metric)


METRIC_BOUNDS: dict[str, tuple[float, float | None]] = {
    "success": (0.0, 1.0), "crashed": (0.0, 1.0), "balancing_steps": (0.0, None), "steps_to_goal": (0.0, None),
    "closest_distance": (0.0, np.inf), "mean_abs_action": (0.0, np.inf), "discounted_return": (-np.inf, np.inf),
}


@dataclass
class Curve:
    """One line of a sweep figure: a value per training-set size and the band around it."""

    label: str
    sizes: NDArray[np.float64]
    value: NDArray[np.float64]
    low: NDArray[np.float64]
    high: NDArray[np.float64]


def sweep_curve(agg: dict[int, dict[str, float]], metric: str, label: str = "mean",
                bounds: tuple[float, float] = (-np.inf, np.inf)) -> Curve:
    """The metric's mean per size with its 95 % CI: a fraction's Wilson interval where the aggregate has
    one (``<metric>_low``, ``<metric>_high``), else mean ± the half-width clipped to the values the metric
    can take (balancing steps within the horizon)."""
    rows = [agg[s] for s in sorted(agg)]
    sizes = np.array(sorted(agg), dtype=np.float64)
    mean = np.array([r.get(metric, np.nan) for r in rows], dtype=np.float64)
    ci = np.nan_to_num(np.array([r.get(f"{metric}_ci", np.nan) for r in rows], dtype=np.float64))
    low, high = np.clip(mean - ci, *bounds), np.clip(mean + ci, *bounds)
    wilson = np.array([f"{metric}_low" in r for r in rows], dtype=bool)
    low[wilson] = [r[f"{metric}_low"] for r in rows if f"{metric}_low" in r]
    high[wilson] = [r[f"{metric}_high"] for r in rows if f"{metric}_low" in r]
    return Curve(label, sizes, mean, low, high)


def plot_curves(curves: list[Curve], path: str | Path, title: str, ylabel: str, band: str = "95 % CI",
                ylim: tuple[float, float] | None = None, xlabel: str = "training episodes",
                hlines: list[tuple[float, str]] = ()) -> Path:
    """Curves against training episodes (or ``xlabel``), each with its band; a single size is drawn as points
    with error bars (a band over one x is invisible); ``hlines``: (y, label) reference levels, dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4))
    for c in curves:
        name = c.label if len(curves) > 1 else None
        if len(c.sizes) == 1:
            err = np.array([[c.value[0] - c.low[0]], [c.high[0] - c.value[0]]])
            ax.errorbar(c.sizes, c.value, yerr=np.nan_to_num(err), fmt="o", capsize=4,
                        label=f"{name}, {band}" if name else band)
            ax.set_xticks(c.sizes)
        else:
            (line,) = ax.plot(c.sizes, c.value, marker="o", lw=1.2, label=name)
            ax.fill_between(c.sizes, c.low, c.high, alpha=0.25, color=line.get_color(),
                            label=band if c is curves[0] else None)
    for j, (y, label) in enumerate(hlines):
        ax.axhline(y, ls=("--", ":")[j % 2], lw=1, color="black", label=label)
    ax.set(xlabel=xlabel, ylabel=ylabel)
    ax.set_title(_wrap(title), fontsize=10)
    if ylim is not None:
        ax.set_ylim(*ylim)
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, Path(path))


def plot_sweep(agg: dict[int, dict[str, float]], metric: str, path: str | Path, title: str,
               ylabel: str | None = None, horizon: int | None = None) -> Path:
    """A thesis-style curve: the metric's mean over sample sets per training-set size, 95 % CI band
    kept within the metric's range (``horizon`` bounds step counts)."""
    low, high = METRIC_BOUNDS.get(metric, (-np.inf, np.inf))
    bounds = (low, float(horizon) if high is None and horizon is not None else np.inf if high is None else high)
    ylim = (-0.02, 1.02) if metric in ("success", "crashed") else None
    return plot_curves([sweep_curve(agg, metric, bounds=bounds)], path, title, ylabel or METRIC_LABELS[metric],
                       ylim=ylim)


def plot_success_distribution(counts: NDArray, edges: NDArray, path: str | Path, title: str) -> Path:
    """Histogram of per-policy success rates (thesis Figs 5.42–5.44, 5.57)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    fig, ax = plt.subplots(figsize=(6.5, 4))
    ax.bar(edges[:-1], counts, width=np.diff(edges), align="edge", edgecolor="black")
    ax.set(xlabel="policy success rate", ylabel="policies")
    ax.set_title(_wrap(title), fontsize=10)
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))  # policies come in whole numbers
    return _save(fig, Path(path))


def _wrap(title: str, width: int = 70) -> str:
    """A long title on several lines, so the figure does not cut it off."""
    import textwrap

    return "\n".join(textwrap.wrap(title, width))


def _save(fig: Any, path: Path) -> Path:
    """Write the figure atomically (a symlink at ``path`` is replaced, never followed) and close it."""
    import matplotlib.pyplot as plt

    try:
        fig.tight_layout()
        return save_figure(fig, path, dpi=100)
    finally:
        plt.close(fig)
