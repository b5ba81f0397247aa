"""DeltaTrackingPolicy: a continuous policy delta-modulated through the front end, and DiscretizeAction's map."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.wrappers import DiscretizeAction

from sb3_adelta import AdaptiveDeltaWrapper
from sb3_adelta.frontends.batched import decode_decisions
from sb3_adelta.learners.tracking import DeltaTrackingPolicy, discretize_action_map


class Plant(gym.Env):
    """Observation: a constant; action: a Box of n variables on [−1, 2]."""

    def __init__(self, n_vars: int = 2) -> None:
        self.observation_space = spaces.Box(-10.0, 10.0, (3,), np.float64)
        self.action_space = spaces.Box(-1.0, 2.0, (n_vars,), np.float64)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.full(3, 0.5), {}

    def step(self, action):
        return np.full(3, 0.5), 0.0, False, False, {}


def test_tracking_follows_a_constant_target_step_for_step_as_the_controller_does():
    env = AdaptiveDeltaWrapper(Plant(2), resolution=64, initial_delta=8)
    target = np.array([1.3, -0.6])
    policy = DeltaTrackingPolicy(lambda obs: np.tile(target, (len(obs), 1)), env)
    obs, info = env.reset(seed=0)
    reference = AdaptiveDeltaWrapper(Plant(2), resolution=64, initial_delta=8).controller
    reference.reset(1)
    applied = []
    for _ in range(40):
        action, _ = policy.predict(obs)
        expected = reference.step(np.where(target > reference.A[0], 1, -1)[None])[0]
        obs, _, _, _, info = env.step(action)
        np.testing.assert_array_equal(info["action"], expected)
        applied.append(info["action"])
    late = np.array(applied[8:])
    level = 3.0 / 63  # one level of a 64-level grid on [−1, 2]
    assert np.all(np.abs(late - target) <= 8 * level)  # within Δ0 of the target once there
    # about a constant target, following the sign alone settles into Fig. 4.4's own cycle of period 4
    np.testing.assert_array_equal(late[4:], late[:-4])
    assert not np.array_equal(late[2:], late[:-2])


def test_joint_index_holds_each_variables_decision_most_significant_first():
    env = AdaptiveDeltaWrapper(Plant(3), resolution=16)
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1.0, 2.0, (50, env.observation_space.shape[0]))
    target = rng.uniform(-1.0, 2.0, (50, 3))
    actions, _ = DeltaTrackingPolicy(lambda o: target, env).predict(obs)
    expected = np.where(target > obs[:, 3:6], 1, -1)
    np.testing.assert_array_equal(decode_decisions(actions, 3, "discrete"), expected)
    binary = AdaptiveDeltaWrapper(Plant(3), resolution=16, action_space="multibinary")
    bits, _ = DeltaTrackingPolicy(lambda o: target, binary).predict(obs)
    np.testing.assert_array_equal(bits, (expected + 1) // 2)
    single, _ = DeltaTrackingPolicy(lambda o: target[:1], env).predict(obs[0])
    assert single == actions[0]


def test_tracking_reads_a_models_predict_and_maps_its_output():
    env = AdaptiveDeltaWrapper(Plant(1), resolution=16)

    class Model:
        def predict(self, obs, deterministic=True):
            assert deterministic and obs.shape == (4, 3)  # the base observation only, A left out
            return np.array([0, 1, 0, 1]), None

    obs = np.array([[0.5, 0.5, 0.5, a] for a in (0.0, 0.0, -0.9, 1.9)])
    actions, _ = DeltaTrackingPolicy(Model(), env, to_action=lambda i: np.where(i == 1, 1.5, -0.5)).predict(obs)
    np.testing.assert_array_equal(actions, [0, 1, 1, 0])


def test_discretize_action_map_is_the_wrappers_own_action_for_every_index():
    wrapped = DiscretizeAction(Plant(2), bins=(3, 5))
    to_action = discretize_action_map(gym.wrappers.TimeLimit(wrapped, 10))
    index = np.arange(15)
    np.testing.assert_allclose(to_action(index), np.stack([wrapped.action(i) for i in index]))
    with pytest.raises(ValueError, match=r"indices must lie in \[0, 15\)"):
        to_action(np.array([15]))
    with pytest.raises(ValueError, match="no DiscretizeAction"):
        discretize_action_map(Plant(2))


@pytest.mark.parametrize("settings, error", [
    ({"observe": ["delta"]}, "must observe A"),
    ({"magnitudes": [1, 4]}, "magnitudes=\\(1,\\)"),
    ({"decisions": "one-at-a-time"}, "decisions='joint'"),
])
def test_tracking_refuses_an_env_it_cannot_decide_for(settings, error):
    with pytest.raises(ValueError, match=error):
        DeltaTrackingPolicy(lambda o: o, AdaptiveDeltaWrapper(Plant(2), **settings))


def test_tracking_names_bad_arguments():
    env = AdaptiveDeltaWrapper(Plant(2))
    with pytest.raises(TypeError, match="adaptive-delta env"):
        DeltaTrackingPolicy(lambda o: o, Plant(2))
    with pytest.raises(TypeError, match="predict"):
        DeltaTrackingPolicy(3.0, env)
    policy = DeltaTrackingPolicy(lambda o: np.zeros((len(o), 3)), env)
    with pytest.raises(ValueError, match="observation must have 5 entries"):
        policy.predict(np.zeros(4))
    with pytest.raises(ValueError, match="expected 2 per observation"):
        policy.predict(np.zeros((2, 5)))


def test_track_policy_example_compares_a_saved_grid_policy_with_its_tracked_self(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    from sb3_adelta import zoo

    model, _, _ = zoo.make_model("dqn", "Pendulum-v1", zoo.resolve("dqn", "Pendulum-v1",
                                                                   "hyperparams/dqn_discretize.yml"), 0)
    model.learn(100)
    model.save(tmp_path / "grid.zip")
    script = Path(__file__).parents[1] / "examples" / "track_policy.py"
    out = subprocess.run([sys.executable, str(script), "Pendulum-v1", "--model", str(tmp_path / "grid.zip"),
                          "--wrapper", '{"resolution": 16, "initial_delta": 2}'],
                         capture_output=True, text=True, check=True).stdout.splitlines()
    assert out[0].startswith("DiscretizeAction(5) + DQN on the plant: return -")
    assert out[1].startswith("the same, delta-modulated ({'resolution': 16, 'initial_delta': 2}): return -")
    assert all("200.0 steps" in line for line in out)
