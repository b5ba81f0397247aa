"""The pendulum array (``envs/pendulum_array.py``) and its ids: n independent pendulums on the pendulum's own
batched physics, each frozen once fallen, the reward the mean over pendulums, the end when all fell."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import sb3_adelta  # noqa: F401  (registers the ids)
from sb3_adelta.envs.pendulum import PendulumEnv
from sb3_adelta.envs.pendulum_array import PendulumArrayEnv, PendulumArrayVectorEnv
from sb3_adelta.evaluation.episodes import evaluate_episodes
from sb3_adelta.frontends.symmetry import Mirror, mirror_of
from sb3_adelta.linear.basis import basis_for_env, default_basis
from sb3_adelta.registration import env_spec

KNOWN_GYM_WARNINGS = [
    r".*observation space (minimum|maximum) value is -?infinity.*",
    r".*recommend using a symmetric and normalized space.*",
    r".*is different from the unwrapped version.*",
    r".*Not able to test alternative render modes.*",
]


def _forces(rng, steps, shape):
    return rng.uniform(-1.0, 1.0, size=(steps, *shape)).astype(np.float32)


def _run(env, actions, seed, options=None):
    """obs, rewards, terminated and infos of an episode under the given actions (stops at termination)."""
    obs, _ = env.reset(seed=seed, options=options)
    out = [(obs, 0.0, False, {})]
    for a in actions:
        obs, r, term, _, info = env.step(a)
        out.append((obs, r, term, info))
        if term:
            break
    return out


def test_one_pendulum_is_the_pendulum_bit_for_bit():
    rng = np.random.default_rng(1)
    for seed in range(3):
        actions = _forces(rng, 400, (1,))
        single = _run(PendulumEnv(), actions, seed)
        array = _run(PendulumArrayEnv(n=1), actions, seed)
        assert len(single) == len(array) > 10  # both fell on the same step
        for (o1, r1, t1, i1), (o2, r2, t2, i2) in zip(single, array, strict=True):
            np.testing.assert_array_equal(o1, o2)
            assert r1 == r2 and t1 == t2
            if i1:
                assert i1["force"] == i2["force"][0]
                np.testing.assert_array_equal(i1["action"], i2["action"])
                assert bool(i2["up"][0]) == (not t1)


def test_a_pendulum_does_not_depend_on_the_others_actions():
    n, j, steps = 4, 2, 300
    rng = np.random.default_rng(2)
    a = _forces(rng, steps, (n,))
    b = _forces(rng, steps, (n,))
    b[:, j] = a[:, j]  # pendulum j gets the same forces, the others different ones
    env_a, env_b = PendulumArrayEnv(n=n), PendulumArrayEnv(n=n)
    env_a.reset(seed=5)
    env_b.reset(seed=5)
    differs = False
    for t in range(steps):
        oa, _, ta, _, ia = env_a.step(a[t])
        ob, _, tb, _, ib = env_b.step(b[t])
        np.testing.assert_array_equal(oa[2 * j: 2 * j + 2], ob[2 * j: 2 * j + 2])
        assert ia["up"][j] == ib["up"][j] and ia["force"][j] == ib["force"][j]
        differs |= not np.array_equal(oa, ob)
        if ta or tb:
            break
    assert differs  # the other pendulums did move differently


def test_a_fallen_pendulum_stays_frozen_and_ignores_its_force():
    env = PendulumArrayEnv(n=3, noise=0.0, fallen="stay")
    # pendulum 0 about to fall, 1 and 2 upright at rest
    env.reset(seed=0, options={"state": [(1.55, 3.0), (0.0, 0.0), (0.0, 0.0)]})
    push = np.array([-1.0, 0.0, 0.0], dtype=np.float32)  # pushes pendulum 0 further over
    obs, r, term, _, info = env.step(push)
    assert info["up"].tolist() == [False, True, True] and not term
    frozen = obs[:2].copy()
    assert abs(frozen[0]) > np.pi / 2
    assert r == pytest.approx((-1.0 + 0.0 + 0.0) / 3)  # thesis reward: 0 at θ = 0, −1 for the fall
    for force in (1.0, -1.0, 0.5):
        obs, r, term, _, info = env.step(np.array([force, 0.0, 0.0], dtype=np.float32))
        np.testing.assert_array_equal(obs[:2], frozen)  # whatever its force
        assert info["force"][0] == 0.0 and info["action"][0] == force * 50.0
        assert r == pytest.approx(-1.0 / 3) and not term  # the fallen keep −1, the standing 0 at rest


def test_a_fallen_pendulum_starts_again_at_once_while_the_others_stand():
    env = PendulumArrayEnv(n=3, noise=0.0, init_range=0.1)
    env.reset(seed=0, options={"state": [(1.55, 3.0), (0.0, 0.0), (0.0, 0.0)]})
    twin = PendulumEnv(noise=0.0)  # what pendulum 0 does after its restart, on its own
    obs, r, term, _, info = env.step(np.array([-1.0, 0.0, 0.0], dtype=np.float32))
    assert info["up"].tolist() == [False, True, True] and not term
    assert r == pytest.approx(-1.0 / 3) and info["rewards"].tolist() == [-1.0, 0.0, 0.0]  # −1 for the fall
    assert np.all(np.abs(obs[:2]) < 0.1) and np.array_equal(obs[2:], np.zeros(4))  # a new start, within init_range
    twin.reset(options={"state": (env.plant.theta[0, 0], env.plant.theta_dot[0, 0])})  # exactly there
    for _ in range(5):  # it runs on, pushed and rewarded as the single pendulum; "up" remembers its fall
        push = np.array([0.3, 0.0, 0.0], dtype=np.float32)
        obs, r, term, _, info = env.step(push)
        tobs, tr, _, _, _ = twin.step(push[:1])
        np.testing.assert_array_equal(obs[:2], tobs)
        assert info["rewards"][0] == tr and info["force"][0] == pytest.approx(15.0) and not info["up"][0] and not term
    # the episode ends when every pendulum has fallen once; the last fall is not restarted
    env.reset(seed=1, options={"state": [(0.0, 0.0), (1.55, 3.0), (1.55, 3.0)]})
    obs, r, term, _, info = env.step(np.array([0.0, -1.0, -1.0], dtype=np.float32))
    assert info["up"].tolist() == [True, False, False] and not term
    for _ in range(1000):
        obs, r, term, _, info = env.step(np.array([1.0, 0.0, 0.0], dtype=np.float32))  # pendulum 0 pushed over
        if term:
            break
    assert term and not info["up"].any() and abs(obs[0]) > np.pi / 2  # shown fallen, as the pendulum ends
    with pytest.raises(ValueError, match="fallen must be one of 'restart', 'stay', got 'respawn'"):
        PendulumArrayEnv(fallen="respawn")


def test_reward_is_the_mean_and_the_end_comes_when_all_fell():
    env = PendulumArrayEnv(n=2, noise=0.0, fallen="stay")
    env.reset(seed=0, options={"state": [(0.3, 0.0), (0.6, 0.0)]})
    twin0, twin1 = PendulumEnv(noise=0.0), PendulumEnv(noise=0.0)  # each pendulum on its own
    twin0.reset(options={"state": (0.3, 0.0)})
    twin1.reset(options={"state": (0.6, 0.0)})
    zero = np.zeros(1, dtype=np.float32)
    done0 = done1 = False
    for _ in range(200):
        obs, r, term, _, info = env.step(np.zeros(2, dtype=np.float32))
        r0 = -1.0 if done0 else twin0.step(zero)[1]
        r1 = -1.0 if done1 else twin1.step(zero)[1]
        assert r == (r0 + r1) / 2
        assert info["rewards"].tolist() == [r0, r1]  # each pendulum's own reward, of which r is the mean
        done0 |= r0 == -1.0
        done1 |= r1 == -1.0
        assert info["up"].tolist() == [not done0, not done1]
        assert term == (done0 and done1)
        if term:
            break
    assert term and done0 and done1


@pytest.mark.parametrize("n", [1, 3, 17])
def test_single_env_rows_equal_the_vector_env(n):
    steps = 150
    rng = np.random.default_rng(n)
    # one row, noise on: the vector env draws its start and noise from the same stream as the single env
    actions = _forces(rng, steps, (1, n))
    venv, env = PendulumArrayVectorEnv(num_envs=1, n=n), PendulumArrayEnv(n=n)
    _compare_rows(venv, [env], actions, {"seed": 11}, [{"seed": 11}])
    # three rows, noise off, a start per row: each row is its own single env
    starts = rng.uniform(-0.3, 0.3, size=(3, n, 2))
    actions = _forces(rng, steps, (3, n))
    # (restarts would draw from the vector env's one generator: the rows stay down, as single envs can)
    venv = PendulumArrayVectorEnv(num_envs=3, n=n, noise=0.0, fallen="stay")
    envs = [PendulumArrayEnv(n=n, noise=0.0, fallen="stay") for _ in range(3)]
    _compare_rows(venv, envs, actions, {"options": {"state": starts}},
                  [{"options": {"state": starts[i]}} for i in range(3)])


def _compare_rows(venv, envs, actions, vector_reset, single_resets):
    """Every row of ``venv`` equals its single env, step by step, until that row's episode ends."""
    vobs, vinfo = venv.reset(**vector_reset)
    running = []
    for i, (env, reset) in enumerate(zip(envs, single_resets, strict=True)):
        obs, info = env.reset(**reset)
        np.testing.assert_array_equal(vobs[i], obs)
        np.testing.assert_array_equal(vinfo["up"][i], info["up"])
        running.append(True)
    compared = 0
    for a in actions:
        vobs, vr, vterm, _, vinfo = venv.step(a)
        for i, env in enumerate(envs):
            if not running[i]:
                continue
            obs, r, term, _, info = env.step(a[i])
            np.testing.assert_array_equal(vobs[i], obs)
            assert vr[i] == r and vterm[i] == term
            for key in ("up", "force", "action", "rewards"):
                np.testing.assert_array_equal(vinfo[key][i], info[key])
            running[i] = not term
            compared += 1
    assert compared > 30


def test_the_mirror_flips_every_pendulum_at_once():
    n, steps = 3, 200
    rng = np.random.default_rng(4)
    start = rng.uniform(-0.2, 0.2, size=(n, 2))
    actions = _forces(rng, steps, (n,))
    # fallen pendulums stay down: a restart's start is drawn, not mirrored
    env, image = PendulumArrayEnv(n=n, noise=0.0, fallen="stay"), PendulumArrayEnv(n=n, noise=0.0, fallen="stay")
    declared = Mirror.from_config(env.metadata["mirror"])
    assert declared == Mirror.from_config({"observation": {"sign": [-1.0] * 2 * n}, "action": {"sign": [-1.0] * n}})
    assert env_spec("ContinuousPendulumArray-v0").plant_mirror == Mirror.from_config(
        PendulumArrayEnv().metadata["mirror"])  # the record's, at the default n
    obs, _ = env.reset(options={"state": start})
    mobs, _ = image.reset(options={"state": -start})
    np.testing.assert_array_equal(declared.observations(obs), mobs)
    for a in actions:
        obs, r, term, _, info = env.step(a)
        mobs, mr, mterm, _, minfo = image.step(declared.actions(a))
        np.testing.assert_array_equal(declared.observations(obs), mobs)
        assert r == mr and term == mterm and np.array_equal(info["up"], minfo["up"])
        if term:
            break
    # the adaptive-delta front end derives its mirror from the plant's: every decision bit flips
    front = gym.make("AdaptiveDeltaPendulumArray-v0", n=n)
    m = mirror_of(front)
    np.testing.assert_array_equal(m.actions(np.array([[1, 0, 1]])), [[0, 1, 0]])
    assert m.observation.sign.tolist() == [-1.0] * 3 * n
    joint = mirror_of(gym.make("AdaptiveDeltaPendulumArray-v0", n=n, action_space="discrete"))
    assert joint.actions(np.arange(8)).tolist() == [7, 6, 5, 4, 3, 2, 1, 0]


def _checked(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for pattern in KNOWN_GYM_WARNINGS:
            warnings.filterwarnings("ignore", message=pattern)
        fn(*args, **kwargs)


@pytest.mark.parametrize("n,settings,space", [
    (1, {}, spaces.MultiBinary(1)),
    (3, {}, spaces.MultiBinary(3)),
    (17, {}, spaces.MultiBinary(17)),
    (3, {"action_space": "discrete"}, spaces.Discrete(8)),
    (3, {"action_space": "discrete", "decisions": "one-at-a-time"}, spaces.Discrete(6)),
])
def test_the_adaptive_delta_id_passes_the_env_checkers(n, settings, space):
    env = gym.make("AdaptiveDeltaPendulumArray-v0", n=n, **settings)
    assert env.action_space == space
    assert env.observation_space.shape == (3 * n,)  # (θ_j, θ̇_j) per pendulum, then F_1 … F_n
    env.action_space.seed(0)
    _checked(sb3_check_env, env, warn=True)
    _checked(gym_check_env, gym.make("AdaptiveDeltaPendulumArray-v0", n=n, **settings))
    obs, _ = env.reset(seed=0)
    obs, _, _, _, info = env.step(env.action_space.sample())
    assert info["action"].shape == info["up"].shape == (n,) and info["up"].all()
    np.testing.assert_array_equal(obs[2 * n:], info["action"].astype(np.float32))  # A, as the pendulum's


def test_the_continuous_id_and_its_vector_version():
    env = gym.make("ContinuousPendulumArray-v0", n=4)
    assert env.action_space == spaces.Box(-1.0, 1.0, (4,), np.float32)
    _checked(sb3_check_env, env, warn=True)
    venv = gym.make_vec("AdaptiveDeltaPendulumArray-v0", num_envs=5, n=17, vectorization_mode="vector_entry_point")
    assert isinstance(venv.unwrapped, PendulumArrayVectorEnv) and venv.single_action_space == spaces.MultiBinary(17)
    obs, _ = venv.reset(seed=0)
    obs, r, term, trunc, info = venv.step(venv.action_space.sample())
    assert obs.shape == (5, 51) and r.shape == (5,) and info["up"].shape == (5, 17)
    assert gym.make("ContinuousPendulumArray-v0").unwrapped.n == env_spec("ContinuousPendulumArray-v0").array_default


@pytest.mark.parametrize("bad", [0, -1, 2.0, True, "3", None])
def test_a_bad_n_is_refused(bad):
    for make in (lambda: PendulumArrayEnv(n=bad), lambda: PendulumArrayVectorEnv(n=bad),
                 lambda: gym.make("AdaptiveDeltaPendulumArray-v0", n=bad)):
        with pytest.raises(ValueError, match=r"n must be an integer >= 1, got"):
            make()


def test_joint_decisions_are_refused_beyond_16_pendulums():
    gym.make("AdaptiveDeltaPendulumArray-v0", n=16, action_space="discrete")  # 2**16 joint decisions: allowed
    with pytest.raises(ValueError, match="action_space='multibinary'"):
        gym.make("AdaptiveDeltaPendulumArray-v0", n=17, action_space="discrete")


def test_bad_actions_and_starts_are_refused():
    env = PendulumArrayEnv(n=3)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must have shape \(3,\)"):
        env.step(np.zeros(2, dtype=np.float32))
    with pytest.raises(ValueError, match=r"action must lie in \[-1.0, 1.0\]"):
        env.step(np.array([0.0, 2.0, 0.0], dtype=np.float32))
    with pytest.raises(ValueError, match=r"options\['state'\] must be finite .* shape \(3, 2\)"):
        env.reset(options={"state": (0.1, 0.0)})
    with pytest.raises(ValueError, match=r"theta must lie in \[-π/2, π/2\]"):
        env.reset(options={"state": [(0.1, 0.0), (2.0, 0.0), (0.0, 0.0)]})


def test_the_learners_get_the_generic_basis():
    # no thesis basis fits 2n pendulum inputs: the record names none, the learners take default_basis
    env = gym.make("AdaptiveDeltaPendulumArray-v0", n=2, action_space="discrete")
    assert env_spec("AdaptiveDeltaPendulumArray-v0").basis_name(env.observation_space) is None
    assert basis_for_env(env).config() == default_basis(env.observation_space).config()


class _BalanceFirst:
    """Balances pendulum 0 with a PD rule on its force and pushes every other pendulum over."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        theta, theta_dot = obs[:, 0::2], obs[:, 1::2]
        a = np.clip((200.0 * theta + 50.0 * theta_dot) / 50.0, -1.0, 1.0)
        a[:, 1:] = 1.0
        return a.astype(np.float32), None


def test_evaluation_reports_the_fraction_of_pendulums_up():
    venv = gym.make_vec("ContinuousPendulumArray-v0", num_envs=4, n=3, vectorization_mode="vector_entry_point")
    results = evaluate_episodes(_BalanceFirst(), venv, seed=0, horizon=300)
    np.testing.assert_array_equal(results.up_fraction, [1 / 3] * 4)  # pendulum 0 is up, 1 and 2 fell
    assert not results.success.any() and not results.crashed.any()  # success needs every pendulum up
    assert (results.balancing_steps == 300).all() and results.mean_abs_action.shape == (4, 3)
    np.testing.assert_array_equal(results.mean_abs_action[:, 1:], 50.0)  # the commanded pushes, in N
    summary = results.summary()
    assert summary["up_fraction"] == pytest.approx(1 / 3)
    assert summary["mean_abs_action"] == pytest.approx(results.mean_abs_action.mean())  # over pendulums
    assert summary.units["mean_abs_action"] == "N" and "mean_abs_action_F" not in summary
    # n = 1: the array is the pendulum, and balancing it is a success
    one = gym.make_vec("ContinuousPendulumArray-v0", num_envs=2, n=1, vectorization_mode="vector_entry_point")
    results = evaluate_episodes(_BalanceFirst(), one, seed=0, horizon=300)
    assert results.success.all() and (results.up_fraction == 1.0).all()


def test_evaluation_of_an_sb3_model_on_the_adaptive_delta_id():
    from stable_baselines3 import PPO

    venv = gym.make_vec("AdaptiveDeltaPendulumArray-v0", num_envs=3, n=4, vectorization_mode="vector_entry_point")
    model = PPO("MlpPolicy", gym.make("AdaptiveDeltaPendulumArray-v0", n=4), n_steps=64, seed=0)
    results = evaluate_episodes(model, venv, seed=1, horizon=2000)
    ended = results.balancing_steps < 2000
    assert ended.any() and (results.crashed == ended).all()  # an untrained policy drops all four
    np.testing.assert_array_equal(results.up_fraction[ended], 0.0)
    assert results.mean_abs_action.shape == (3, 4) and results.delta_histogram.shape[:2] == (3, 4)
    assert 0.0 < results.summary()["mean_abs_action"] <= 50.0


def test_the_batched_rollout_refuses_the_array():
    from sb3_adelta.evaluation.rollout import evaluate_linear_policies

    env = gym.make("AdaptiveDeltaPendulumArray-v0", action_space="discrete")
    basis = default_basis(env.observation_space)
    with pytest.raises(ValueError, match="pendulum array's ids are evaluated with evaluate_episodes"):
        evaluate_linear_policies("AdaptiveDeltaPendulumArray-v0", np.zeros((1, 4 * basis.n_features)), basis, 2,
                                 env_kwargs={"action_space": "discrete"})


def test_the_record_gives_units_and_bounds_per_pendulum():
    from sb3_adelta.experiments.plots import metric_label, metric_units

    spec = env_spec("AdaptiveDeltaPendulumArray-v0")
    assert spec.domain == "pendulum_array" and spec.horizon == 15000 and not spec.discrete
    assert spec.action_bounds(n=3, max_force=20.0) == (20.0, 20.0, 20.0)
    assert env_spec("ContinuousPendulumArray-v0").action_scales(n=2) == (50.0, 50.0)  # [-1, 1] for ±50 N
    assert spec.observation_size == 3 * spec.array_default
    assert metric_units("AdaptiveDeltaPendulumArray-v0")["mean_abs_action"] == "N"
    assert metric_label("mean_abs_action", "ContinuousPendulumArray-v0") == "mean |F| (N)"
    with pytest.raises(ValueError, match="n must be an integer >= 1"):
        spec.action_bounds(n=0)


def test_lspi_takes_the_joint_decisions_of_the_adaptive_delta_id():
    from sb3_adelta import LSPI

    with pytest.raises(TypeError, match="MultiBinary.*make the adaptive-delta env with action_space='discrete'"):
        LSPI("LinearQPolicy", gym.make("AdaptiveDeltaPendulumArray-v0"))
    model = LSPI("LinearQPolicy", gym.make("AdaptiveDeltaPendulumArray-v0", action_space="discrete"), seed=0)
    assert model.gamma == env_spec("AdaptiveDeltaPendulumArray-v0").gamma  # the record's, the pendulum's
    model.learn(0, n_episodes=10)
    assert model.policy.n_actions == 4
