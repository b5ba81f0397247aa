"""The delta-modulated PD rule controls the real plant through the front end; evaluation; the CLI."""

import json

import gymnasium as gym
import numpy as np
import pytest

from sb3_adelta.cli import main
from sb3_adelta.evaluation.episodes import evaluate_episodes
from sb3_adelta.learners.pd_rule import DeltaPDPolicy


def test_pd_rule_balances_full_horizon_with_small_force():
    env = gym.make_vec("AdaptiveDeltaPendulum-v0", num_envs=4)  # 50 N, noise ±10 N
    results = evaluate_episodes(DeltaPDPolicy(), env, seed=3)
    np.testing.assert_array_equal(results.balancing_steps, 15000)
    assert results.success.all() and not results.crashed.any()
    # The thesis's LSPI controller reaches 2.66 N; the 3-action controller's 50 N steps give far more.
    assert results.mean_abs_action.max() < 4.0


def test_constant_small_delta_cannot_keep_up():
    # Fig. 4.1's slope overload: with Δ fixed at one level the same rule is too slow and falls.
    env = gym.make_vec("AdaptiveDeltaPendulum-v0", num_envs=4, mode="constant", initial_delta=1)
    results = evaluate_episodes(DeltaPDPolicy(), env, seed=3)
    assert results.crashed.all() and results.balancing_steps.max() < 15000


def test_evaluation_counts_only_the_first_episode_of_each_row():
    class AlwaysUp:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.ones(len(obs), dtype=np.int64), None

    env = gym.make_vec("AdaptiveDeltaPendulum-v0", num_envs=3, noise=0.0)
    results = evaluate_episodes(AlwaysUp(), env, seed=0)
    assert results.crashed.all() and not results.success.any()
    # a single env with the same start and policy falls at the same step
    single = gym.make("AdaptiveDeltaPendulum-v0", noise=0.0)
    obs, _ = single.reset(seed=0)
    steps, done = 0, False
    while not done:
        obs, _, term, trunc, _ = single.step(1)
        steps += 1
        done = term or trunc
    assert results.balancing_steps[0] == steps
    short = evaluate_episodes(DeltaPDPolicy(), gym.make_vec("AdaptiveDeltaPendulum-v0", num_envs=2), seed=0, horizon=50)
    np.testing.assert_array_equal(short.balancing_steps, 50)
    assert short.success.all()


def test_pd_policy_validates_its_input():
    with pytest.raises(ValueError, match="kp"):
        DeltaPDPolicy(kp=float("nan"))
    with pytest.raises(ValueError, match="observation"):
        DeltaPDPolicy().predict(np.zeros(2))


def test_cli_demo_prints_metrics(capsys):
    assert main(["demo", "-n", "2", "--horizon", "500", "--json", "--env-kwargs", "max_force:100", "noise:5"]) == 0
    out = capsys.readouterr().out
    assert "mean |F|" in out and "'max_force': 100" in out
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["episodes"] == 2 and summary["success"] == 1.0 and 0 < summary["mean_abs_action"] < 10


def test_cli_rejects_bad_input(capsys):
    assert main(["demo", "-n", "1", "--env-kwargs", "max_force:-5"]) == 2
    assert "max_force" in capsys.readouterr().err
    assert main(["demo", "--env-kwargs", "max_force"]) == 2
    assert "key:value" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["demo", "--env", "CartPole-v1"])


