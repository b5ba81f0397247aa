"""BinaryActionSearchWrapper: the search within a control step, what reaches the plant, and the rewards."""

import itertools

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from sb3_adelta.frontends.search import BinaryActionSearchWrapper


class Plant(gym.Env):
    """Records the actions it is given; reward = the step's index, so a returned reward names its plant step."""

    def __init__(self, n_vars: int = 1) -> None:
        self.observation_space = spaces.Box(-10.0, 10.0, (2,), np.float64)
        self.action_space = spaces.Box(-1.0, 3.0, (n_vars,), np.float32)
        self.applied: list[np.ndarray] = []

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.applied = []
        return np.array([0.5, -0.5]), {}

    def step(self, action):
        assert self.action_space.contains(action)
        self.applied.append(np.array(action))
        return np.array([len(self.applied), 0.0]), float(len(self.applied)), len(self.applied) >= 3, False, {}


def test_the_plant_steps_once_per_search_with_the_searched_level():
    env = BinaryActionSearchWrapper(Plant(1), resolution=8)
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs, [0.5, -0.5, 1.0, 0.0, 0.0])  # the centre, level 3.5 of 0..7 on [−1, 3]
    level = 4 / 7  # one level, in action units
    rewards, flags = [], []
    for e in (1, 0, 1):  # 3.5 + 2 − 1 + 0.5 = level 5
        obs, r, terminated, truncated, info = env.step(e)
        rewards.append(r)
        flags.append(info["plant_step"])
    assert rewards == [0.0, 0.0, 1.0] and flags == [False, False, True]
    np.testing.assert_allclose(env.unwrapped.applied[0], [-1.0 + 5 * level], rtol=1e-6)
    np.testing.assert_allclose(info["action"], env.unwrapped.applied[0])
    np.testing.assert_allclose(obs, [1.0, 0.0, 1.0, 0.0, 0.0])  # the next search starts at the centre


def test_the_candidate_and_depth_follow_the_search():
    env = BinaryActionSearchWrapper(Plant(1), resolution=8)
    env.reset(seed=0)
    level = 4 / 7
    obs, *_ = env.step(1)
    np.testing.assert_allclose(obs[2:], [-1.0 + 5.5 * level, 1 / 3, 0.0])
    obs, *_ = env.step(0)
    np.testing.assert_allclose(obs[2:], [-1.0 + 4.5 * level, 2 / 3, 0.0])


def test_two_variables_are_searched_in_order_and_every_level_is_reached():
    env = BinaryActionSearchWrapper(Plant(2), resolution=4)
    assert env.decisions_per_step == 4 and env.action_space == spaces.Discrete(2)
    grid = np.linspace(-1.0, 3.0, 4)
    reached = set()
    for path in itertools.product([0, 1], repeat=4):
        env.reset(seed=0)
        for k, e in enumerate(path):
            obs, r, terminated, truncated, info = env.step(e)
            assert info["plant_step"] == (k == 3) and not terminated
            if k == 1:  # variable 0 searched, variable 1 about to start at its centre
                np.testing.assert_allclose(obs[2:], [grid[2 * path[0] + path[1]], 1.0, 0.0, 0.5])
        expected = [grid[2 * path[0] + path[1]], grid[2 * path[2] + path[3]]]
        np.testing.assert_allclose(env.unwrapped.applied[0], expected, rtol=1e-6)
        reached.add(tuple(np.round(env.unwrapped.applied[0], 5)))
    assert len(reached) == 16  # every pair of levels, each by one path


def test_the_episode_ends_only_on_a_plant_step():
    env = BinaryActionSearchWrapper(Plant(1), resolution=4)
    env.reset(seed=0)
    ends = []
    for _ in range(6):
        _, r, terminated, truncated, info = env.step(1)
        ends.append((terminated, info["plant_step"], r))
    assert ends == [(False, False, 0.0), (False, True, 1.0), (False, False, 0.0), (False, True, 2.0),
                    (False, False, 0.0), (True, True, 3.0)]


def test_a_real_env_runs_under_the_wrapper_and_sb3_checks_it():
    from stable_baselines3.common.env_checker import check_env

    env = BinaryActionSearchWrapper(gym.make("Pendulum-v1"), resolution=16)
    check_env(env, warn=True)
    env.reset(seed=1)
    for _ in range(4 * 5):
        obs, *_ = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs)


def test_bad_envs_and_actions_are_refused():
    with pytest.raises(TypeError, match="Box action space"):
        BinaryActionSearchWrapper(gym.make("CartPole-v1"))
    with pytest.raises(ValueError, match="resolution must be a power of two"):
        BinaryActionSearchWrapper(Plant(1), resolution=12)
    env = BinaryActionSearchWrapper(Plant(1), resolution=4)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(1)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be 0 \\(decrease\\) or 1 \\(increase\\)"):
        env.step(2)


def test_continuous_samples_convert_to_the_wrappers_own_search_steps():
    from sb3_adelta.linear.transitions import Transitions

    rng = np.random.default_rng(3)
    actions = rng.uniform(-1.0, 3.0, (5, 2))
    converted = Transitions.binary_search(np.tile([0.5, -0.5], (5, 1)), actions, np.full(5, 1.0),
                                   np.tile([1.0, 0.0], (5, 1)), [False, False, True, False, False],
                                   Plant(2).action_space, resolution=8)
    assert len(converted) == 5 * 6
    grid = np.linspace(-1.0, 3.0, 8)
    for i, a in enumerate(actions):
        rows = slice(6 * i, 6 * i + 6)
        env = BinaryActionSearchWrapper(Plant(2), resolution=8)
        obs, _ = env.reset(seed=0)
        for row, e in zip(range(rows.start, rows.stop), converted.actions[rows], strict=True):
            np.testing.assert_allclose(converted.obs[row], obs)
            obs, r, _, _, info = env.step(int(e))
            np.testing.assert_allclose(converted.next_obs[row], obs)
            assert converted.rewards[row] == r
        # the search ends on the level nearest each action, and only the last decision can end the episode
        np.testing.assert_allclose(env.unwrapped.applied[0], grid[np.abs(grid[None] - a[:, None]).argmin(1)],
                                   rtol=1e-6)
        assert converted.terminated[rows].tolist() == [False] * 5 + [i == 2]


def test_conversion_refuses_actions_outside_the_box_and_bad_flags():
    from sb3_adelta.linear.transitions import Transitions

    space = Plant(1).action_space
    with pytest.raises(ValueError, match="action must be finite and lie in"):
        Transitions.binary_search([[0.0, 0.0]], [[3.5]], [0.0], [[0.0, 0.0]], [False], space, 8)
    with pytest.raises(ValueError, match="terminated must be 1 booleans"):
        Transitions.binary_search([[0.0, 0.0]], [[0.5]], [0.0], [[0.0, 0.0]], ["no"], space, 8)
