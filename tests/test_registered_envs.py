"""The registered ids: env checkers, native vector versions, kwargs pass-through, import hygiene.

The generic tests run for every id (pendulum and bicycle); domain-specific ones say so in their name.
"""

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from gymnasium.vector import AsyncVectorEnv, SyncVectorEnv, VectorEnv
from gymnasium.vector.utils import batch_space
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import sb3_adelta
from sb3_adelta.envs.bicycle import BicycleEnv, BicycleVectorEnv
from sb3_adelta.envs.pendulum import PendulumEnv, PendulumVectorEnv
from sb3_adelta.registration import (
    make_adaptive_delta_bicycle,
    make_adaptive_delta_pendulum,
    make_discrete_bicycle,
    make_discrete_pendulum,
)

PENDULUM_IDS = ["AdaptiveDeltaPendulum-v0", "DiscretePendulum-v0", "ContinuousPendulum-v0"]
BICYCLE_IDS = ["AdaptiveDeltaBicycle-v0", "DiscreteBicycle-v0", "ContinuousBicycle-v0"]
IDS = PENDULUM_IDS + BICYCLE_IDS
LSPI5 = [(-2.0, 0.0), (2.0, 0.0), (0.0, -0.02), (0.0, 0.02), (0.0, 0.0)]


def _is_pendulum(env_id):
    return env_id in PENDULUM_IDS


def _fixed_state(env_id):
    return (0.0, 0.0) if _is_pendulum(env_id) else (0.0, 0.0, 0.0, 0.0)


# what gymnasium's checker is expected to say about these envs (θ̇ is unbounded; the
# newtons action box of the base env is not [-1, 1]; gym.make adds wrappers); anything else fails
KNOWN_GYM_WARNINGS = [
    r".*observation space (minimum|maximum) value is -?infinity.*",
    r".*recommend using a symmetric and normalized space.*",
    r".*is different from the unwrapped version.*",
    r".*Not able to test alternative render modes.*",
]


def _checked(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for pattern in KNOWN_GYM_WARNINGS:
            warnings.filterwarnings("ignore", message=pattern)
        fn(*args, **kwargs)


def test_ids_are_registered():
    assert set(IDS) <= set(sb3_adelta.ENV_IDS)
    for env_id in IDS:
        assert env_id in gym.registry
    sb3_adelta.register_envs()  # idempotent
    assert all(env_id in gym.registry for env_id in IDS)


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env_unwrapped(env_id):
    _checked(gym_check_env, gym.make(env_id).unwrapped)


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env_made(env_id):
    _checked(gym_check_env, gym.make(env_id))


@pytest.mark.parametrize(
    "factory",
    [make_adaptive_delta_pendulum, make_discrete_pendulum, make_adaptive_delta_bicycle, make_discrete_bicycle],
)
def test_gymnasium_check_env_front_end(factory):
    # gym.make(id).unwrapped is the base physics env: check the action front end itself too
    _checked(gym_check_env, factory())


@pytest.mark.parametrize("env_id", IDS)
def test_spec_remakes_the_env(env_id):
    env = gym.make(env_id, noise=0.0)
    again = gym.make(env.spec)
    assert again.observation_space == env.observation_space and again.action_space == env.action_space
    assert gym.spec(env_id).to_json() and env.spec.to_json()


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env(env_id):
    env = gym.make(env_id)
    env.action_space.seed(0)  # check_env samples actions: keep the run reproducible
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(env, warn=True)


@pytest.mark.parametrize("env_id", IDS)
def test_step_returns_python_scalars(env_id):
    env = gym.make(env_id)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs) and isinstance(info, dict)
    obs, r, term, trunc, info = env.step(env.action_space.sample())
    assert type(r) is float and type(term) is bool and type(trunc) is bool
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    if _is_pendulum(env_id):
        assert isinstance(info["force"], float)
    else:
        assert type(info["distance"]) is float and type(info["closest_distance"]) is float
        assert type(info["is_success"]) is bool and type(info["success_step"]) is int and type(info["fell"]) is bool


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("mode", ["vector_entry_point", None])
def test_make_vec_is_native(env_id, mode):
    venv = gym.make_vec(env_id, num_envs=8, vectorization_mode=mode)
    env = gym.make(env_id)
    assert isinstance(venv, VectorEnv) and not isinstance(venv, (SyncVectorEnv, AsyncVectorEnv))
    assert isinstance(venv.unwrapped, PendulumVectorEnv if _is_pendulum(env_id) else BicycleVectorEnv)
    assert venv.num_envs == 8
    assert venv.single_observation_space == env.observation_space
    assert venv.single_action_space == env.action_space
    assert venv.observation_space == batch_space(env.observation_space, 8)
    assert venv.action_space == batch_space(env.action_space, 8)
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (8, *env.observation_space.shape) and venv.observation_space.contains(obs)
    obs, r, term, trunc, info = venv.step(venv.action_space.sample())
    assert obs.shape == (8, *env.observation_space.shape) and r.shape == term.shape == trunc.shape == (8,)
    assert term.dtype == np.bool_ and trunc.dtype == np.bool_


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.filterwarnings("ignore:.*share an object")  # DiscretePendulum: see test_returned_data_is_not_reused
def test_make_vec_one_row_equals_make(env_id):
    env = gym.make(env_id, max_episode_steps=40)
    venv = gym.make_vec(env_id, num_envs=1, vectorization_mode="vector_entry_point", max_episode_steps=40)
    obs, info = env.reset(seed=5)
    vobs, vinfo = venv.reset(seed=5)
    np.testing.assert_array_equal(vobs[0], obs)
    rng = np.random.default_rng(5)
    env.action_space.seed(5)
    done, n_done = False, 0
    for _ in range(300):
        a = env.action_space.sample()
        if env_id.startswith("Continuous"):
            a = np.clip(a + rng.normal(0, 0.1, a.shape), -1, 1).astype(np.float32)
        vobs, vr, vterm, vtrunc, vinfo = venv.step(np.asarray(a)[None])
        if done:  # next-step autoreset: the vector env restarts this row now
            obs, _ = env.reset()
            assert (vr[0], vterm[0], vtrunc[0]) == (0.0, False, False)
        else:
            obs, r, term, trunc, info = env.step(a)
            assert (vr[0], vterm[0], vtrunc[0]) == (r, term, trunc)
            if _is_pendulum(env_id):
                assert vinfo["force"][0] == info["force"]
            else:
                assert vinfo["distance"][0] == info["distance"] and vinfo["fell"][0] == info["fell"]
                np.testing.assert_array_equal(vinfo["front_tyre"][0], info["front_tyre"])
            n_done += term or trunc
        np.testing.assert_array_equal(vobs[0], obs)
        done = bool(vterm[0] or vtrunc[0])
    assert n_done >= 2


def test_kwargs_pass_through_adaptive_delta():
    env = gym.make("AdaptiveDeltaPendulum-v0", max_force=100.0, noise=0.0)
    assert env.observation_space.shape == (3,)
    assert (env.observation_space.low[2], env.observation_space.high[2]) == (-100.0, 100.0)
    assert env.action_space == gym.spaces.Discrete(2)
    env.reset(seed=0)
    _, _, _, _, info = env.step(1)
    assert info["force"] == pytest.approx(float(info["action"][0]))  # noise=0 reached the physics
    venv = gym.make_vec("AdaptiveDeltaPendulum-v0", num_envs=8, vectorization_mode="vector_entry_point",
                        max_force=100.0)
    assert (venv.single_observation_space.low[2], venv.single_observation_space.high[2]) == (-100.0, 100.0)
    assert venv.unwrapped.config.max_force == 100.0

    default = gym.make("AdaptiveDeltaPendulum-v0")
    assert (default.observation_space.low[2], default.observation_space.high[2]) == (-50.0, 50.0)
    # controller kwargs go to the front end: R = 16 levels over ±50 N, start at level 8
    env = gym.make(
        "AdaptiveDeltaPendulum-v0", resolution=16, observe=("action", "delta"), noise=0.0, initial_delta=1.0
    )
    assert env.observation_space.shape == (4,)
    env.reset(seed=0)
    _, _, _, _, info = env.step(1)
    assert info["action"][0] == pytest.approx(-50.0 + 9 * 100.0 / 15, abs=1e-5)


def test_kwargs_pass_through_discrete_and_actions():
    env = gym.make("DiscretePendulum-v0", max_force=100.0, noise=0.0)
    assert env.action_space == gym.spaces.Discrete(3)
    env.reset(seed=0)
    applied = []
    for a in range(3):
        _, _, _, _, info = env.step(a)
        applied.append(float(info["action"][0]))
        assert info["force"] == applied[-1]  # noise=0 reached the physics too
    assert applied == [-100.0, 0.0, 100.0]
    with pytest.raises(ValueError):
        env.step(3)

    default = gym.make("DiscretePendulum-v0", noise=0.0)
    assert default.action_space == gym.spaces.Discrete(3)
    default.reset(seed=0)
    assert [float(default.step(a)[4]["action"][0]) for a in range(3)] == [-50.0, 0.0, 50.0]

    venv = gym.make_vec("DiscretePendulum-v0", num_envs=3, vectorization_mode="vector_entry_point",
                        max_force=100.0, noise=0.0)
    assert venv.single_action_space == gym.spaces.Discrete(3)
    venv.reset(seed=0)
    _, _, _, _, info = venv.step(np.array([0, 1, 2]))
    np.testing.assert_array_equal(info["action"][:, 0], [-100.0, 0.0, 100.0])
    np.testing.assert_array_equal(info["force"], [-100.0, 0.0, 100.0])


def test_kwargs_pass_through_continuous():
    env = gym.make("ContinuousPendulum-v0", max_force=100.0, noise=0.0, reward="lspi")
    env.reset(seed=0, options={"state": (0.05, 0.0)})
    _, r, _, _, info = env.step(np.array([1.0], dtype=np.float32))
    assert info["force"] == 100.0 and r == 0.0
    venv = gym.make_vec("ContinuousPendulum-v0", num_envs=4, vectorization_mode="vector_entry_point",
                        max_force=100.0, noise=0.0, action_units="physical")
    assert venv.single_action_space.high[0] == 100.0
    venv.reset(seed=0)
    _, _, _, _, info = venv.step(np.array([[100.0], [-30.0], [0.0], [1.0]], dtype=np.float32))
    np.testing.assert_array_equal(info["force"], [100.0, -30.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="max_force"):
        gym.make("ContinuousPendulum-v0", max_force=-1.0)
    with pytest.raises(ValueError, match="noise"):
        gym.make_vec("DiscretePendulum-v0", num_envs=2, vectorization_mode="vector_entry_point", noise=-1.0)


def _check_horizon(env_id, horizon):
    assert gym.spec(env_id).max_episode_steps == horizon
    env = gym.make(env_id)
    assert env.spec.max_episode_steps == horizon
    limits = []
    while isinstance(env, gym.Wrapper):
        if isinstance(env, gym.wrappers.TimeLimit):
            limits.append(env._max_episode_steps)
        env = env.env
    assert limits == [horizon]
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    assert venv.unwrapped.max_episode_steps == horizon


@pytest.mark.parametrize("env_id", PENDULUM_IDS)
def test_max_episode_steps_is_15000(env_id):
    _check_horizon(env_id, 15000)


@pytest.mark.parametrize("env_id", BICYCLE_IDS)
def test_bicycle_max_episode_steps_is_72000(env_id):
    _check_horizon(env_id, 72000)


def _run_fresh(code):
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_make_with_module_prefix_in_fresh_process():
    out = _run_fresh(
        "import sys, gymnasium as gym\n"
        "assert 'sb3_adelta' not in sys.modules\n"
        "env = gym.make('sb3_adelta:AdaptiveDeltaPendulum-v0')\n"
        "obs, _ = env.reset(seed=0)\n"
        "print(env.action_space, obs.shape, env.spec.max_episode_steps)\n"
    )
    assert out.split() == ["Discrete(2)", "(3,)", "15000"]


def test_imports_do_not_load_torch():
    out = _run_fresh(
        "import sys\n"
        "import sb3_adelta.envs\n"
        "assert 'torch' not in sys.modules, 'import sb3_adelta.envs loaded torch'\n"
        "import sb3_adelta\n"
        "assert 'torch' not in sys.modules, 'import sb3_adelta loaded torch'\n"
        "import gymnasium as gym\n"
        "for env_id in sb3_adelta.ENV_IDS:\n"
        "    env = gym.make(env_id)\n"
        "    env.reset(seed=0)\n"
        "    env.step(env.action_space.sample())\n"
        "    gym.make_vec(env_id, num_envs=2, vectorization_mode='vector_entry_point').reset(seed=0)\n"
        "assert 'torch' not in sys.modules, 'making the envs loaded torch'\n"
        "print('ok')\n"
    )
    assert out.strip() == "ok"


def test_discrete_pendulum_actions():
    env = gym.make("DiscretePendulum-v0")
    assert env.action_space == gym.spaces.Discrete(3)
    assert isinstance(env.unwrapped, PendulumEnv)
    env.reset(seed=1)
    seen = {}
    for a in [0, 1, 2, 2, 1, 0]:
        _, _, term, _, info = env.step(a)
        seen.setdefault(a, set()).add(float(info["action"][0]))
        assert abs(info["force"] - float(info["action"][0])) <= 10.0  # the default ±10 N noise
        if term:
            env.reset()
    assert seen == {0: {-50.0}, 1: {0.0}, 2: {50.0}}


@pytest.mark.parametrize("env_id", IDS)
def test_returned_data_is_not_reused(env_id):
    env = gym.make(env_id, noise=0.0, disable_env_checker=True)
    twin = gym.make(env_id, noise=0.0, disable_env_checker=True)  # left alone: the reference
    for e in (env, twin):
        e.reset(seed=0, options={"state": _fixed_state(env_id)})
    # a non-zero control each step: DiscretePendulum's action 1 is 0 N, so use 2 (+F) there
    action = {
        "ContinuousPendulum-v0": np.array([0.5], dtype=np.float32),
        "ContinuousBicycle-v0": np.array([0.5, 0.5], dtype=np.float32),
        "DiscretePendulum-v0": 2,
    }.get(env_id, 1)
    obs1, _, _, _, info1 = env.step(action)
    obs2, _, _, _, info2 = env.step(action)
    twin.step(action)
    twin.step(action)
    assert not np.shares_memory(obs1, obs2)
    for key in info1:
        assert not np.shares_memory(info1[key], info2[key]), key
    if _is_pendulum(env_id):
        forces = [info2["force"]]
    for info in (info1, info2):  # a user editing what they were given must not change the env
        for value in info.values():
            if isinstance(value, np.ndarray):
                value[...] = 0
    if _is_pendulum(env_id):
        forces.append(env.step(action)[4]["force"])
        assert forces[1] != 0.0
    else:
        obs1[...] = 0
        obs2[...] = 0
        obs3, r3, _, _, info3 = env.step(action)
        want_obs, want_r, _, _, want_info = twin.step(action)
        np.testing.assert_array_equal(obs3, want_obs)
        assert r3 == want_r and info3["distance"] == want_info["distance"]
        np.testing.assert_array_equal(info3["front_tyre"], want_info["front_tyre"])
        np.testing.assert_array_equal(info3["back_tyre"], want_info["back_tyre"])
        assert info3["front_tyre"][1] > 1.11  # rode on from where it was


@pytest.mark.parametrize("env_id", IDS)
def test_vector_returned_data_is_not_reused(env_id):
    venv = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    actions = venv.action_space.sample()
    obs1, _, _, _, info1 = venv.step(actions)
    obs2, _, _, _, info2 = venv.step(actions)
    assert not np.shares_memory(obs1, obs2)
    for key in info1:
        assert not np.shares_memory(info1[key], info2[key]), key


# --------------------------------------------------------------------------- bicycle ids


def _reference_step(tau_d):
    """The physics stepped directly with (τ, d): what a front end must have passed on."""
    ref = BicycleEnv(noise=0.0, action_units="physical")
    ref.reset()
    obs, r, *_ = ref.step(np.asarray(tau_d, dtype=np.float32))
    return obs, r


def test_adaptive_delta_bicycle_spaces_and_decision_bits():
    env = gym.make("AdaptiveDeltaBicycle-v0", noise=0.0)
    assert env.action_space == gym.spaces.Discrete(4)
    assert env.observation_space.shape == (8,) and env.observation_space.dtype == np.float32
    np.testing.assert_array_equal(env.observation_space.low[6:], np.float32([-2.0, -0.02]))
    np.testing.assert_array_equal(env.observation_space.high[6:], np.float32([2.0, 0.02]))
    assert isinstance(env.unwrapped, BicycleEnv) and env.unwrapped.config.action_units == "physical"
    low, unit = np.array([-2.0, -0.02]), np.array([4.0, 0.04]) / 255  # 256 levels per variable

    # Discrete(4) index, bits most significant first (τ, then d), bit 1 = increase
    for decision, signs in {0: (-1, -1), 1: (-1, 1), 2: (1, -1), 3: (1, 1)}.items():
        obs, info = env.reset(seed=0)
        a0 = low + 128 * unit  # level R // 2
        np.testing.assert_allclose(obs[6:], a0, rtol=1e-6)
        assert np.array_equal(info["delta"], [32.0, 32.0])  # the registered ids start Δ at 32 levels
        obs, r, term, trunc, info = env.step(decision)
        want = low + (128 + 32 * np.array(signs)) * unit
        np.testing.assert_allclose(info["action"], want, rtol=1e-6)
        np.testing.assert_array_equal(obs[6:], np.float32(info["action"]))
        if decision == 2:  # (+τ, −d)
            assert obs[6] > a0[0] and obs[7] < a0[1]
        ref_obs, ref_r = _reference_step(info["action"])
        np.testing.assert_array_equal(obs[:6], ref_obs)  # the physics received exactly (τ, d)
        assert r == ref_r and not term and not trunc

    # A stays inside [−2, 2] × [−0.02, 0.02]: pushing up saturates at the top of the range
    env.reset(seed=0)
    for _ in range(12):
        obs, _, term, _, info = env.step(3)
        assert env.observation_space.contains(obs)
        assert np.all(np.abs(info["action"]) <= [2.0, 0.02])
    np.testing.assert_array_equal(obs[6:], np.float32([2.0, 0.02]))


def test_discrete_bicycle_default_is_lspi5():
    env = gym.make("DiscreteBicycle-v0", noise=0.0)
    assert env.action_space == gym.spaces.Discrete(5)
    assert env.observation_space.shape == (6,) and isinstance(env.unwrapped, BicycleEnv)
    for a, tau_d in enumerate(LSPI5):
        env.reset(seed=0)
        obs, r, _, _, info = env.step(a)
        np.testing.assert_array_equal(info["action"], np.float32(tau_d))
        ref_obs, ref_r = _reference_step(tau_d)
        np.testing.assert_array_equal(obs, ref_obs)
        assert r == ref_r
    with pytest.raises(ValueError):
        env.step(5)


def test_discrete_bicycle_grid9():
    grid = [(2.0 * (i - 1), 0.02 * (j - 1)) for i in range(3) for j in range(3)]  # a = 3i + j
    env = gym.make("DiscreteBicycle-v0", actions="grid9", noise=0.0)
    assert env.action_space == gym.spaces.Discrete(9)
    for a, tau_d in enumerate(grid):
        env.reset(seed=0)
        obs, r, _, _, info = env.step(a)
        np.testing.assert_array_equal(info["action"], np.float32(tau_d))
        np.testing.assert_array_equal(obs, _reference_step(tau_d)[0])
    assert env.step(7)[4]["action"].tolist() == [2.0, 0.0]  # i = 2, j = 1: full right torque, no lean

    venv = gym.make_vec("DiscreteBicycle-v0", num_envs=9, vectorization_mode="vector_entry_point",
                        actions="grid9", noise=0.0)
    assert venv.single_action_space == gym.spaces.Discrete(9)
    venv.reset(seed=0)
    obs, _, _, _, info = venv.step(np.arange(9))
    np.testing.assert_array_equal(info["action"], np.float32(grid))
    ref = BicycleVectorEnv(num_envs=9, noise=0.0, action_units="physical")
    ref.reset(seed=0)
    np.testing.assert_array_equal(obs, ref.step(np.float32(grid))[0])


@pytest.mark.parametrize("actions", ["grid", "LSPI5", 5, None])
def test_discrete_bicycle_bad_actions_raise(actions):
    with pytest.raises(ValueError, match="actions"):
        gym.make("DiscreteBicycle-v0", actions=actions)
    with pytest.raises(ValueError, match="actions"):
        gym.make_vec("DiscreteBicycle-v0", num_envs=2, vectorization_mode="vector_entry_point", actions=actions)


@pytest.mark.parametrize("env_id", BICYCLE_IDS)
def test_bicycle_kwargs_pass_through(env_id):
    default = gym.make(env_id).unwrapped.config
    assert (default.noise, default.reward, default.terminate_at_goal) == (0.02, "thesis", False)
    kwargs = dict(noise=0.005, reward="lspi", terminate_at_goal=True)
    env = gym.make(env_id, **kwargs)
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", **kwargs)
    for cfg in (env.unwrapped.config, venv.unwrapped.config):
        assert (cfg.noise, cfg.reward, cfg.terminate_at_goal) == (0.005, "lspi", True)
    with pytest.raises(ValueError, match="reward"):
        gym.make(env_id, reward="foo")
    with pytest.raises(ValueError, match="noise"):
        gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", noise=-1.0)
    # noise=0 reached the physics: two seeds give the same trajectory
    runs = []
    for seed in (0, 1):
        e = gym.make(env_id, noise=0.0)
        e.reset(seed=seed)
        e.action_space.seed(0)
        runs.append([e.step(e.action_space.sample())[0] for _ in range(10)])
    np.testing.assert_array_equal(runs[0], runs[1])


def test_continuous_bicycle_units_pass_through():
    env = gym.make("ContinuousBicycle-v0", action_units="physical", noise=0.0)
    np.testing.assert_array_equal(env.action_space.high, np.float32([2.0, 0.02]))
    venv = gym.make_vec("ContinuousBicycle-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        action_units="physical")
    np.testing.assert_array_equal(venv.single_action_space.high, np.float32([2.0, 0.02]))
    default = gym.make("ContinuousBicycle-v0", noise=0.0)
    np.testing.assert_array_equal(default.action_space.high, [1.0, 1.0])
    env.reset(seed=0)
    default.reset(seed=0)
    # the normalized box scales to the physical one: 0.5 ↔ (1 N·m, 0.01 m)
    a = env.step(np.float32([1.0, 0.01]))[0]
    b = default.step(np.float32([0.5, 0.5]))[0]
    np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-7)


def test_adaptive_delta_bicycle_controller_kwargs_go_to_the_front_end():
    env = gym.make(
        "AdaptiveDeltaBicycle-v0", resolution=16, observe=("action", "delta"), noise=0.0, initial_delta=1.0
    )
    assert env.observation_space.shape == (10,)
    env.reset(seed=0)
    _, _, _, _, info = env.step(3)
    want = [-2.0 + 9 * 4.0 / 15, -0.02 + 9 * 0.04 / 15]  # level 8 + 1 of 16
    np.testing.assert_allclose(info["action"], want, rtol=1e-6)
    assert env.unwrapped.config.noise == 0.0  # physics kwargs still reach the env
    venv = gym.make_vec("AdaptiveDeltaBicycle-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        resolution=16, observe=("action", "delta"), noise=0.0, initial_delta=1.0)
    assert venv.single_observation_space.shape == (10,) and venv.single_action_space == gym.spaces.Discrete(4)
    venv.reset(seed=0)
    _, _, _, _, info = venv.step(np.array([3, 0]))
    np.testing.assert_allclose(info["action"], [want, [-2.0 + 7 * 4.0 / 15, -0.02 + 7 * 0.04 / 15]], rtol=1e-6)
    assert venv.unwrapped.config.noise == 0.0


def test_pendulum_delta_starts_at_32_levels_and_random_episodes_match_the_thesis():
    from sb3_adelta.linear.transitions import collect_random

    env = gym.make("AdaptiveDeltaPendulum-v0")
    _, info = env.reset(seed=0)
    assert info["delta"][0] == 32.0
    # the id's Δ0 is set once, in its record: never clipped into other bounds, kept by constant mode
    with pytest.raises(ValueError, match=r"initial_delta must lie in \[delta_min, delta_max\] = \[1.0, 8.0\]"):
        gym.make("AdaptiveDeltaPendulum-v0", delta_max=8.0)
    assert gym.make("AdaptiveDeltaPendulum-v0", delta_max=8.0, initial_delta=8.0).reset(seed=0)[1]["delta"][0] == 8.0
    assert gym.make("AdaptiveDeltaPendulum-v0", mode="constant").reset(seed=0)[1]["delta"][0] == 32.0
    # thesis §5.1.5: random episodes last about 42 steps at 50 N and 36 at 100 N
    for max_force, thesis in ((50.0, 42.0), (100.0, 36.0)):
        venv = gym.make_vec("AdaptiveDeltaPendulum-v0", num_envs=64, max_force=max_force)
        samples = collect_random(venv, n_episodes=2000, seed=0)
        assert abs(len(samples) / 2000 - thesis) < 1.5
