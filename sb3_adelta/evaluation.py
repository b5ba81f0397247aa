"""Batched evaluation of a policy on a vector env: one episode per row, all rows at once."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray


class Predictor(Protocol):
    """Anything with SB3's ``predict`` (SB3 models, our learners, hand-written policies)."""

    def predict(
        self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = False
    ) -> tuple[Any, Any]: ...


@dataclass
class EpisodeResults:
    """Per-episode results of :func:`evaluate_episodes` (arrays of length ``n_episodes``)."""

    balancing_steps: NDArray[np.int64]  # steps before the episode ended (fall or horizon)
    crashed: NDArray[np.bool_]  # ended by termination (the plant failed)
    success: NDArray[np.bool_]  # ran the full horizon without failing
    mean_abs_action: NDArray[np.float64]  # mean |action| per variable, shape (n_episodes, n_vars)
    episode_return: NDArray[np.float64]

    def summary(self) -> dict[str, float]:
        """Means over episodes (the thesis's "mean force magnitude" is ``mean_abs_action``)."""
        return {
            "episodes": float(len(self.balancing_steps)),
            "success_rate": float(self.success.mean()),
            "crash_rate": float(self.crashed.mean()),
            "balancing_steps": float(self.balancing_steps.mean()),
            "mean_abs_action": float(self.mean_abs_action.mean()),
            "episode_return": float(self.episode_return.mean()),
        }


def evaluate_episodes(
    model: Predictor,
    env: gym.vector.VectorEnv,
    seed: int | None = None,
    horizon: int | None = None,
    deterministic: bool = True,
) -> EpisodeResults:
    """Run the first episode of every row of ``env`` (so ``num_envs`` episodes) to its end.

    Rows that end keep stepping (the env auto-resets them) but no longer count, so the cost
    is one batched ``predict`` and one vector ``step`` per time step. The applied action is
    read from ``info["action"]`` (our front ends report it), else taken from the Box action.

    :param horizon: stop after this many steps (default: the env's own time limit).
    """
    n = env.num_envs
    limit = horizon if horizon is not None else _horizon(env)
    if limit is None or limit < 1:
        raise ValueError(f"horizon must be an integer >= 1 (the env has no time limit), got {horizon!r}")
    obs, _ = env.reset(seed=seed)
    alive = np.ones(n, dtype=np.bool_)
    steps = np.zeros(n, dtype=np.int64)
    crashed = np.zeros(n, dtype=np.bool_)
    returns = np.zeros(n)
    abs_action: NDArray[np.float64] | None = None
    for _ in range(limit):
        actions, _ = model.predict(obs, deterministic=deterministic)
        obs, rewards, terminated, truncated, info = env.step(actions)
        applied = np.abs(np.asarray(info["action"] if "action" in info else actions, dtype=np.float64)).reshape(n, -1)
        abs_action = applied * alive[:, None] if abs_action is None else abs_action + applied * alive[:, None]
        steps += alive
        returns += np.where(alive, rewards, 0.0)
        crashed |= alive & terminated
        alive &= ~(terminated | truncated)
        if not alive.any():
            break
    assert abs_action is not None
    return EpisodeResults(
        balancing_steps=steps,
        crashed=crashed,
        success=~crashed & (steps >= limit),
        mean_abs_action=abs_action / np.maximum(steps, 1)[:, None],
        episode_return=returns,
    )


def _horizon(env: gym.vector.VectorEnv) -> int | None:
    spec = env.unwrapped.spec
    if spec is not None and spec.max_episode_steps is not None:
        return int(spec.kwargs.get("max_episode_steps", spec.max_episode_steps))
    return getattr(env.unwrapped, "max_episode_steps", None)
