"""An SB3 replay buffer that stores every transition together with its mirror image.

``DQN(..., replay_buffer_class=MirroredReplayBuffer, replay_buffer_kwargs={"mirror": ...})`` gives
deep or linear Q-learning with experience replay the same symmetry augmentation that LSPI and FQI
get from ``symmetry=`` (:mod:`sb3_adelta.frontends.symmetry`): every minibatch holds each of its transitions
together with its mirror image, so every gradient step is mirror-symmetric. A linear Q that starts
symmetric (``LinearDQNPolicy(zero_init=True)``) then stays exactly symmetric and cannot lean to one
side; drawn from the augmented set without the pairing, minibatch noise alone leaves a lean.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize

from sb3_adelta.frontends.symmetry import Mirror, mirror_of

__all__ = ["MirroredReplayBuffer"]


class MirroredReplayBuffer(ReplayBuffer):
    """``ReplayBuffer`` whose ``add`` also stores (m(s), m(a), r, m(s'), done) for each transition.

    Each real transition takes two slots (2i and its image 2i + 1), so a buffer of ``buffer_size``
    (even) holds ``buffer_size / 2`` of them, and ``sample(batch_size)`` (even) draws
    ``batch_size / 2`` transitions and returns them followed by their images. Rewards, dones and
    time-limit truncations are shared by a transition and its image.

    :param mirror: a :class:`~sb3_adelta.frontends.symmetry.Mirror`, its config dict, or a registered env id
        whose declared mirror to use (e.g. ``"AdaptiveDeltaPendulum-v0"``). The ``sb3-adelta`` CLI
        fills it in from the training env when the YAML leaves it out.
    Other parameters: as SB3's ``ReplayBuffer`` (``optimize_memory_usage`` is not supported: it
    stores s' as the next slot's s, which the image would overwrite).
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        mirror: Mirror | dict | str | None = None,
    ) -> None:
        if mirror is None:
            raise ValueError("MirroredReplayBuffer needs replay_buffer_kwargs={'mirror': ...}: a Mirror, its config "
                             "dict or a registered env id")
        if optimize_memory_usage:
            raise ValueError("MirroredReplayBuffer does not support optimize_memory_usage=True (each transition's "
                             "image takes the next slot, where that option keeps s')")
        self.mirror = (mirror_of(mirror) if isinstance(mirror, str) else Mirror.from_config(mirror)).check(
            observation_space, action_space
        )
        super().__init__(buffer_size, observation_space, action_space, device, n_envs=n_envs,
                         optimize_memory_usage=False, handle_timeout_termination=handle_timeout_termination)
        if self.buffer_size % 2:
            raise ValueError(f"MirroredReplayBuffer needs an even number of slots per env (pairs), got buffer_size "
                             f"{buffer_size} for {n_envs} env(s)")

    def add(
        self,
        obs: np.ndarray,
        next_obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        super().add(obs, next_obs, action, reward, done, infos)
        m = self.mirror
        super().add(m.observations(obs), m.observations(next_obs), m.actions(action), reward, done, infos)

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> ReplayBufferSamples:
        """``batch_size / 2`` stored transitions drawn uniformly, followed by their mirror images."""
        if batch_size % 2:
            raise ValueError(f"MirroredReplayBuffer samples pairs of a transition and its image: batch_size must be "
                             f"even, got {batch_size}")
        upper = self.buffer_size if self.full else self.pos
        # numpy's global generator, as SB3's ReplayBuffer draws: the algorithm's seed sets it
        pairs = 2 * np.random.randint(0, upper // 2, size=batch_size // 2)  # noqa: NPY002
        envs = np.random.randint(0, high=self.n_envs, size=batch_size // 2)  # noqa: NPY002
        rows, cols = np.concatenate([pairs, pairs + 1]), np.concatenate([envs, envs])
        data = (
            self._normalize_obs(self.observations[rows, cols, :], env),
            self.actions[rows, cols, :],
            self._normalize_obs(self.next_observations[rows, cols, :], env),
            (self.dones[rows, cols] * (1 - self.timeouts[rows, cols])).reshape(-1, 1),  # as ReplayBuffer's
            self._normalize_reward(self.rewards[rows, cols].reshape(-1, 1), env),
        )
        return ReplayBufferSamples(*tuple(map(self.to_torch, data)))
