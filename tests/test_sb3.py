"""SB3 algorithms run on the registered ids as they are (DQN on adaptive delta, SAC on continuous)."""

import gymnasium as gym
import numpy as np
from stable_baselines3 import DQN, SAC
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

import sb3_adelta  # noqa: F401  (registers the ids)


def test_dqn_learns_on_adaptive_delta_pendulum_by_id():
    model = DQN("MlpPolicy", "AdaptiveDeltaPendulum-v0", learning_starts=50, buffer_size=1000, seed=0)
    model.learn(300)
    action, _ = model.predict(np.zeros(3, dtype=np.float32), deterministic=True)
    assert model.action_space == gym.spaces.Discrete(2) and int(action) in (0, 1)
    mean, _ = evaluate_policy(model, make_vec_env("AdaptiveDeltaPendulum-v0", n_envs=2), n_eval_episodes=2)
    assert -1.0 * 15000 <= mean <= 0.0


def test_sac_runs_on_continuous_pendulum():
    model = SAC("MlpPolicy", "ContinuousPendulum-v0", learning_starts=50, buffer_size=1000, seed=0)
    model.learn(120)
    action, _ = model.predict(np.zeros(2, dtype=np.float32), deterministic=True)
    assert action.shape == (1,) and -1.0 <= action[0] <= 1.0


def test_same_seed_same_dqn_rollout():
    def rollout():
        env = gym.make("AdaptiveDeltaPendulum-v0")
        model = DQN("MlpPolicy", env, learning_starts=10, seed=1)
        model.learn(60)
        obs, _ = env.reset(seed=5)
        out = []
        for _ in range(30):
            obs, *_ = env.step(int(model.predict(obs, deterministic=True)[0]))
            out.append(obs)
        return np.array(out)

    np.testing.assert_array_equal(rollout(), rollout())
