"""Delta-modulate any continuous-action policy through the front end: what rate-limiting costs a known controller.

A policy that already controls the plant (SAC, a static grid's DQN, a hand-written rule) gives a target action
each step; :class:`DeltaTrackingPolicy` decides *increase* for every variable whose target is above the current
A and *decrease* otherwise, so the front end follows the target as closely as its Δ allows. If the tracked
return falls far below the target policy's own return on the plant, the plant needs faster action changes than
Δ's doubling gives (slope overload), whatever a learner would do; if it holds, a learner that fails there is the
learner's problem, not the front end's.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

__all__ = ["DeltaTrackingPolicy", "discretize_action_map"]


class DeltaTrackingPolicy:
    """Increase a variable when ``target``'s action for the plant's observation is above the current A.

    :param target: the continuous policy: an object with SB3's ``predict`` (its actions in the base env's
        units, as SAC's are) or a function from a batch of base observations to a batch of actions.
    :param env: the adaptive-delta env the policy acts on (:class:`~sb3_adelta.AdaptiveDeltaWrapper`, its vector
        form or their front end): its observation must show A (``observe`` includes ``"action"``), and each
        variable must take one ±1 decision per step (``magnitudes=(1,)``, joint decisions).
    :param to_action: maps ``target``'s raw output to base-env actions, e.g. :func:`discretize_action_map` for a
        policy trained behind gymnasium's ``DiscretizeAction`` (None: the output is the action).
    """

    def __init__(self, target: Any, env: Any, to_action: Callable[[NDArray], NDArray] | None = None) -> None:
        from sb3_adelta.frontends.batched import AdaptiveDeltaFrontEnd

        front_end = getattr(env, "front_end", env)
        if not isinstance(front_end, AdaptiveDeltaFrontEnd):
            raise TypeError(f"env must be an adaptive-delta env or its front end, got {type(env).__name__}")
        if "action" not in front_end.observe:
            raise ValueError(f"the env must observe A to be tracked: its observe is {front_end.observe}; "
                             "add 'action'")
        if front_end.n_magnitudes != 1 or front_end.decisions != "joint":
            raise ValueError("DeltaTrackingPolicy takes one ±1 decision per variable and step: the env needs "
                             f"magnitudes=(1,) and decisions='joint', got {front_end.n_magnitudes} magnitudes "
                             f"and decisions={front_end.decisions!r}")
        if not (callable(target) or hasattr(target, "predict")):
            raise TypeError(f"target must have predict() or be callable, got {type(target).__name__}")
        self.target, self.to_action = target, to_action
        self.n_vars = front_end.n_vars
        self.size = int(np.prod(front_end.observation_space.shape))
        self.base_size = self.size - self.n_vars * len(front_end.observe)  # A comes first after the base obs
        self.multibinary = front_end.decision_space == "multibinary"
        self._weights = np.left_shift(1, np.arange(self.n_vars - 1, -1, -1))  # bits most significant first

    def predict(
        self,
        observation: NDArray,
        state: Any = None,
        episode_start: NDArray | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.int64], None]:
        """Decisions for one observation or a batch, like ``BaseAlgorithm.predict``."""
        obs = np.asarray(observation, dtype=np.float64)
        if obs.shape[-1] != self.size or obs.ndim not in (1, 2):
            raise ValueError(f"observation must have {self.size} entries (or be a batch of them), got shape "
                             f"{obs.shape}")
        rows = obs.reshape(-1, self.size)
        base = rows[:, : self.base_size]
        raw = self.target.predict(base, deterministic=True)[0] if hasattr(self.target, "predict") \
            else self.target(base)
        target = np.asarray(raw if self.to_action is None else self.to_action(np.asarray(raw)), dtype=np.float64)
        if target.size != len(rows) * self.n_vars:
            raise ValueError(f"target gave {target.size} numbers for {len(rows)} observations; expected "
                             f"{self.n_vars} per observation")
        up = (target.reshape(len(rows), self.n_vars) > rows[:, self.base_size : self.base_size + self.n_vars])
        actions = up.astype(np.int64) if self.multibinary else up.astype(np.int64) @ self._weights
        return (actions if obs.ndim == 2 else actions[0]), None


def discretize_action_map(env: gym.Env) -> Callable[[NDArray], NDArray[np.float64]]:
    """The Box actions of a batch of ``Discrete`` indices under gymnasium's ``DiscretizeAction`` in ``env``
    (found among its wrappers): the bins' centres, as the wrapper applies them, for a whole batch at once."""
    from gymnasium.wrappers import DiscretizeAction

    wrapper = env
    while not isinstance(wrapper, DiscretizeAction):
        if not hasattr(wrapper, "env"):
            raise ValueError(f"no DiscretizeAction among the wrappers of {env}")
        wrapper = wrapper.env
    if wrapper.multidiscrete:
        raise ValueError("discretize_action_map takes DiscretizeAction(multidiscrete=False)'s joint index")
    bins, centres = tuple(int(b) for b in wrapper.bins), wrapper.bin_centers

    def to_action(indices: NDArray) -> NDArray[np.float64]:
        index = np.asarray(indices, dtype=np.int64).reshape(-1)
        if index.size and (index.min() < 0 or index.max() >= np.prod(bins)):
            raise ValueError(f"indices must lie in [0, {int(np.prod(bins))}), got {index.min()}..{index.max()}")
        digits = np.unravel_index(index, bins)  # C order, as the wrapper unflattens
        return np.stack([np.asarray(c, np.float64)[d] for c, d in zip(centres, digits, strict=True)], axis=-1)

    return to_action
