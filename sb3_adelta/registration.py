"""Registered env ids and the factories behind them.

Each domain's physics lives once in ``sb3_adelta.envs``; the adaptive-delta and k-action ids
are that physics behind an action front end from :mod:`sb3_adelta.wrappers`. All ids have
native vector versions (``gym.make_vec(id, num_envs=...)``) and pass kwargs through
``gym.make``: physics kwargs go to the env, controller kwargs (``resolution``, ``K``,
``delta_min``, ...) to the front end.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from sb3_adelta.envs._validate import is_real
from sb3_adelta.envs.bicycle import DISPLACEMENT_MAX, TORQUE_MAX, BicycleEnv, BicycleVectorEnv
from sb3_adelta.envs.pendulum import PendulumEnv, PendulumVectorEnv

from .wrappers import (
    AdaptiveDeltaVectorWrapper,
    AdaptiveDeltaWrapper,
    DiscreteActionSetVectorWrapper,
    DiscreteActionSetWrapper,
)

# kwargs that configure the adaptive-delta front end rather than the physics
CONTROLLER_KWARGS = (
    "resolution", "K", "delta_min", "delta_max", "observe", "action_space",
    "initial_action", "initial_delta", "mode",
)
PENDULUM_HORIZON = 15000  # 5 minutes at 50 Hz (thesis §5.1.5)
# Δ at the start of an episode of the registered adaptive-delta ids, in levels. With Δ0 = 32
# random-decision pendulum episodes last 42.8 steps at 50 N and 36.4 at 100 N, the thesis's
# "about 42" and "36" (§5.1.5); with Δ0 = 1 they last 46.6 and 44.8, and LSPI on the thesis
# bases then fails on both domains (measured: pendulum 2 of 8 sample sets balance at 800
# episodes against 8 of 8; bicycle, γ = 0.8, 15000 episodes: 0 of 4 against 4 of 4).
INITIAL_DELTA = 32.0
BICYCLE_HORIZON = 72000  # 12 minutes at 100 Hz (thesis §5.2.1)
# k-action sets of the bicycle, (τ, d) per action
BICYCLE_ACTIONS = {
    # LSPI's 5 actions (Lagoudakis & Parr 2003)
    "lspi5": [(-TORQUE_MAX, 0.0), (TORQUE_MAX, 0.0), (0.0, -DISPLACEMENT_MAX), (0.0, DISPLACEMENT_MAX), (0.0, 0.0)],
    # Randløv & Alstrøm's 3×3 grid, action a = 3·i + j: τ = 2(i − 1), d = 0.02(j − 1)
    "grid9": [(TORQUE_MAX * (i - 1), DISPLACEMENT_MAX * (j - 1)) for i in range(3) for j in range(3)],
}


def _split(kwargs: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    front = {k: kwargs.pop(k) for k in CONTROLLER_KWARGS if k in kwargs}
    return front, kwargs


def _pendulum_actions(n_actions: int, max_force: float) -> np.ndarray:
    if isinstance(n_actions, bool) or not isinstance(n_actions, (int, np.integer)) or n_actions < 2:
        raise ValueError(f"n_actions must be an integer >= 2, got {n_actions!r}")
    return np.linspace(-max_force, max_force, n_actions)


def _adaptive_front(kwargs: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Controller kwargs with adaptive Δ starting at 32 levels (within Δ's bounds), physics kwargs."""
    front, physics = _split(kwargs)
    numbers = [front.get(k, 1) for k in ("resolution", "delta_min", "delta_max")]
    if front.get("mode", "adaptive") == "adaptive" and front.get("initial_delta") is None \
            and all(v is None or is_real(v) for v in numbers):  # else the controller names the bad one
        top = front.get("delta_max") or float(front.get("resolution", 256))
        front["initial_delta"] = max(float(front.get("delta_min", 1.0)), min(INITIAL_DELTA, float(top)))
    return front, physics


def make_adaptive_delta_pendulum(**kwargs: Any) -> gym.Env:
    """``AdaptiveDeltaPendulum-v0``: Discrete(2) increase/decrease of F, obs (θ, θ̇, F); Δ starts at 32."""
    front, physics = _adaptive_front(kwargs)
    return AdaptiveDeltaWrapper(PendulumEnv(action_units="physical", **physics), **front)


def make_adaptive_delta_pendulum_vector(num_envs: int = 1, **kwargs: Any) -> gym.vector.VectorEnv:
    """Native vector version of ``AdaptiveDeltaPendulum-v0``."""
    front, physics = _adaptive_front(kwargs)
    return AdaptiveDeltaVectorWrapper(PendulumVectorEnv(num_envs, action_units="physical", **physics), **front)


def make_discrete_pendulum(n_actions: int = 3, max_force: float = 50.0, **kwargs: Any) -> gym.Env:
    """``DiscretePendulum-v0``: the classic actions −F, 0, +F (``n_actions`` evenly spaced)."""
    env = PendulumEnv(max_force=max_force, action_units="physical", **kwargs)
    return DiscreteActionSetWrapper(env, _pendulum_actions(n_actions, max_force))


def make_discrete_pendulum_vector(
    num_envs: int = 1, n_actions: int = 3, max_force: float = 50.0, **kwargs: Any
) -> gym.vector.VectorEnv:
    """Native vector version of ``DiscretePendulum-v0``."""
    env = PendulumVectorEnv(num_envs, max_force=max_force, action_units="physical", **kwargs)
    return DiscreteActionSetVectorWrapper(env, _pendulum_actions(n_actions, max_force))


def _bicycle_actions(actions: str) -> list[tuple[float, float]]:
    if actions not in BICYCLE_ACTIONS:
        raise ValueError(f"actions must be one of {tuple(BICYCLE_ACTIONS)}, got {actions!r}")
    return BICYCLE_ACTIONS[actions]


def make_adaptive_delta_bicycle(**kwargs: Any) -> gym.Env:
    """``AdaptiveDeltaBicycle-v0``: Discrete(4) joint increase/decrease of (τ, d), obs of 8; Δ starts at 32."""
    front, physics = _adaptive_front(kwargs)
    return AdaptiveDeltaWrapper(BicycleEnv(action_units="physical", **physics), **front)


def make_adaptive_delta_bicycle_vector(num_envs: int = 1, **kwargs: Any) -> gym.vector.VectorEnv:
    """Native vector version of ``AdaptiveDeltaBicycle-v0``."""
    front, physics = _adaptive_front(kwargs)
    return AdaptiveDeltaVectorWrapper(BicycleVectorEnv(num_envs, action_units="physical", **physics), **front)


def make_discrete_bicycle(actions: str = "lspi5", **kwargs: Any) -> gym.Env:
    """``DiscreteBicycle-v0``: LSPI's 5 actions, or ``actions="grid9"`` for Randløv's 3×3."""
    return DiscreteActionSetWrapper(BicycleEnv(action_units="physical", **kwargs), _bicycle_actions(actions))


def make_discrete_bicycle_vector(num_envs: int = 1, actions: str = "lspi5", **kwargs: Any) -> gym.vector.VectorEnv:
    """Native vector version of ``DiscreteBicycle-v0``."""
    env = BicycleVectorEnv(num_envs, action_units="physical", **kwargs)
    return DiscreteActionSetVectorWrapper(env, _bicycle_actions(actions))


_IDS: dict[str, tuple[str, str, int]] = {
    "AdaptiveDeltaPendulum-v0": (
        "sb3_adelta.registration:make_adaptive_delta_pendulum",
        "sb3_adelta.registration:make_adaptive_delta_pendulum_vector",
        PENDULUM_HORIZON,
    ),
    "DiscretePendulum-v0": (
        "sb3_adelta.registration:make_discrete_pendulum",
        "sb3_adelta.registration:make_discrete_pendulum_vector",
        PENDULUM_HORIZON,
    ),
    "ContinuousPendulum-v0": (
        "sb3_adelta.envs.pendulum:PendulumEnv",
        "sb3_adelta.envs.pendulum:PendulumVectorEnv",
        PENDULUM_HORIZON,
    ),
    "AdaptiveDeltaBicycle-v0": (
        "sb3_adelta.registration:make_adaptive_delta_bicycle",
        "sb3_adelta.registration:make_adaptive_delta_bicycle_vector",
        BICYCLE_HORIZON,
    ),
    "DiscreteBicycle-v0": (
        "sb3_adelta.registration:make_discrete_bicycle",
        "sb3_adelta.registration:make_discrete_bicycle_vector",
        BICYCLE_HORIZON,
    ),
    "ContinuousBicycle-v0": (
        "sb3_adelta.envs.bicycle:BicycleEnv",
        "sb3_adelta.envs.bicycle:BicycleVectorEnv",
        BICYCLE_HORIZON,
    ),
}
ENV_IDS = tuple(_IDS)


def register_envs() -> None:
    """Register every sb3-adelta env id with gymnasium (idempotent)."""
    for env_id, (entry_point, vector_entry_point, horizon) in _IDS.items():
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point=entry_point,
                vector_entry_point=vector_entry_point,
                max_episode_steps=horizon,
            )
