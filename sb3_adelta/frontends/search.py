"""Binary Action Search as a Gymnasium wrapper: any ``Box``-action env controlled by a binary policy that searches
the R levels of each action variable within each control step (docs/binary_search.md)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from sb3_adelta.control.search import BinarySearch

__all__ = ["BinaryActionSearchWrapper", "augmented_state"]


class BinaryActionSearchWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Each wrapper step is one increase (1) / decrease (0) decision of the search; the plant steps once per
    n · log2 R decisions, when every variable's search has ended.

    The variables are searched in their order in the action (variable 0 first), each from the grid's centre.
    The observation is the plant's, followed by the candidate action of every variable (in the env's units:
    the searched ones at their final level, the one being searched at its candidate, the later ones at the
    centre), then the search's depth d / log2 R and the variable j / n being searched, both in [0, 1).

    Rewards and discounting: a decision inside a search returns reward 0, does not advance the plant and never
    ends the episode; the decision that ends the last variable's search applies the action, returns the plant's
    reward, termination and truncation, and sets ``info["plant_step"]`` (``info["action"]`` is the applied
    action). A learner with one γ per step should use γ^(1 / (n log2 R)) on this env, so that one plant step is
    discounted by γ, as on the plant itself.

    :param env: env with a ``Box`` action space of finite bounds and a flat ``Box`` observation space.
    :param resolution: R, the levels per variable, a power of two >= 2 (log2 R decisions per variable).
    """

    def __init__(self, env: gym.Env, resolution: int = 256) -> None:
        if not isinstance(env.action_space, spaces.Box):
            raise TypeError(f"BinaryActionSearchWrapper needs an env with a Box action space, got {env.action_space}")
        if not isinstance(env.observation_space, spaces.Box) or len(env.observation_space.shape) != 1:
            raise TypeError(f"BinaryActionSearchWrapper needs a flat Box observation space, got "
                            f"{env.observation_space}")
        self.search = BinarySearch(resolution)
        gym.utils.RecordConstructorArgs.__init__(self, resolution=resolution)
        gym.Wrapper.__init__(self, env)
        low = np.asarray(env.action_space.low, np.float64).reshape(-1)
        high = np.asarray(env.action_space.high, np.float64).reshape(-1)
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(high > low)):
            raise ValueError(f"the action space's bounds must be finite with high > low, got {env.action_space}")
        self.low, self.high, self.n_vars = low, high, low.size
        base = env.observation_space
        self.action_space = spaces.Discrete(2)
        self.observation_space = spaces.Box(
            np.concatenate([base.low.astype(np.float64), low, [0.0, 0.0]]),
            np.concatenate([base.high.astype(np.float64), high, [1.0, 1.0]]), dtype=np.float64)
        self._increments = self.search.increments  # once: the property builds the array
        self._start_search(None)

    @property
    def decisions_per_step(self) -> int:
        """n · log2 R: the wrapper steps per plant step."""
        return self.n_vars * self.search.depth

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[NDArray, dict]:
        obs, info = self.env.reset(seed=seed, options=options)
        self._start_search(obs)
        return self._observation(), info

    def step(self, action: Any) -> tuple[NDArray, float, bool, bool, dict]:
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(f"action must be 0 (decrease) or 1 (increase), got {action!r}")
        j, d = self._variable, self._depth
        self._candidate[j] += (1.0 if int(action) == 1 else -1.0) * self._increments[d]
        if d + 1 < self.search.depth:
            self._depth += 1
            return self._observation(), 0.0, False, False, {"plant_step": False}
        if j + 1 < self.n_vars:
            self._variable, self._depth = j + 1, 0
            return self._observation(), 0.0, False, False, {"plant_step": False}
        applied = self._applied().reshape(self.env.action_space.shape).astype(self.env.action_space.dtype)
        obs, reward, terminated, truncated, info = self.env.step(applied)
        self._start_search(obs)
        return self._observation(), float(reward), terminated, truncated, {
            **info, "plant_step": True, "action": np.array(applied, dtype=np.float64)}

    def _start_search(self, obs: NDArray | None) -> None:
        self._obs = None if obs is None else np.asarray(obs, np.float64).reshape(-1)
        self._candidate = np.full(self.n_vars, self.search.centre)
        self._variable, self._depth = 0, 0

    def _applied(self) -> NDArray[np.float64]:
        return self.search.action_at(self._candidate, self.low, self.high)

    def _observation(self) -> NDArray[np.float64]:
        return augmented_state(self._obs[None], self._applied()[None], np.array([self._depth]),
                               np.array([self._variable]), self.search.depth)[0]


def augmented_state(obs: NDArray, candidates: NDArray, depth: NDArray, variable: NDArray, b: int) -> NDArray:
    """The binary policy's state, batched: plant observations (N, d), candidate actions (N, n) in the env's
    units, the depth and the variable being searched (N,), with b = log2 R decisions per variable."""
    n = candidates.shape[1]
    return np.concatenate([obs, candidates, (depth / b)[:, None], (variable / n)[:, None]], axis=1)
