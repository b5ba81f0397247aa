"""The registered ids: env checkers, native vector versions, kwargs pass-through, import hygiene."""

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
from sb3_adelta.envs.pendulum import PendulumEnv, PendulumVectorEnv
from sb3_adelta.registration import make_adaptive_delta_pendulum, make_discrete_pendulum

IDS = ["AdaptiveDeltaPendulum-v0", "DiscretePendulum-v0", "ContinuousPendulum-v0"]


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


@pytest.mark.parametrize("factory", [make_adaptive_delta_pendulum, make_discrete_pendulum])
def test_gymnasium_check_env_front_end(factory):
    # gym.make(id).unwrapped is the base PendulumEnv: check the action front end itself too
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
    assert isinstance(info["force"], float)


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("mode", ["vector_entry_point", None])
def test_make_vec_is_native(env_id, mode):
    venv = gym.make_vec(env_id, num_envs=8, vectorization_mode=mode)
    env = gym.make(env_id)
    assert isinstance(venv, VectorEnv) and not isinstance(venv, (SyncVectorEnv, AsyncVectorEnv))
    assert isinstance(venv.unwrapped, PendulumVectorEnv)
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
        if env_id == "ContinuousPendulum-v0":
            a = np.clip(a + rng.normal(0, 0.1, 1), -1, 1).astype(np.float32)
        vobs, vr, vterm, vtrunc, vinfo = venv.step(np.asarray(a)[None])
        if done:  # next-step autoreset: the vector env restarts this row now
            obs, _ = env.reset()
            assert (vr[0], vterm[0], vtrunc[0]) == (0.0, False, False)
        else:
            obs, r, term, trunc, info = env.step(a)
            assert (vr[0], vterm[0], vtrunc[0]) == (r, term, trunc)
            assert vinfo["force"][0] == info["force"]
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
    env = gym.make("AdaptiveDeltaPendulum-v0", resolution=16, observe=("action", "delta"), noise=0.0)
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
                        max_force=100.0, noise=0.0, action_units="newtons")
    assert venv.single_action_space.high[0] == 100.0
    venv.reset(seed=0)
    _, _, _, _, info = venv.step(np.array([[100.0], [-30.0], [0.0], [1.0]], dtype=np.float32))
    np.testing.assert_array_equal(info["force"], [100.0, -30.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="max_force"):
        gym.make("ContinuousPendulum-v0", max_force=-1.0)
    with pytest.raises(ValueError, match="noise"):
        gym.make_vec("DiscretePendulum-v0", num_envs=2, vectorization_mode="vector_entry_point", noise=-1.0)


@pytest.mark.parametrize("env_id", IDS)
def test_max_episode_steps_is_15000(env_id):
    assert gym.spec(env_id).max_episode_steps == 15000
    env = gym.make(env_id)
    assert env.spec.max_episode_steps == 15000
    limits = []
    while isinstance(env, gym.Wrapper):
        if isinstance(env, gym.wrappers.TimeLimit):
            limits.append(env._max_episode_steps)
        env = env.env
    assert limits == [15000]
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    assert venv.unwrapped.max_episode_steps == 15000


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
    env.reset(seed=0, options={"state": (0.0, 0.0)})
    # a non-zero force each step: DiscretePendulum's action 1 is 0 N, so use 2 (+F) there
    action = {"ContinuousPendulum-v0": np.array([0.5], dtype=np.float32), "DiscretePendulum-v0": 2}.get(env_id, 1)
    obs1, _, _, _, info1 = env.step(action)
    obs2, _, _, _, info2 = env.step(action)
    assert not np.shares_memory(obs1, obs2)
    for key in info1:
        assert not np.shares_memory(info1[key], info2[key]), key
    forces = [info2["force"]]
    for info in (info1, info2):  # a user editing what they were given must not change the env
        for value in info.values():
            if isinstance(value, np.ndarray):
                value[...] = 0
    forces.append(env.step(action)[4]["force"])
    assert forces[1] != 0.0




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
