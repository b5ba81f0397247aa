"""Thesis results. §5.1.2/§5.1.5 on AdaptiveDeltaPendulum-v0 (50 N, noise ±10 N): LSPI from 1000 random
episodes on the thesis basis balances, with a mean |F| far below the 3-action controller's;
§5.2.1: LSPI balances the bicycle."""

import gymnasium as gym
import numpy as np
import pytest

from sb3_adelta import LSPI
from sb3_adelta.evaluation.episodes import evaluate_episodes


def _train_and_evaluate(env_id, seed, episodes, horizon, n_eval):
    model = LSPI(env=env_id, seed=seed).learn(0, n_episodes=episodes)
    results = evaluate_episodes(model, gym.make_vec(env_id, num_envs=n_eval), seed=1000 + seed, horizon=horizon)
    return results.success.mean(), results.mean_abs_action.mean()


def _compare(seeds, horizon, n_eval):
    adelta = np.array([_train_and_evaluate("AdaptiveDeltaPendulum-v0", s, 1000, horizon, n_eval) for s in seeds])
    three = np.array([_train_and_evaluate("DiscretePendulum-v0", s, 1000, horizon, n_eval) for s in seeds])
    return adelta, three


def test_lspi_adaptive_delta_balances_with_far_less_force_than_three_actions():
    adelta, three = _compare(seeds=(0, 1, 2), horizon=3000, n_eval=20)
    assert adelta[:, 0].min() >= 0.9  # every sample set: (nearly) every test episode balances 3000 steps
    assert three[:, 0].min() >= 0.9
    # thesis: 2.66 N against 8.44 N; measured over 10 seeds here: 4.3 N against 8.2 N
    assert adelta[:, 1].mean() < 0.7 * three[:, 1].mean()


@pytest.mark.slow
def test_lspi_adaptive_delta_full_horizon():
    adelta, three = _compare(seeds=tuple(range(5)), horizon=15000, n_eval=50)
    assert adelta[:, 0].mean() >= 0.95
    assert adelta[:, 1].mean() < 0.7 * three[:, 1].mean()


@pytest.mark.parametrize("seed", [1])
def test_lspi_adaptive_delta_bicycle_balances(seed):
    # thesis §5.2.1 setting: 15000 random 15-step episodes from LSPI's random starts (the bicycle
    # ids' collection defaults), the 29-term basis; γ = 0.8 as Lagoudakis & Parr's bicycle
    model = LSPI(env="AdaptiveDeltaBicycle-v0", seed=seed, gamma=0.8).learn(0, n_episodes=15000)
    assert model.num_timesteps == 15000 * 15
    results = evaluate_episodes(model, gym.make_vec("AdaptiveDeltaBicycle-v0", num_envs=10), seed=10 + seed,
                                horizon=3000)
    # on the bicycle "success" means reaching the goal (not in 3000 steps); here: balancing
    assert (results.balancing_steps == 3000).mean() >= 0.9 and results.crashed.mean() <= 0.1


@pytest.mark.slow
def test_the_python_apis_own_defaults_ride_the_bicycle_to_the_goal():
    # LSPI(env=<id>) is the thesis's setting: γ = 0.8, the 29-term basis and the 15-step random-start
    # collection come from the id's record (measured: 6 of 6 sample sets, every test ride at the goal)
    from sb3_adelta.evaluation.rollout import evaluate_linear_policies, linear_weights

    env_id = "AdaptiveDeltaBicycle-v0"
    trained = [linear_weights(LSPI(env=env_id, symmetry="mirror", seed=s).learn(0, n_episodes=15000)) for s in range(6)]
    weights, bias = np.stack([w for _, w, _ in trained]), np.stack([b for _, _, b in trained])
    results = evaluate_linear_policies(env_id, weights, trained[0][0], 6, bias=bias, seed=list(range(100, 106)))
    assert results.success.mean() >= 0.95
