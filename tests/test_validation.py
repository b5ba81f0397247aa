"""Inputs that used to give silently wrong results: each is now refused with an error naming the
parameter, or (a state that stops being finite) ends the episode."""

import gymnasium as gym
import numpy as np
import pytest

import sb3_adelta  # noqa: F401  (registers the ids)
from sb3_adelta import FQI, LSPI, AdaptiveDelta, AdaptiveDeltaWrapper, Transitions
from sb3_adelta.control.config import MAX_RESOLUTION
from sb3_adelta.envs.pendulum import pendulum_transition


# ------------------------------------------------------------------ the controller
@pytest.mark.parametrize("resolution", [2**63, 2**33, 10**30])
def test_resolutions_beyond_exact_arithmetic_are_refused(resolution):
    with pytest.raises(ValueError, match="resolution"):
        AdaptiveDelta(-1.0, 1.0, resolution=resolution)


def test_the_largest_resolution_stays_exact_on_both_paths():
    for integer_path in (True, False):
        c = AdaptiveDelta(-1.0, 1.0, resolution=MAX_RESOLUTION, integer_path=integer_path)
        c.reset(1)
        a = [float(c.step(np.array([[1]]))[0, 0]) for _ in range(40)]  # increase: Δ doubles up to the top
        assert a[-1] == 1.0 and all(np.diff(a) >= 0), integer_path
        levels = (np.array(a) + 1.0) * (MAX_RESOLUTION - 1) / 2
        assert np.all(levels[:31] == np.rint(levels[:31]))  # every A on the grid, nothing lost to rounding


@pytest.mark.parametrize("low,high", [(-1e308, 1e308), ([], []), (np.zeros(0), np.zeros(0))])
def test_spans_that_are_not_finite_or_empty_are_refused(low, high):
    with pytest.raises(ValueError, match="low"):
        AdaptiveDelta(low, high)


def test_an_initial_action_of_the_wrong_length_is_named():
    with pytest.raises(ValueError, match="initial_action"):
        AdaptiveDelta([-1.0, -1.0], [1.0, 1.0], initial_action=[0.0, 0.0, 0.0])


# ------------------------------------------------------------------ the wrapper
def test_an_integer_box_is_refused():
    env = gym.make("Pendulum-v1")
    env.action_space = gym.spaces.Box(-2, 2, shape=(1,), dtype=np.int64)
    with pytest.raises(TypeError, match="float Box"):
        AdaptiveDeltaWrapper(env)


def test_too_many_variables_for_joint_decisions_suggest_multibinary():
    class Wide(gym.Env):
        observation_space = gym.spaces.Box(-1, 1, shape=(2,))
        action_space = gym.spaces.Box(-1, 1, shape=(64,))

    with pytest.raises(ValueError, match="multibinary"):
        AdaptiveDeltaWrapper(Wide())
    assert AdaptiveDeltaWrapper(Wide(), action_space="multibinary").action_space.n == 64


# ------------------------------------------------------------------ the envs
def test_the_largest_force_is_float32s_and_its_box_stays_finite():
    from sb3_adelta.envs.checks import FLOAT32_MAX

    env = gym.make("ContinuousPendulum-v0", max_force=FLOAT32_MAX, action_units="physical")
    assert np.all(np.isfinite(env.action_space.high)) and env.action_space.high[0] == np.float32(FLOAT32_MAX)


@pytest.mark.parametrize("env_id,state", [
    ("DiscretePendulum-v0", (0.0, 1e200)),
    ("DiscretePendulum-v0", (0.0, -101.0)),
    ("DiscreteBicycle-v0", (0.0, 1e200, 0.0, 0.0)),
    ("DiscreteBicycle-v0", (0.0, 0.0, 0.0, 500.0)),
])
def test_reset_states_beyond_a_physical_bound_are_refused(env_id, state):
    with pytest.raises(ValueError, match="rad/s"):
        gym.make(env_id).reset(options={"state": state})


@pytest.mark.parametrize("env_id,action", [
    ("ContinuousPendulum-v0", np.array([0.5 + 1e-3j])),
    ("ContinuousPendulum-v0", np.array(["0.5"])),
    ("ContinuousBicycle-v0", np.array([0.1 + 0j, 0.0])),
    ("ContinuousBicycle-v0", np.array(["0.1", "0"])),
])
@pytest.mark.parametrize("vector", [False, True])
def test_complex_or_text_actions_are_refused_not_cast(env_id, action, vector):
    """A complex action would lose its imaginary part and a string would be parsed: both are refused."""
    env = gym.make_vec(env_id, num_envs=1) if vector else gym.make(env_id)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must hold real numbers"):
        env.step(action[None] if vector else action)


@pytest.mark.parametrize("value", [(0.1 + 1j, 0.0), ("0.1", "0"), (0.1, 0.0, 0.0)])
def test_a_pendulum_state_set_by_hand_is_checked(value):
    env = gym.make("ContinuousPendulum-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="state must"):
        env.state = value
    with pytest.raises(ValueError, match="options\\['state'\\] must"):
        env.reset(options={"state": value})


@pytest.mark.parametrize("env_id", ["DiscretePendulum-v0", "AdaptiveDeltaPendulum-v0", "DiscreteBicycle-v0"])
def test_unknown_reset_options_are_refused_by_every_env(env_id):
    with pytest.raises(ValueError, match="options"):
        gym.make(env_id).reset(options={"stat": (0.1, 0.0)})  # a typo of "state"


def test_a_state_that_stops_being_finite_ends_the_episode():
    theta, theta_dot = np.array([0.1, 0.1, np.nan]), np.array([0.0, np.inf, 0.0])
    with np.errstate(invalid="ignore"):
        _, _, reward, terminated = pendulum_transition(theta, theta_dot, np.zeros(3), 0.02, 1, "thesis")
    assert terminated.tolist() == [False, True, True] and reward[1:].tolist() == [-1.0, -1.0]
    env = gym.make("DiscreteBicycle-v0")
    env.reset(seed=0)
    env.unwrapped.plant.state.omega_dot[:] = np.nan
    with np.errstate(invalid="ignore"):
        _, reward, terminated, _, _ = env.unwrapped.step(np.zeros(2, dtype=np.float32))
    assert terminated and reward == pytest.approx(-16.0)  # the thesis reward of a fall from π/15


@pytest.mark.parametrize("env_id", ["DiscretePendulum-v0", "DiscreteBicycle-v0"])
def test_native_vector_envs_need_a_reset_before_stepping(env_id):
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    with pytest.raises(gym.error.ResetNeeded):
        venv.step(np.zeros(2, dtype=np.int64))
    venv.reset(seed=0)
    venv.step(np.zeros(2, dtype=np.int64))


# ------------------------------------------------------------------ the learners
def samples(n=200, actions=None, terminated=None):
    rng = np.random.default_rng(0)
    obs = rng.uniform(-0.5, 0.5, size=(n, 2))
    return Transitions(obs, rng.integers(0, 3, n) if actions is None else actions, -np.abs(obs[:, 0]),
                       obs * 0.9, np.zeros(n, bool) if terminated is None else terminated)


@pytest.mark.parametrize("regressor", ["linear", "extra_trees"])
def test_actions_outside_the_action_space_are_refused_by_every_regressor(regressor):
    model = FQI(env="DiscretePendulum-v0", regressor=regressor, n_estimators=2, n_iterations=1)
    with pytest.raises(ValueError, match="Discrete\\(3\\)"):
        model.fit(samples(actions=np.full(200, 5)))


def test_terminated_flags_must_be_booleans():
    with pytest.raises(ValueError, match="terminated"):
        samples(terminated=np.array(["False"] * 200))
    assert samples(terminated=np.zeros(200, dtype=np.int64)).terminated.dtype == bool


@pytest.mark.parametrize("regressor", ["linear", "extra_trees"])
def test_predict_refuses_observations_of_the_wrong_size(regressor):
    cls = LSPI if regressor == "linear" else FQI
    kwargs = {} if regressor == "linear" else {"regressor": "extra_trees", "n_estimators": 2, "n_iterations": 1}
    model = cls(env="DiscretePendulum-v0", **kwargs).fit(samples())
    for bad in (np.zeros(4), np.zeros((3, 4)), np.zeros((2, 2, 2))):
        with pytest.raises(ValueError, match="shape"):
            model.predict(bad)
    assert model.predict(np.zeros(2))[0].shape == () and model.predict(np.zeros((5, 2)))[0].shape == (5,)


# ------------------------------------------------------------------ errors that name the parameter
@pytest.mark.parametrize("call, name", [
    (lambda: gym.make("AdaptiveDeltaPendulum-v0", resolution="abc"), "resolution"),
    (lambda: gym.make("AdaptiveDeltaBicycle-v0", delta_max="x"), "delta_max"),
    (lambda: gym.make("DiscretePendulum-v0").reset(options=[1]), "options must be a dict"),
    (lambda: gym.make("DiscreteBicycle-v0").reset(options="random"), "options must be a dict"),
    (lambda: LSPI(env="DiscretePendulum-v0").predict("abc"), "observation"),
    (lambda: FQI(env="DiscretePendulum-v0").fit({"obs": np.zeros((2, 2))}), "fit() needs obs, actions"),
    (lambda: LSPI.load(None), "not a readable sb3-adelta model file"),
    (lambda: LSPI(env="DiscretePendulum-v0").learn(0, n_episodes=0), "n_episodes"),
    (lambda: gym.make("AdaptiveDeltaPendulum-v0", resolution=None), "resolution must be an integer"),
    (lambda: gym.make("ContinuousPendulum-v0", max_force=1e308), "max_force must be at most 3.402823e+38 N"),
    (lambda: gym.make("AdaptiveDeltaPendulum-v0", max_force=1e39), "max_force must be at most"),
    (lambda: gym.make("AdaptiveDeltaPendulum-v0", magnitudes=range(1, 100001)), "decisions='one-at-a-time' or fewer"),
    (lambda: LSPI(env=gym.make("AdaptiveDeltaPendulum-v0", magnitudes=range(1, 100001), decisions="one-at-a-time")),
     "n_features * n_actions unknowns, at most 16384"),
])
def test_errors_name_the_parameter(call, name):
    with pytest.raises(ValueError) as info:
        call()
    assert name in str(info.value)


class _ShiftedActions(gym.Env):
    """A Discrete(3, start=-1) env: actions -1, 0, 1."""

    observation_space = gym.spaces.Box(-1.0, 1.0, shape=(2,))
    action_space = gym.spaces.Discrete(3, start=-1)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(2, np.float32), {}

    def step(self, action):
        assert self.action_space.contains(action)
        return np.zeros(2, np.float32), 0.0, False, False, {}


@pytest.mark.parametrize("algorithm", [LSPI, FQI])
def test_a_discrete_space_that_does_not_start_at_zero_is_refused(algorithm):
    """Q's columns are the actions 0 .. n - 1: a shifted Discrete would be indexed wrongly, so it is named."""
    with pytest.raises(TypeError, match="actions 0 .. n − 1"):
        algorithm(env=_ShiftedActions())
    from sb3_adelta.linear.transitions import collect_random

    with pytest.raises(TypeError, match="actions 0 .. n − 1"):
        collect_random(gym.vector.SyncVectorEnv([_ShiftedActions]), n_transitions=4)
