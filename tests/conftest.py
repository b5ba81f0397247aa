"""Fixtures shared by the test modules."""

from __future__ import annotations

import json
from typing import Any

import gymnasium as gym
import pytest

import sb3_adelta  # noqa: F401  (registers the ids)


@pytest.fixture(scope="session")
def fitted_lspi():
    """``fitted_lspi(env_id, n_episodes, **env_kwargs)``: (env, LSPI fitted with its mirror image), trained
    once per session for each distinct argument set (seed 0; the pendulum with the shipped ridge, the
    bicycle with its record's thesis settings). Tests must not change the model they get."""
    from sb3_adelta import LSPI
    from sb3_adelta.registration import BICYCLE, env_spec

    cache: dict[str, tuple[gym.Env, Any]] = {}

    def fit(env_id: str, n_episodes: int, **env_kwargs: Any) -> tuple[gym.Env, Any]:
        key = json.dumps([env_id, n_episodes, env_kwargs], sort_keys=True)
        if key not in cache:
            env = gym.make(env_id, **env_kwargs)
            hyper = {} if env_spec(env_id).domain == BICYCLE else {"ridge": 0.03}
            model = LSPI("LinearQPolicy", env, seed=0, symmetry="mirror", **hyper)
            cache[key] = env, model.learn(0, n_episodes=n_episodes)
        return cache[key]

    return fit
