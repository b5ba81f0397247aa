"""Batched evaluation of many linear policies: faithful to the envs, independent of the batch."""

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats

import sb3_adelta.evaluation.rollout as rollout
from sb3_adelta import LSPI
from sb3_adelta.evaluation.episodes import evaluate_episodes
from sb3_adelta.evaluation.rollout import (
    RowStreams,
    episode_keys,
    evaluate_linear_policies,
    evaluate_q_policies,
    linear_weights,
)
from sb3_adelta.learners.fqi import FQI
from sb3_adelta.learners.linear_q import LinearQPolicy

FIELDS = ["balancing_steps", "crashed", "success", "mean_abs_action", "mean_action", "mean_angle", "episode_return",
          "discounted_return", "action_tv_per_second", "switch_rate", "mean_squared_action_rate", "caps_smoothness"]
BICYCLE_FIELDS = [*FIELDS, "steps_to_goal", "closest_distance"]


def _models(env_id, sizes, **kwargs):
    """LSPI policies from small and larger sample sets: some fall quickly, some balance."""
    return [LSPI(env=env_id, seed=s, **kwargs).learn(0, n_episodes=n) for s, n in enumerate(sizes)]


def _stack(models):
    return np.stack([m.policy.weights for m in models]), models[0].policy.basis


def _with_a_random_policy(models):
    """The learned greedy policies plus one from random weights (it falls within steps)."""
    policies = [m.policy for m in models]
    first = policies[0]
    w = np.random.default_rng(0).normal(size=first.weights.shape)
    return [*policies, LinearQPolicy(first.basis, first.n_actions, w)]


@pytest.fixture(scope="module")
def pendulum_models():
    return {env_id: _models(env_id, (20, 60, 400)) for env_id in ("AdaptiveDeltaPendulum-v0", "DiscretePendulum-v0")}


@pytest.fixture(scope="module")
def bicycle_models():
    return {env_id: _models(env_id, (300, 3000), gamma=0.8) for env_id in ("AdaptiveDeltaBicycle-v0",
                                                                         "DiscreteBicycle-v0")}


@pytest.fixture(params=["per-policy blocks", "per-row weights"])
def q_path(request, monkeypatch):
    """Both ways the rollout takes Q: a BLAS product per policy block, or each row with its own weights."""
    monkeypatch.setattr(rollout, "_MIN_BLOCK", 1 if request.param == "per-policy blocks" else 10**9)
    return request.param


@pytest.mark.parametrize("env_id", ["AdaptiveDeltaPendulum-v0", "DiscretePendulum-v0"])
def test_matches_evaluate_episodes_on_the_gym_env(env_id, pendulum_models, q_path):
    # noise off and the same starts: the gym vector env and the batched rollout must agree to the bit
    policies = _with_a_random_policy(pendulum_models[env_id])
    w, basis = np.stack([p.weights for p in policies]), policies[0].basis
    starts = np.random.default_rng(3).uniform(-0.2, 0.2, size=(6, 2))
    batched = evaluate_linear_policies(env_id, w, basis, 6, horizon=800, env_kwargs={"noise": 0.0},
                                       options={"state": starts})
    ends = []
    for p, policy in enumerate(policies):
        venv = gym.make_vec(env_id, num_envs=6, noise=0.0)
        single = evaluate_episodes(policy, venv, horizon=800, options={"state": starts})
        for name in FIELDS:
            np.testing.assert_array_equal(batched.policy(p)[name], getattr(single, name), err_msg=name)
        ends.append(single.balancing_steps)
    ends = np.concatenate(ends)
    assert (ends < 800).any() and (ends == 800).any(), "the check must cover rows that drop out and rows that last"


@pytest.mark.parametrize("env_id", ["AdaptiveDeltaPendulum-v0", "DiscretePendulum-v0"])
def test_each_policy_alone_gives_the_same_episodes(env_id, pendulum_models, q_path):
    w, basis = _stack(pendulum_models[env_id])
    seeds = [11, 12, 13]
    together = evaluate_linear_policies(env_id, w, basis, 5, seed=seeds, horizon=1000)
    for p in range(3):
        alone = evaluate_linear_policies(env_id, w[p : p + 1], basis, 5, seed=seeds[p], horizon=1000)
        for name, value in together.policy(p).items():
            np.testing.assert_array_equal(value, alone.policy(0)[name], err_msg=name)
    # and a different seed is a different evaluation (noise on)
    other = evaluate_linear_policies(env_id, w[2:], basis, 5, seed=99, horizon=1000)
    assert not np.array_equal(other.mean_abs_action[0], together.mean_abs_action[2])


def test_one_seed_is_common_random_numbers(pendulum_models):
    w, basis = _stack(pendulum_models["AdaptiveDeltaPendulum-v0"])
    same = np.stack([w[2], w[2]])
    r = evaluate_linear_policies("AdaptiveDeltaPendulum-v0", same, basis, 4, seed=7, horizon=500)
    np.testing.assert_array_equal(r.mean_abs_action[0], r.mean_abs_action[1])
    assert len(np.unique(r.mean_abs_action[0])) == 4  # episodes differ among themselves


def test_finished_rows_drop_out(pendulum_models, monkeypatch, q_path):
    policies = _with_a_random_policy(pendulum_models["AdaptiveDeltaPendulum-v0"])
    w, basis = np.stack([p.weights for p in policies]), policies[0].basis
    sizes = []
    from sb3_adelta.envs import pendulum as pendulum_module  # the rollout steps the envs' PendulumPlant

    real = pendulum_module.pendulum_transition

    def recording(theta, *args):
        sizes.append(len(theta))
        return real(theta, *args)

    monkeypatch.setattr(pendulum_module, "pendulum_transition", recording)
    r = evaluate_linear_policies("AdaptiveDeltaPendulum-v0", w, basis, 4, seed=0, horizon=600)
    sizes = np.array(sizes)
    assert sizes[0] == 16 and np.all(np.diff(sizes) <= 0)
    # the batch at step t is exactly the episodes still running
    alive = (r.balancing_steps.reshape(-1)[None, :] > np.arange(len(sizes))[:, None]).sum(axis=1)
    np.testing.assert_array_equal(sizes, alive)
    assert sizes[-1] < 16


@pytest.mark.parametrize("env_id", ["AdaptiveDeltaBicycle-v0", "DiscreteBicycle-v0"])
def test_bicycle_matches_evaluate_episodes_and_alone(env_id, q_path, bicycle_models):
    models = bicycle_models[env_id]
    w, basis = _stack(models)
    batched = evaluate_linear_policies(env_id, w, basis, 2, horizon=700, env_kwargs={"noise": 0.0})
    ends = []
    for p, model in enumerate(models):
        single = evaluate_episodes(model.policy, gym.make_vec(env_id, num_envs=2, noise=0.0), horizon=700)
        for name in BICYCLE_FIELDS:
            np.testing.assert_array_equal(batched.policy(p)[name], getattr(single, name), err_msg=name)
        ends.append(single.balancing_steps)
    assert np.concatenate(ends).min() < 700
    together = evaluate_linear_policies(env_id, w, basis, 3, seed=[4, 5], horizon=400, options={"start": "random"})
    alone = evaluate_linear_policies(env_id, w[1:], basis, 3, seed=5, horizon=400, options={"start": "random"})
    for name, value in together.policy(1).items():
        np.testing.assert_array_equal(value, alone.policy(0)[name], err_msg=name)


@pytest.fixture(scope="module")
def tree_models():
    """Tree-based FQI policies on the pendulum: from 20 episodes (falls soon) and 200 (balances longer)."""
    return [FQI(env="AdaptiveDeltaPendulum-v0", regressor="extra_trees", n_estimators=5, n_iterations=8, seed=s,
                symmetry="mirror").learn(0, n_episodes=n) for s, n in enumerate((20, 200))]


def test_tree_policies_match_evaluate_episodes_and_alone(tree_models):
    env_id = "AdaptiveDeltaPendulum-v0"
    q = [m.policy.q_values for m in tree_models]
    starts = np.random.default_rng(3).uniform(-0.2, 0.2, size=(5, 2))
    batched = evaluate_q_policies(env_id, q, 5, horizon=600, env_kwargs={"noise": 0.0}, options={"state": starts})
    ends = []
    for p, model in enumerate(tree_models):
        single = evaluate_episodes(model.policy, gym.make_vec(env_id, num_envs=5, noise=0.0), horizon=600,
                                   options={"state": starts})
        for name in FIELDS:
            np.testing.assert_array_equal(batched.policy(p)[name], getattr(single, name), err_msg=name)
        ends.append(single.balancing_steps)
    ends = np.concatenate(ends)
    assert (ends < 600).any() and len(np.unique(ends)) > 1, "the check must cover rows that drop out"
    together = evaluate_q_policies(env_id, q, 3, seed=[4, 5], horizon=300)
    alone = evaluate_q_policies(env_id, q[1:], 3, seed=5, horizon=300)
    for name, value in together.policy(1).items():
        np.testing.assert_array_equal(value, alone.policy(0)[name], err_msg=name)


def test_a_linear_q_function_gives_the_linear_rollout(pendulum_models):
    # the same greedy policies through either entry point: the same episodes
    models = pendulum_models["AdaptiveDeltaPendulum-v0"]
    w, basis = _stack(models)
    linear = evaluate_linear_policies("AdaptiveDeltaPendulum-v0", w, basis, 4, seed=2, horizon=500)
    general = evaluate_q_policies("AdaptiveDeltaPendulum-v0", [m.policy.q_values for m in models], 4, seed=2,
                                  horizon=500)
    for name, value in linear.policy(2).items():
        np.testing.assert_array_equal(value, general.policy(2)[name], err_msg=name)
    assert linear.balancing_steps.min() < 500


@pytest.mark.parametrize(
    "q_functions, message",
    [
        ([], "non-empty sequence of callables"),
        ([np.zeros(3)], "non-empty sequence of callables"),
        ([lambda obs: np.zeros((len(obs), 3))], r"returned shape \(3, 3\) for 3 observations; expected \(3, 2\)"),
    ],
)
def test_bad_q_functions_are_refused(q_functions, message):
    with pytest.raises(ValueError, match=message):
        evaluate_q_policies("AdaptiveDeltaPendulum-v0", q_functions, 3, horizon=10)


def test_row_streams_are_uniform_and_independent():
    keys = episode_keys([0, 1], 500).reshape(-1)
    assert len(np.unique(keys)) == 1000
    streams = RowStreams(keys)
    a = streams.uniform(-2.0, 3.0, size=(1000, 2))
    b = streams.uniform(size=1000)
    assert a.min() >= -2.0 and a.max() < 3.0
    assert stats.kstest((a.reshape(-1) + 2.0) / 5.0, "uniform").pvalue > 1e-3
    assert stats.kstest(b, "uniform").pvalue > 1e-3
    assert abs(np.corrcoef(a[:, 0], a[:, 1])[0, 1]) < 0.1 and abs(np.corrcoef(a[:, 0], b)[0, 1]) < 0.1
    # a row's draws do not depend on the other rows
    again = RowStreams(keys[500:])
    np.testing.assert_array_equal(again.uniform(-2.0, 3.0, size=(500, 2)), a[500:])


def test_linear_weights_of_our_learners_and_linear_dqn():
    from stable_baselines3 import DQN

    from sb3_adelta.learners.dqn_linear import LinearDQNPolicy

    model = LSPI(env="DiscretePendulum-v0", seed=0).learn(0, n_episodes=30)
    basis, w, b = linear_weights(model)
    assert w.shape == (3, basis.n_features) and not b.any()
    dqn = DQN(LinearDQNPolicy, "AdaptiveDeltaPendulum-v0", seed=0, learning_starts=10).learn(50)
    basis, w, b = linear_weights(dqn)
    obs = np.array([[0.1, -0.2, 3.0]], dtype=np.float32)
    q = basis.features(obs) @ w.T + b
    import torch as th

    with th.no_grad():
        expected = dqn.q_net(th.as_tensor(obs)).numpy()
    np.testing.assert_allclose(q, expected, rtol=1e-4, atol=1e-5)
    with pytest.raises(ValueError, match="linear-Q model"):
        linear_weights(DQN("MlpPolicy", "AdaptiveDeltaPendulum-v0"))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"weights": np.zeros((2, 5))}, "weights must have shape"),
        ({"weights": np.full((1, 56), np.nan)}, "weights must be finite"),
        ({"n_episodes": 0}, "n_episodes"),
        ({"seed": -1}, "seed"),
        ({"seed": [1, 2, 3]}, "seed"),
        ({"horizon": 0}, "horizon"),
        ({"gamma": 1.5}, "gamma"),
        ({"bias": np.zeros((1, 3))}, "bias"),
        ({"env_id": "ContinuousPendulum-v0"}, "Discrete front end"),
        ({"options": {"state": np.zeros((3, 2))}}, "one start per episode"),
    ],
)
def test_bad_input_is_refused(kwargs, message):
    from sb3_adelta.linear.basis import pendulum_basis

    args = {"env_id": "AdaptiveDeltaPendulum-v0", "weights": np.zeros((1, 56)), "basis": pendulum_basis(True),
            "n_episodes": 2, **kwargs}
    with pytest.raises(ValueError, match=message):
        evaluate_linear_policies(**args)


def test_policy_summaries_name_metrics_as_the_records(pendulum_models):
    w, basis = _stack(pendulum_models["DiscretePendulum-v0"])
    summary = evaluate_linear_policies("DiscretePendulum-v0", w, basis, 3, seed=1, horizon=200).summary(2)
    assert {"success", "crashed", "action_tv_per_second"} <= set(summary)


def test_results_are_episode_results_with_a_policy_axis(pendulum_models):
    from sb3_adelta.evaluation.episodes import EpisodeResults

    w, basis = _stack(pendulum_models["DiscretePendulum-v0"])
    r = evaluate_linear_policies("DiscretePendulum-v0", w, basis, 3, seed=1, horizon=200)
    assert isinstance(r, EpisodeResults) and r.has_policy_axis and r.n_policies == 3
    assert list(r.policy(0)) == FIELDS  # a results file's record, in its order; no histograms
    assert r.summary(2)["success"] == r.success[2].mean()
