"""Batched evaluation: one episode per row of a vector env, all rows stepped together.

Per episode it measures what the thesis reports (balancing steps, success, crash, mean |action|,
the histograms of the applied action and of Δ; on the bicycle steps to the goal and closest
distance), how smooth the control is (total variation, switch rate, squared action rate, a
CAPS-style score) and how biased it is: the mean signed action and the mean signed angle of the
plant (the pendulum's θ, the bicycle's lean ω, for envs that name it in ``metadata["angle_index"]``)
— a controller that holds the plant off-centre, as the thesis saw Q-learning do, shows a lean
there. :meth:`EpisodeResults.summary` gives means with 95 % confidence intervals.

Definitions, for an episode of T steps, applied actions A_1 … A_T (per variable, physical units),
A_0 the action at reset when the env reports it (else A_1), increments d_t = A_t − A_{t−1}, control
period dt and action range R = high − low:

- total variation per second: Σ_t |d_t| / (T·dt)
- switch rate: the fraction of steps on which the increment's sign reverses (zero increments are
  skipped: they neither switch nor reset the last sign)
- mean squared action rate: Σ_t (d_t / dt)² / T
- CAPS-style smoothness (the temporal term of Mysore et al. 2021, normalised): Σ_t ‖d_t / R‖₂ / T,
  0 for constant control, up to √n_vars for full-range jumps every step
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from .stats import mean_ci  # its home is stats.py; importable here as before

DELTA_BINS = 21  # histogram of log2 Δ: bins for Δ = 1, 2, 4, … 2^20 levels


class Predictor(Protocol):
    """Anything with SB3's ``predict`` (SB3 models, our learners, hand-written policies)."""

    def predict(
        self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = False
    ) -> tuple[Any, Any]: ...


@dataclass
class EpisodeResults:
    """Per-episode results of :func:`evaluate_episodes` (first axis: episodes)."""

    balancing_steps: NDArray[np.int64]  # steps before the episode ended (fall or horizon)
    crashed: NDArray[np.bool_]  # ended by termination (the plant failed)
    success: NDArray[np.bool_]  # ran the full horizon without failing (bicycle: reached the goal)
    mean_abs_action: NDArray[np.float64]  # (n, n_vars), the thesis's "mean force magnitude"
    mean_action: NDArray[np.float64]  # (n, n_vars), signed: a bias to one side
    episode_return: NDArray[np.float64]
    discounted_return: NDArray[np.float64]
    action_tv_per_second: NDArray[np.float64]  # (n, n_vars)
    switch_rate: NDArray[np.float64]  # (n, n_vars)
    mean_squared_action_rate: NDArray[np.float64]  # (n, n_vars)
    caps_smoothness: NDArray[np.float64]  # (n,)
    action_histogram: NDArray[np.int64]  # (n, n_vars, bins) counts of applied actions
    action_bin_edges: NDArray[np.float64]  # (n_vars, bins + 1)
    delta_histogram: NDArray[np.int64] | None  # (n, n_vars, DELTA_BINS) counts of log2 Δ
    steps_to_goal: NDArray[np.int64] | None = None  # first step in the goal, −1 if never (bicycle)
    closest_distance: NDArray[np.float64] | None = None  # m (bicycle)
    mean_angle: NDArray[np.float64] | None = None  # (n,) signed mean angle, rad: the lean
    extra: dict[str, Any] = field(default_factory=dict)

    def summary(self, confidence: float = 0.95) -> dict[str, float]:
        """Means over episodes; ``<name>_ci`` is the half-width of the confidence interval."""
        columns: dict[str, NDArray] = {
            "success_rate": self.success, "crash_rate": self.crashed, "balancing_steps": self.balancing_steps,
            "mean_abs_action": self.mean_abs_action.mean(axis=1), "mean_action": self.mean_action.mean(axis=1),
            "episode_return": self.episode_return,
            "discounted_return": self.discounted_return, "action_tv": self.action_tv_per_second.mean(axis=1),
            "switch_rate": self.switch_rate.mean(axis=1),
            "mean_squared_action_rate": self.mean_squared_action_rate.mean(axis=1),
            "caps_smoothness": self.caps_smoothness,
        }
        if self.steps_to_goal is not None:
            reached = self.steps_to_goal[self.steps_to_goal >= 0]
            columns["steps_to_goal"] = reached if len(reached) else np.array([np.nan])
        if self.closest_distance is not None:
            columns["closest_distance"] = self.closest_distance
        if self.mean_angle is not None:
            columns["mean_angle"] = self.mean_angle
        out: dict[str, float] = {"episodes": float(len(self.balancing_steps))}
        for name, values in columns.items():
            out[name], out[f"{name}_ci"] = mean_ci(values, confidence)
        return out


def evaluate_episodes(
    model: Predictor,
    env: gym.vector.VectorEnv,
    seed: int | None = None,
    horizon: int | None = None,
    deterministic: bool = True,
    gamma: float = 0.95,
    action_bins: int = 51,
    options: dict[str, Any] | None = None,
) -> EpisodeResults:
    """Run the first episode of every row of ``env`` (so ``num_envs`` episodes) to its end.

    Rows that end keep stepping (the env auto-resets them) but no longer count, so the cost is
    one batched ``predict`` and one vector ``step`` per time step. The applied action is read
    from ``info["action"]`` (our front ends report it), else taken from the Box action; Δ from
    ``info["delta"]`` when present.

    :param horizon: stop after this many steps (default: the env's own time limit).
    :param gamma: discount of ``discounted_return``.
    :param action_bins: bins of the action histograms over the base env's action range.
    :param options: reset options (e.g. the bicycle's ``{"start": "standard"}``).
    """
    n = env.num_envs
    limit = horizon if horizon is not None else _horizon(env)
    if limit is None or isinstance(limit, bool) or not isinstance(limit, (int, np.integer)) or limit < 1:
        raise ValueError(f"horizon must be an integer >= 1 (the env has no time limit), got {horizon!r}")
    if isinstance(action_bins, bool) or not isinstance(action_bins, int) or action_bins < 1:
        raise ValueError(f"action_bins must be an integer >= 1, got {action_bins!r}")
    dt = float(getattr(env.unwrapped, "dt", 1.0))
    obs, info = env.reset(seed=seed, options=options)
    low, high = _action_range(env)
    n_vars = len(low)
    edges = np.linspace(low, high, action_bins + 1, axis=1)  # (n_vars, bins + 1)
    width = np.where(high > low, high - low, 1.0)

    alive = np.ones(n, dtype=np.bool_)
    steps = np.zeros(n, dtype=np.int64)
    crashed = np.zeros(n, dtype=np.bool_)
    returns, discounted = np.zeros(n), np.zeros(n)
    abs_sum, signed_sum, tv, sq, switches = (np.zeros((n, n_vars)) for _ in range(5))
    caps = np.zeros(n)
    angle_index = env.metadata.get("angle_index")
    angle_sum = None if angle_index is None else np.zeros(n)
    last_sign = np.zeros((n, n_vars))
    action_hist = np.zeros((n, n_vars, action_bins), dtype=np.int64)
    delta_hist = np.zeros((n, n_vars, DELTA_BINS), dtype=np.int64) if "delta" in info else None
    prev = _applied(info, None, n) if "action" in info else None
    steps_to_goal = closest = None
    row_index = np.arange(n)[:, None] * n_vars + np.arange(n_vars)  # (n, n_vars) flat cells
    for t in range(limit):
        actions, _ = model.predict(obs, deterministic=deterministic)
        obs, rewards, terminated, truncated, info = env.step(actions)
        applied = _applied(info, actions, n)
        live = alive[:, None]
        if prev is None:
            prev = applied
        d = applied - prev
        prev = applied
        abs_sum += np.abs(applied) * live
        signed_sum += applied * live
        if angle_sum is not None:
            angle_sum += np.where(alive, np.asarray(obs)[:, angle_index].astype(np.float64), 0.0)
        abs_d, sq_d, caps_d, switched, last_sign = increment_terms(d, width, dt, last_sign)
        tv += abs_d * live
        sq += sq_d * live
        caps += caps_d * alive
        switches += switched * live
        # histograms: one bincount over (row, variable, bin) cells of the live rows
        b = np.clip(((applied - low) / width * action_bins).astype(np.int64), 0, action_bins - 1)
        cells = (row_index * action_bins + b)[alive].ravel()
        action_hist += np.bincount(cells, minlength=n * n_vars * action_bins).reshape(action_hist.shape)
        if delta_hist is not None and "delta" in info:
            db = np.clip(np.floor(np.log2(np.maximum(_as_2d(info["delta"], n), 1.0))), 0, DELTA_BINS - 1)
            cells = (row_index * DELTA_BINS + db.astype(np.int64))[alive].ravel()
            delta_hist += np.bincount(cells, minlength=n * n_vars * DELTA_BINS).reshape(delta_hist.shape)
        rewards = np.asarray(rewards, dtype=np.float64)
        returns += np.where(alive, rewards, 0.0)
        discounted += np.where(alive, rewards * gamma**t, 0.0)
        if "success_step" in info:
            current = np.asarray(info["success_step"])
            steps_to_goal = current.copy() if steps_to_goal is None else np.where(alive, current, steps_to_goal)
            dist = np.asarray(info["closest_distance"], dtype=np.float64)
            closest = dist.copy() if closest is None else np.where(alive, dist, closest)
        steps += alive
        crashed |= alive & np.asarray(terminated) & ~_reached(info, n)
        alive &= ~(np.asarray(terminated) | np.asarray(truncated))
        if not alive.any():
            break
    per_step = np.maximum(steps, 1)[:, None]
    success = ~crashed & (steps >= limit)
    if steps_to_goal is not None:
        success = steps_to_goal >= 0  # the bicycle succeeds by reaching the goal
    return EpisodeResults(
        balancing_steps=steps,
        crashed=crashed,
        success=success,
        mean_abs_action=abs_sum / per_step,
        mean_action=signed_sum / per_step,
        episode_return=returns,
        discounted_return=discounted,
        action_tv_per_second=tv / (per_step * dt),
        switch_rate=switches / per_step,
        mean_squared_action_rate=sq / per_step,
        caps_smoothness=caps / per_step[:, 0],
        action_histogram=action_hist,
        action_bin_edges=edges,
        delta_histogram=delta_hist,
        steps_to_goal=steps_to_goal,
        closest_distance=closest,
        mean_angle=None if angle_sum is None else angle_sum / per_step[:, 0],
    )


def increment_terms(
    d: NDArray[np.float64], width: NDArray[np.float64], dt: float, last_sign: NDArray[np.float64]
) -> tuple[NDArray, NDArray, NDArray, NDArray[np.bool_], NDArray]:
    """One step's terms of the smoothness metrics (module docstring) for increments d (rows, n_vars):
    |d|, (d/dt)², the CAPS term ‖d/R‖₂, whether the sign switched, and the updated last sign."""
    sign = np.sign(d)
    switched = (sign != 0) & (last_sign != 0) & (sign != last_sign)
    # ‖d/R‖² summed variable by variable: on (rows, 1–2) arrays numpy's inner loop would run per row
    caps = (d[:, 0] / width[0]) ** 2
    for j in range(1, d.shape[1]):
        caps += (d[:, j] / width[j]) ** 2
    np.sqrt(caps, out=caps)
    return np.abs(d), (d / dt) ** 2, caps, switched, np.where(sign != 0, sign, last_sign)


def _as_2d(x: Any, n: int) -> NDArray[np.float64]:
    return np.asarray(x, dtype=np.float64).reshape(n, -1)


def _applied(info: dict[str, Any], actions: Any, n: int) -> NDArray[np.float64]:
    """The applied action per row, shape (n, n_vars)."""
    return _as_2d(info["action"] if "action" in info else actions, n)


def _reached(info: dict[str, Any], n: int) -> NDArray[np.bool_]:
    """Rows that ended by reaching the goal (``terminate_at_goal``): not a crash."""
    if "fell" in info:
        return ~np.asarray(info["fell"], dtype=np.bool_)
    return np.zeros(n, dtype=np.bool_)


def _action_range(env: gym.vector.VectorEnv) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Bounds of the applied (base env) action per variable."""
    space = getattr(env.unwrapped, "single_action_space", None)
    if isinstance(space, spaces.Box):
        return space.low.astype(np.float64).reshape(-1), space.high.astype(np.float64).reshape(-1)
    space = env.single_action_space
    if isinstance(space, spaces.Box):
        return space.low.astype(np.float64).reshape(-1), space.high.astype(np.float64).reshape(-1)
    raise TypeError(f"cannot tell the applied action's range for {env}: no Box action space")


def _horizon(env: gym.vector.VectorEnv) -> int | None:
    spec = env.unwrapped.spec
    if spec is not None and spec.max_episode_steps is not None:
        return int(spec.kwargs.get("max_episode_steps", spec.max_episode_steps))
    return getattr(env.unwrapped, "max_episode_steps", None)
