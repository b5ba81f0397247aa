"""SB3 replay buffers: every transition with its mirror image, and a reward per action variable.

``DQN(..., replay_buffer_class=MirroredReplayBuffer, replay_buffer_kwargs={"mirror": ...})`` gives
deep or linear Q-learning with experience replay the same symmetry augmentation that LSPI and FQI
get from ``symmetry=`` (:mod:`sb3_adelta.frontends.symmetry`): every minibatch holds each of its transitions
together with its mirror image, so every gradient step is mirror-symmetric. A linear Q that starts
symmetric (``LinearDQNPolicy(zero_init=True)``) then stays exactly symmetric and cannot lean to one
side; drawn from the augmented set without the pairing, minibatch noise alone leaves a lean.

``HeadRewardReplayBuffer`` keeps, beside the reward, one reward per action variable that the env reports in
its info (``DecQN(..., head_rewards="rewards")``), so each of DecQN's heads can learn from its own variable's
reward rather than from the mean of all of them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import NStepReplayBuffer, ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize

from sb3_adelta.frontends.symmetry import Mirror, mirror_of

__all__ = ["HeadRewardReplayBuffer", "MirroredReplayBuffer"]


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


class HeadRewardReplayBuffer(NStepReplayBuffer):
    """SB3's ``NStepReplayBuffer`` that also stores ``info[reward_key]``, one reward per action variable, and
    samples those as ``rewards`` of shape (batch, n): each variable's n-step return (``n_steps=1``: its one-step
    reward), cut at the same episode end as the scalar return SB3's buffer gives.

    :param reward_key: the info key whose value is the step's reward per action variable, shape (n,) for an
        action space of shape (n,).
    Other parameters: as SB3's ``NStepReplayBuffer`` (``n_steps`` 1 or more).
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
        reward_key: str = "rewards",
        n_steps: int = 1,
        gamma: float = 0.99,
    ) -> None:
        if not isinstance(reward_key, str) or not reward_key:
            raise ValueError(f"reward_key must be an info key (a non-empty str), got {reward_key!r}")
        if len(action_space.shape) != 1:
            raise ValueError(f"HeadRewardReplayBuffer needs a 1-D action space (one reward per variable), got "
                             f"{action_space} of shape {action_space.shape}")
        super().__init__(buffer_size, observation_space, action_space, device, n_envs=n_envs,
                         optimize_memory_usage=optimize_memory_usage,
                         handle_timeout_termination=handle_timeout_termination, n_steps=n_steps, gamma=gamma)
        self.reward_key = reward_key
        self.head_rewards = np.zeros((self.buffer_size, self.n_envs, action_space.shape[0]), dtype=np.float32)

    def add(
        self,
        obs: np.ndarray,
        next_obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        n = self.head_rewards.shape[2]
        try:  # one info dict per env: SB3's VecEnv gives a list
            rewards = np.array([info[self.reward_key] for info in infos], dtype=np.float32)
        except KeyError:
            raise ValueError(f"HeadRewardReplayBuffer reads each step's reward per action variable from "
                             f"info[{self.reward_key!r}], which the env does not give (keys: "
                             f"{sorted(infos[0]) if infos else []})") from None
        if rewards.shape != (self.n_envs, n):
            raise ValueError(f"info[{self.reward_key!r}] must hold one reward per action variable ({n}) in "
                             f"each of {self.n_envs} env(s), got shape {rewards.shape[1:]}")
        self.head_rewards[self.pos] = rewards
        super().add(obs, next_obs, action, reward, done, infos)

    def _get_samples(self, batch_inds: np.ndarray, env: VecNormalize | None = None) -> ReplayBufferSamples:
        """SB3's n-step samples with ``rewards`` the per-variable n-step returns (batch, n).

        Written out rather than built on SB3's: its env indices are drawn inside, and the heads' returns need
        the same ones. The draws and the cut are SB3's: a return ends at the first done or time-limit
        truncation, or at the newest slot, inclusive; it bootstraps unless it ended by termination."""
        envs = np.random.randint(0, self.n_envs, size=batch_inds.shape)  # noqa: NPY002  (as SB3 draws them)
        steps = np.arange(self.n_steps)
        rows, cols = (batch_inds[:, None] + steps) % self.buffer_size, envs[:, None]
        ended = (self.dones[rows, cols] + self.timeouts[rows, cols]) > 0
        ended |= rows == (self.pos - 1) % self.buffer_size  # the newest slot: what follows is not stored yet
        ended[:, -1] = True
        last_step = ended.argmax(axis=1)
        weights = (self.gamma ** steps) * (steps <= last_step[:, None])
        returns = np.einsum("bt,btn->bn", weights, self._normalize_reward(self.head_rewards[rows, cols], env))
        last = (batch_inds + last_step) % self.buffer_size
        data = (
            self._normalize_obs(self.observations[batch_inds, envs], env),
            self.actions[batch_inds, envs],
            self._normalize_obs(self.next_observations[last, envs], env),
            (self.dones[last, envs] * (1.0 - self.timeouts[last, envs])).reshape(-1, 1),
            returns,
            (self.gamma ** (last_step + 1.0)).reshape(-1, 1),
        )
        return ReplayBufferSamples(*(self.to_torch(np.asarray(x, dtype=np.float32)) for x in data))
