"""What the native vector envs share: their set-up and next-step autoreset bookkeeping."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray


def split_rows(prev_done: NDArray[np.bool_], all_rows: NDArray[np.bool_]) -> tuple[NDArray[np.int64], NDArray]:
    """Rows the env resets this step (indices; few per step) and the mask of rows that really step.

    ``all_rows`` (all True) is returned as the mask when nothing resets, to avoid a copy.
    """
    resetting = np.flatnonzero(prev_done)
    if not len(resetting):
        return resetting, all_rows
    live = all_rows.copy()
    live[resetting] = False
    return resetting, live


def live_noise(
    draw: Callable[[np.random.Generator, int], NDArray[np.float64] | float],
    rng: np.random.Generator,
    resetting: NDArray[np.int64],
    live: NDArray[np.bool_],
) -> NDArray[np.float64] | float:
    """Noise drawn only for the rows that really step, so one row reproduces the single env's stream."""
    if not len(resetting):
        return draw(rng, len(live))
    noise = np.zeros(len(live))
    noise[live] = draw(rng, len(live) - len(resetting))
    return noise


def init_vector_env(env: Any, num_envs: int, max_episode_steps: int, config: Any, render_mode: str | None) -> None:
    """The attributes every native vector env sets: sizes, batched spaces, autoreset state."""
    env.num_envs, env.max_episode_steps, env.render_mode = num_envs, max_episode_steps, render_mode
    env.single_action_space, env.single_observation_space = config.action_space, config.observation_space
    env.action_space = batch_space(config.action_space, num_envs)
    env.observation_space = batch_space(config.observation_space, num_envs)
    env.prev_done = np.zeros(num_envs, dtype=np.bool_)  # rows the next step resets
    env._all = np.ones(num_envs, dtype=np.bool_)
    env.needs_reset = True  # as gymnasium's envs: step() before the first reset() is an error


def check_reset(env: Any) -> None:
    """Raise gymnasium's ``ResetNeeded`` if ``env`` has not been reset yet."""
    if env.needs_reset:
        raise gym.error.ResetNeeded("Call reset() before step().")
