"""DecQN: decoupled Q-learning for ``MultiBinary(n)`` and ``MultiDiscrete(nvec)`` actions, as SB3's DQN.

Seyde et al., "Solving Continuous Control via Q-learning" (ICLR 2023): with n action variables the
joint Q-function is the mean (or sum) of one utility per variable,

    Q(s, a) = (1/n) Σ_j Q_j(s, a_j),

so the greedy action maximises each Q_j on its own (n·k outputs instead of k^n) and the TD target is
r + γ^h (1 − done) · (1/n) Σ_j max_b Q_target_j(s', b) (h the n-step horizon). One network: a shared torso
(the features extractor and the ``net_arch`` MLP) and one output layer of Σ_j k_j units, split per head.
The adaptive-delta front end presents its n decisions as ``MultiBinary(n)`` (``action_space="multibinary"``),
so DecQN learns n increase/decrease heads where DQN needs one joint ``Discrete(2^n)``.
"""

from __future__ import annotations

import warnings
from typing import Any, ClassVar, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from numpy.typing import NDArray
from stable_baselines3 import DQN
from stable_baselines3.common.buffers import NStepReplayBuffer, ReplayBuffer
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, create_mlp
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, PyTorchObs, ReplayBufferSamples, Schedule
from stable_baselines3.dqn.policies import DQNPolicy
from torch import nn
from torch.nn import functional as F

from sb3_adelta.learners.buffers import HeadRewardReplayBuffer
from sb3_adelta.learners.dqn_linear import LinearDQNPolicy

__all__ = ["AGGREGATIONS", "DecQN", "DecQNPolicy", "DecQNetwork", "LinearDecQNPolicy", "decision_heads"]

AGGREGATIONS = ("mean", "sum")

SelfDecQN = TypeVar("SelfDecQN", bound="DecQN")


def decision_heads(action_space: spaces.Space) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The heads of a decoupled action space: (k_j, first value) per action variable.

    :raises ValueError: for any space but a 1-D ``MultiBinary`` or ``MultiDiscrete``, naming it.
    """
    if isinstance(action_space, spaces.MultiBinary):
        if len(action_space.shape) != 1:
            raise ValueError(f"DecQN needs a 1-D MultiBinary action space (MultiBinary(n)), got {action_space} "
                             f"of shape {action_space.shape}")
        n = action_space.shape[0]
        return np.full(n, 2, dtype=np.int64), np.zeros(n, dtype=np.int64)
    if isinstance(action_space, spaces.MultiDiscrete):
        if action_space.nvec.ndim != 1:
            raise ValueError(f"DecQN needs a 1-D MultiDiscrete action space (MultiDiscrete(nvec) with a flat nvec), "
                             f"got {action_space} with nvec of shape {action_space.nvec.shape}")
        return action_space.nvec.astype(np.int64), np.asarray(action_space.start, dtype=np.int64)
    if isinstance(action_space, spaces.Discrete):
        raise ValueError(f"DecQN is for MultiBinary and MultiDiscrete action spaces, got {action_space}: for a "
                         "Discrete action space use DQN")
    raise ValueError(f"DecQN needs a MultiBinary(n) or MultiDiscrete(nvec) action space, got {action_space}")


class DecQNetwork(BasePolicy):
    """The decoupled Q-network: a shared torso and one output layer of Σ_j k_j units, head j owning the
    units ``offsets[j] .. offsets[j] + k_j``.

    ``forward`` gives the heads' values as a (batch, n, max k) tensor, −inf where a head has fewer choices.
    The layers are SB3's ``QNetwork``'s (``q_net``: ``create_mlp(features_dim, Σ k_j, net_arch)``), so with one
    head the network and its initialisation are DQN's.
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        features_extractor: BaseFeaturesExtractor,
        features_dim: int,
        net_arch: list[int] | None = None,
        activation_fn: type[nn.Module] = nn.ReLU,
        normalize_images: bool = True,
    ) -> None:
        super().__init__(observation_space, action_space, features_extractor=features_extractor,
                         normalize_images=normalize_images)
        nvec, start = decision_heads(action_space)
        self.net_arch = [64, 64] if net_arch is None else net_arch
        self.activation_fn = activation_fn
        self.features_dim = features_dim
        self.n_heads, k_max = len(nvec), int(nvec.max())
        self.q_net = nn.Sequential(*create_mlp(features_dim, int(nvec.sum()), self.net_arch, activation_fn))
        offsets = np.concatenate([[0], np.cumsum(nvec)[:-1]])
        choices = np.arange(k_max)
        # every head padded to max k: unit offsets[j] + b, the padding pointing at unit 0 and masked to −inf
        self._uniform = bool(np.all(nvec == k_max))  # one reshape, no gather (every MultiBinary)
        index = np.where(choices < nvec[:, None], offsets[:, None] + choices, 0)
        self.register_buffer("offsets", th.as_tensor(offsets, dtype=th.long), persistent=False)
        self.register_buffer("start", th.as_tensor(start, dtype=th.long), persistent=False)
        self.register_buffer("index", th.as_tensor(index, dtype=th.long), persistent=False)
        self.register_buffer("padding", th.as_tensor(choices >= nvec[:, None]), persistent=False)

    def unit_values(self, obs: PyTorchObs) -> th.Tensor:
        """The output layer: (batch, Σ k_j)."""
        return self.q_net(self.extract_features(obs, self.features_extractor))

    def head_values(self, units: th.Tensor) -> th.Tensor:
        """The output layer's units as heads: (batch, n, max k), −inf on the padding."""
        if self._uniform:
            return units.view(units.shape[0], self.n_heads, -1)
        return units[:, self.index].masked_fill(self.padding, -th.inf)

    def chosen_values(self, units: th.Tensor, choices: th.Tensor) -> th.Tensor:
        """Q_j(s, a_j) of each head's choice (0-based, (batch, n)): (batch, n)."""
        return units.gather(1, self.offsets + choices)

    def choices(self, actions: th.Tensor) -> th.Tensor:
        """Actions of the space (as the replay buffer stores them) as 0-based choices per head (long)."""
        return actions.long() - self.start

    def forward(self, obs: PyTorchObs) -> th.Tensor:
        """Q_j(s, b) of every head j and choice b: (batch, n, max k)."""
        return self.head_values(self.unit_values(obs))

    def _predict(self, observation: PyTorchObs, deterministic: bool = True) -> th.Tensor:
        return self(observation).argmax(dim=2) + self.start  # each head greedy on its own

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {**super()._get_constructor_parameters(), "net_arch": self.net_arch, "features_dim": self.features_dim,
                "activation_fn": self.activation_fn, "features_extractor": self.features_extractor}


class DecQNPolicy(DQNPolicy):
    """DQN's policy (online and target network, optimiser) with :class:`DecQNetwork` as its Q-network;
    ``"MlpPolicy"`` for :class:`DecQN`."""

    q_net: DecQNetwork
    q_net_target: DecQNetwork

    def make_q_net(self) -> DecQNetwork:
        net_args = self._update_features_extractor(self.net_args, features_extractor=None)
        return DecQNetwork(**net_args).to(self.device)


class LinearDecQNPolicy(LinearDQNPolicy, DecQNPolicy):
    """:class:`DecQNPolicy` on the basis features (:class:`~sb3_adelta.learners.dqn_linear.BasisFeatures`)
    with an empty ``net_arch``: each head is linear in φ(s), Q_j(s, ·) = W_j φ(s) + b_j. ``basis`` and
    ``zero_init`` as for :class:`~sb3_adelta.learners.dqn_linear.LinearDQNPolicy`."""


class DecQN(DQN):
    """Decoupled Q-learning (DecQN) on ``MultiBinary(n)`` or ``MultiDiscrete(nvec)`` actions: SB3's DQN with one
    Q-head per action variable.

    Everything is DQN's (replay, target network, ε schedule, ``n_steps`` returns through SB3's
    ``NStepReplayBuffer``, logging, save/load, vector envs) except:

    - the network: :class:`DecQNetwork`, each head maximised on its own when acting;
    - exploration: with probability ε, independently per head (and per env), the head's choice is uniform;
      with one head on one env this is DQN's ε-greedy, draw for draw;
    - the loss: Huber between the aggregate of the taken choices' Q_j(s, a_j) and the target of
      :meth:`target_q_values`.

    :param aggregation: how the heads make Q(s, a): ``"mean"`` (DecQN's) or ``"sum"``.
    :param double_q: each head's next choice by the online network, valued by the target network.
    :param head_rewards: an info key under which the env gives each step's reward per action variable (shape
        (n,)), or None. Given, each head learns from its own variable's reward (reward decomposition, as in van
        Seijen et al.'s Hybrid Reward Architecture): head j's target is r_j + γ^h (1 − done) max_b Q_target_j(s', b)
        and the loss is the heads' own Huber losses, so one variable's reward is not drowned by the others'
        (with n variables, a head sees its own reward at 1/n of the mean's scale). Where the reward is the
        mean (``aggregation="mean"``) or sum of the r_j, the heads' targets aggregate to the joint target. The
        transitions go to a :class:`~sb3_adelta.learners.buffers.HeadRewardReplayBuffer`, which does n-step
        returns too.
    Other parameters: as SB3's ``DQN``.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": DecQNPolicy}
    q_net: DecQNetwork
    q_net_target: DecQNetwork
    policy: DecQNPolicy

    def __init__(
        self,
        policy: str | type[DecQNPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 1e-4,
        buffer_size: int = 1_000_000,
        learning_starts: int = 100,
        batch_size: int = 32,
        tau: float = 1.0,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 4,
        gradient_steps: int = 1,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        n_steps: int = 1,
        target_update_interval: int = 10000,
        exploration_fraction: float = 0.1,
        exploration_initial_eps: float = 1.0,
        exploration_final_eps: float = 0.05,
        max_grad_norm: float = 10,
        aggregation: str = "mean",
        double_q: bool = False,
        head_rewards: str | None = None,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        if aggregation not in AGGREGATIONS:
            raise ValueError(f"aggregation must be one of {', '.join(map(repr, AGGREGATIONS))}, got {aggregation!r}")
        if not isinstance(double_q, (bool, np.bool_)):
            raise TypeError(f"double_q must be True or False, got {double_q!r}")
        if head_rewards is not None and (not isinstance(head_rewards, str) or not head_rewards):
            raise ValueError(f"head_rewards must be an info key (a non-empty str) or None, got {head_rewards!r}")
        # DQN's own constructor, but for the action spaces: DQN asserts Discrete, DecQN checks its own
        OffPolicyAlgorithm.__init__(
            self, policy, env, learning_rate, buffer_size, learning_starts, batch_size, tau, gamma, train_freq,
            gradient_steps, action_noise=None, replay_buffer_class=replay_buffer_class,
            replay_buffer_kwargs=replay_buffer_kwargs, optimize_memory_usage=optimize_memory_usage, n_steps=n_steps,
            policy_kwargs=policy_kwargs, stats_window_size=stats_window_size, tensorboard_log=tensorboard_log,
            verbose=verbose, device=device, seed=seed, sde_support=False, supported_action_spaces=None,
            support_multi_env=True,
        )
        self.exploration_initial_eps = exploration_initial_eps
        self.exploration_final_eps = exploration_final_eps
        self.exploration_fraction = exploration_fraction
        self.target_update_interval = target_update_interval
        self._n_calls = 0
        self.max_grad_norm = max_grad_norm
        self.exploration_rate = 0.0
        self.aggregation = aggregation
        self.double_q = bool(double_q)
        self.head_rewards = head_rewards
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        self._nvec, self._start = decision_heads(self.action_space)  # a clear error before anything is built
        rb = self.replay_buffer_class
        if rb is NStepReplayBuffer and self.replay_buffer_kwargs.get("n_steps") == self.n_steps:
            self.replay_buffer_class = rb = None  # a loaded model's: SB3 makes it again from n_steps, as it first did
        if self.head_rewards is not None:
            if rb not in (None, HeadRewardReplayBuffer):
                raise ValueError(f"head_rewards={self.head_rewards!r} stores transitions in HeadRewardReplayBuffer, "
                                 f"so replay_buffer_class {rb.__name__} cannot be used with it: leave it unset")
            self.replay_buffer_class = HeadRewardReplayBuffer  # n-step returns per head as well
            self.replay_buffer_kwargs = {**self.replay_buffer_kwargs, "reward_key": self.head_rewards,
                                         "n_steps": self.n_steps, "gamma": self.gamma}
            rb = None
        if self.n_steps > 1 and rb is not None and not issubclass(rb, NStepReplayBuffer):
            raise ValueError(f"n_steps={self.n_steps} takes SB3's NStepReplayBuffer, which replay_buffer_class "
                             f"{rb.__name__} is not: leave replay_buffer_class unset, or n_steps=1")
        with warnings.catch_warnings():
            # SB3 warns that a custom buffer ignores n_steps; the head-reward buffer was given it above
            warnings.filterwarnings("ignore", message="`n_steps=.*is ignored", category=UserWarning)
            super()._setup_model()

    # ------------------------------------------------------------------ acting
    def _uniform_actions(self, n_rows: int) -> NDArray:
        """``n_rows`` actions uniform over the space, from the action space's generator (one draw per head, as
        ``Discrete.sample`` draws one: with one head these are DQN's warm-up actions)."""
        draws = self.action_space.np_random.integers(0, self._nvec, size=(n_rows, len(self._nvec)))
        return (draws + self._start).astype(self.action_space.dtype)

    def _sample_action(self, learning_starts: int, action_noise: Any = None, n_envs: int = 1,
                       ) -> tuple[NDArray, NDArray]:
        if self.num_timesteps < learning_starts:  # the warm-up: uniform actions
            actions = self._uniform_actions(n_envs)
            return actions, actions
        return super()._sample_action(learning_starts, action_noise, n_envs)

    def predict(
        self,
        observation: NDArray | dict[str, NDArray],
        state: tuple[NDArray, ...] | None = None,
        episode_start: NDArray | None = None,
        deterministic: bool = False,
    ) -> tuple[NDArray, tuple[NDArray, ...] | None]:
        """The greedy choice of every head; unless ``deterministic``, each (row, head) is replaced by a uniform
        choice with probability ε (``exploration_rate``)."""
        actions, state = self.policy.predict(observation, state, episode_start, deterministic)
        if deterministic:
            return actions, state
        # numpy's global generator for the coin, as DQN: its seed is the algorithm's
        explore = np.random.rand(*actions.shape) < self.exploration_rate  # noqa: NPY002
        if explore.any():
            uniform = self._uniform_actions(int(np.prod(actions.shape[:-1]))).reshape(actions.shape)
            actions = np.where(explore, uniform, actions)
        return actions, state

    # ------------------------------------------------------------------ learning
    def aggregate(self, values: th.Tensor) -> th.Tensor:
        """Q(s, a) from the heads' values (batch, n): their mean or sum, (batch, 1)."""
        return values.mean(dim=1, keepdim=True) if self.aggregation == "mean" else values.sum(dim=1, keepdim=True)

    def target_q_values(self, replay_data: ReplayBufferSamples) -> th.Tensor:
        """r + γ^h (1 − done) · aggregate_j max_b Q_target_j(s', b), (batch, 1); γ^h is the buffer's discount when
        it gives one (n-step returns), else γ. With ``double_q`` head j's b is the online network's argmax. With
        ``head_rewards`` the heads' own targets r_j + γ^h (1 − done) max_b Q_target_j(s', b), (batch, n)."""
        discounts = replay_data.discounts if replay_data.discounts is not None else self.gamma
        with th.no_grad():
            target = self.q_net_target(replay_data.next_observations)  # (batch, n, max k)
            if self.double_q:
                best = self.q_net(replay_data.next_observations).argmax(dim=2, keepdim=True)
                next_values = target.gather(2, best).squeeze(2)
            else:
                next_values = target.max(dim=2).values
            if self.head_rewards is None:
                next_values = self.aggregate(next_values)
            return replay_data.rewards + (1 - replay_data.dones) * discounts * next_values

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        losses = []
        for _ in range(gradient_steps):
            replay_data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            target_q_values = self.target_q_values(replay_data)
            units = self.q_net.unit_values(replay_data.observations)
            chosen = self.q_net.chosen_values(units, self.q_net.choices(replay_data.actions))
            loss = F.smooth_l1_loss(chosen if self.head_rewards else self.aggregate(chosen), target_q_values)
            losses.append(loss.item())
            self.policy.optimizer.zero_grad()
            loss.backward()
            th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
            self.policy.optimizer.step()
        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/loss", np.mean(losses))

    def learn(
        self: SelfDecQN,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "DecQN",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfDecQN:
        return super().learn(total_timesteps=total_timesteps, callback=callback, log_interval=log_interval,
                             tb_log_name=tb_log_name, reset_num_timesteps=reset_num_timesteps,
                             progress_bar=progress_bar)
