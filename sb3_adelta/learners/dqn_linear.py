"""Linear Q-learning with experience replay: SB3's DQN on the thesis basis (thesis §5.1.6).

:class:`BasisFeatures` computes a :mod:`sb3_adelta.linear.basis` basis in torch, so with an empty
``net_arch`` the Q-network is Q(s, ·) = W φ(s) + b: ``DQN(LinearDQNPolicy, "AdaptiveDeltaPendulum-v0")``
is the thesis's Q-learning/ER on the same features as LSPI.
"""

from __future__ import annotations

import math
from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.dqn.policies import DQNPolicy

from sb3_adelta.linear.basis import Basis, BicycleBasis, PolynomialBasis, RBFBasis, basis_for_space, make_basis


class BasisFeatures(BaseFeaturesExtractor):
    """φ(s) of a basis, in torch (float32, like SB3's networks).

    :param basis: a Basis, a name or config (see :func:`~sb3_adelta.linear.basis.make_basis`), or None
        for the thesis basis of our envs' observation spaces and a generic default otherwise.
    """

    def __init__(self, observation_space: spaces.Box, basis: Basis | str | dict | None = None) -> None:
        resolved = basis_for_space(observation_space) if basis is None else make_basis(basis)
        if resolved.obs_dim != observation_space.shape[0]:
            raise ValueError(f"basis expects observations of size {resolved.obs_dim}, "
                             f"the space has {observation_space.shape[0]}")
        super().__init__(observation_space, features_dim=resolved.n_features)
        self.basis = resolved
        if isinstance(resolved, RBFBasis):
            self.register_buffer("mu", th.as_tensor(resolved.grid, dtype=th.float32))
            self.register_buffer("scales", th.as_tensor(resolved.scales, dtype=th.float32))
            self.register_buffer("dims", th.as_tensor(resolved.dims, dtype=th.long))
        elif isinstance(resolved, PolynomialBasis):
            self.register_buffer("pairs", th.as_tensor(resolved.pairs, dtype=th.long))
            self.register_buffer("factors", th.as_tensor(resolved.factors, dtype=th.long))
            self.register_buffer("scales", th.as_tensor(resolved.scales, dtype=th.float32))
        else:
            raise TypeError(f"no torch version of {type(resolved).__name__}")

    def forward(self, observations: th.Tensor) -> th.Tensor:
        x = observations.float()
        b = self.basis
        if isinstance(b, RBFBasis):
            z = x[:, self.dims] / self.scales
            d2 = (z.unsqueeze(1) - self.mu.unsqueeze(0)).pow(2).sum(dim=2)
            g = th.exp(-d2 / (2.0 * b.sigma2))
            return th.cat([th.ones_like(g[:, :1]), g], dim=1) if b.constant else g
        z = self._variables(x)
        powers = z[:, self.pairs[:, 0]] ** self.pairs[:, 1].to(z.dtype)
        table = th.cat([th.ones_like(z[:, :1]), powers], dim=1)
        out = table[:, self.factors[:, 0]]
        for f in range(1, self.factors.shape[1]):  # per factor slot, as the numpy version
            out = out * table[:, self.factors[:, f]]
        return out

    def _variables(self, x: th.Tensor) -> th.Tensor:
        if not isinstance(self.basis, BicycleBasis):
            return x / self.scales
        psi = x[:, 5]
        psib = th.where(psi > 0, math.pi - psi, th.where(psi < 0, -math.pi - psi, th.zeros_like(psi)))
        zero = th.zeros_like(psi)
        tau, v = (x[:, 6], x[:, 7]) if self.basis.obs_dim == 8 else (zero, zero)
        return th.stack([x[:, 0], x[:, 1], x[:, 2], x[:, 3], psi, psib, tau, v], dim=1) / self.scales


class LinearDQNPolicy(DQNPolicy):
    """DQN policy whose Q-network is linear in the basis features (empty ``net_arch``).

    Pass ``policy_kwargs=dict(basis=...)`` to choose the basis (default: the env's thesis basis), and
    ``zero_init=True`` to start from W = 0, b = 0 (as LSPI starts from w = 0): a mirror-symmetric
    start, which :class:`~sb3_adelta.learners.buffers.MirroredReplayBuffer`'s paired minibatches keep symmetric.
    """

    def __init__(self, *args: Any, basis: Basis | str | dict | None = None, zero_init: bool = False,
                 **kwargs: Any) -> None:
        kwargs.setdefault("net_arch", [])
        kwargs["features_extractor_class"] = BasisFeatures
        kwargs["features_extractor_kwargs"] = {**kwargs.get("features_extractor_kwargs", {}), "basis": basis}
        self.zero_init = bool(zero_init)
        super().__init__(*args, **kwargs)

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        if self.zero_init:  # before the optimiser's first step; the target copies the online net
            with th.no_grad():
                for p in self.q_net.parameters():
                    p.zero_()
            self.q_net_target.load_state_dict(self.q_net.state_dict())

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {**super()._get_constructor_parameters(), "zero_init": self.zero_init}
