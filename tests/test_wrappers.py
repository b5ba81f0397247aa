"""The adaptive-delta and k-action front ends on third-party and hand-made envs."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from sb3_adelta import (
    AdaptiveDelta,
    AdaptiveDeltaVectorWrapper,
    AdaptiveDeltaWrapper,
    DiscreteActionSetVectorWrapper,
    DiscreteActionSetWrapper,
)
from sb3_adelta.control import controller as controller_module
from sb3_adelta.control.config import AdaptiveDeltaConfig
from sb3_adelta.frontends.batched import AdaptiveDeltaFrontEnd, decode_decisions, decode_one_at_a_time


class RecorderEnv(gym.Env):
    """Box(2,) actions on [(-2, 2), (0, 10)], records every action it receives; ends after `length` steps."""

    def __init__(self, length=1000):
        self.action_space = spaces.Box(np.array([-2.0, 0.0], np.float32), np.array([2.0, 10.0], np.float32))
        self.observation_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.length, self.received, self.t = length, [], 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        assert self.action_space.contains(action), action
        self.received.append(np.array(action))
        self.t += 1
        return np.full(1, 0.5, np.float32), 1.0, self.t >= self.length, False, {"base": True}


def test_discrete_bit_order_is_msb_first_with_1_increase():
    e = decode_decisions(np.array([0, 1, 2, 3]), 2, "discrete")
    np.testing.assert_array_equal(e, [[-1, -1], [-1, 1], [1, -1], [1, 1]])
    np.testing.assert_array_equal(decode_decisions(np.array([[1, 0]]), 2, "multibinary"), [[1, -1]])


def test_wrapper_drives_each_variable_by_its_bit():
    base = RecorderEnv()
    env = AdaptiveDeltaWrapper(base, resolution=256)
    assert env.action_space == spaces.Discrete(4)
    env.reset(seed=0)
    ctrl = AdaptiveDelta(base.action_space.low, base.action_space.high, resolution=256)
    for a in [2, 2, 2, 1, 3, 0, 0]:
        obs, reward, term, trunc, info = env.step(a)
        e = decode_decisions(np.array([a]), 2, "discrete")
        expected = ctrl.step(e)[0].astype(np.float32)
        np.testing.assert_array_equal(base.received[-1], expected)  # what the base env got
        np.testing.assert_array_equal(info["action"], expected)
        np.testing.assert_array_equal(info["delta"], ctrl.delta[0])
        np.testing.assert_array_equal(obs, np.concatenate([[0.5], expected]).astype(np.float32))
        assert info["base"] and reward == 1.0
    # action 2 = (+1, -1): variable 0 went up, variable 1 down, before the later flips
    assert base.received[2][0] > base.received[0][0] and base.received[2][1] < base.received[0][1]


def test_multibinary_and_observe_all():
    base = RecorderEnv()
    env = AdaptiveDeltaWrapper(base, action_space="multibinary", observe=("e_prev", "action", "delta"), resolution=16)
    assert env.action_space == spaces.MultiBinary(2)
    # order is fixed (A, Δ, e_prev) whatever order observe lists them in
    np.testing.assert_array_equal(env.observation_space.low, [-1, -2, 0, 1, 1, -1, -1])
    np.testing.assert_array_equal(env.observation_space.high, [1, 2, 10, 16, 16, 1, 1])
    obs, _ = env.reset()
    np.testing.assert_array_equal(obs[5:], [0, 0])  # e_prev = 0 after reset
    obs, *_ = env.step(np.array([1, 0]))
    obs, *_ = env.step(np.array([1, 0]))
    np.testing.assert_array_equal(obs[3:5], [2, 2])
    np.testing.assert_array_equal(obs[5:], [1, -1])
    assert env.observation_space.contains(obs)


@pytest.mark.parametrize("env_id", ["Pendulum-v1", "MountainCarContinuous-v0"])
def test_wraps_gymnasium_box_envs_and_passes_check_env(env_id):
    base = gym.make(env_id)
    env = AdaptiveDeltaWrapper(base, observe=("action", "delta"))
    assert env.action_space == spaces.Discrete(2)
    assert env.observation_space.shape == (base.observation_space.shape[0] + 2,)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # gymnasium warns about checking a wrapped env
        check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    for _ in range(300):
        obs, _, term, trunc, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        assert base.action_space.contains(info["action"])
        if term or trunc:
            obs, _ = env.reset()
    assert obs[-2] == info["action"][0] or term or trunc


def test_reset_restarts_the_controller():
    env = AdaptiveDeltaWrapper(RecorderEnv())
    obs0, info0 = env.reset()
    for _ in range(6):
        env.step(3)
    obs, info = env.reset()
    np.testing.assert_array_equal(obs, obs0)
    np.testing.assert_array_equal(info["delta"], [1.0, 1.0])


def test_rejects_non_box_envs_and_bad_arguments():
    with pytest.raises(TypeError, match="Box action space"):
        AdaptiveDeltaWrapper(gym.make("CartPole-v1"))
    with pytest.raises(ValueError, match="observe"):
        AdaptiveDeltaWrapper(RecorderEnv(), observe=("force",))
    with pytest.raises(ValueError, match="observe"):
        AdaptiveDeltaWrapper(RecorderEnv(), observe="action")
    with pytest.raises(ValueError, match="action_space"):
        AdaptiveDeltaWrapper(RecorderEnv(), action_space="box")
    with pytest.raises(ValueError, match="resolution"):
        AdaptiveDeltaWrapper(RecorderEnv(), resolution=1)


class CounterEnv(RecorderEnv):
    """RecorderEnv with an integer observation: a uint8 count of steps."""

    def __init__(self):
        super().__init__()
        self.observation_space = spaces.Box(0, 255, shape=(1,), dtype=np.uint8)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(1, np.uint8), {}

    def step(self, action):
        _, r, terminated, truncated, info = super().step(action)
        return np.array([self.t], np.uint8), r, terminated, truncated, info


def test_an_integer_observation_is_widened_to_hold_the_controller_state():
    env = AdaptiveDeltaWrapper(CounterEnv(), observe=("action", "delta"))
    assert env.observation_space.dtype == np.float32
    obs, _ = env.reset(seed=0)
    for _ in range(3):  # A moves on levels 4/255 and 10/255 apart: not integers
        obs, *_ = env.step(3)
        assert obs.dtype == np.float32 and env.observation_space.contains(obs)
        np.testing.assert_array_equal(obs[1:3], env.controller.A[0].astype(np.float32))
    assert obs[0] == 3.0 and not np.all(obs[1:3] == np.round(obs[1:3]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # gymnasium warns about checking a wrapped env
        check_env(AdaptiveDeltaWrapper(CounterEnv()), skip_render_check=True)


@pytest.mark.parametrize("action", [4, -1, 1.0, np.array([1, 2])])
def test_rejects_invalid_actions(action):
    env = AdaptiveDeltaWrapper(RecorderEnv())
    env.reset()
    with pytest.raises(ValueError, match="action"):
        env.step(action)


def test_vector_wrapper_equals_single_wrapper_row_by_row_through_autoreset():
    n, length = 3, 7  # episodes end every 7 steps, so autoreset is exercised repeatedly
    vec = AdaptiveDeltaVectorWrapper(SyncVectorEnv([lambda: RecorderEnv(length) for _ in range(n)]), resolution=32)
    singles = [AdaptiveDeltaWrapper(RecorderEnv(length), resolution=32) for _ in range(n)]
    obs, _ = vec.reset(seed=0)
    expected = [s.reset()[0] for s in singles]
    np.testing.assert_array_equal(obs, np.stack(expected))
    rng = np.random.default_rng(0)
    done = np.zeros(n, bool)
    for _ in range(40):
        actions = rng.integers(0, 4, size=n)
        obs, rewards, terms, truncs, info = vec.step(actions)
        for i, s in enumerate(singles):
            if done[i]:  # next-step autoreset: this step only reset row i
                o = s.reset()[0]
            else:
                o, r, term, trunc, inf = s.step(actions[i])
                assert (term, trunc) == (terms[i], truncs[i])
                np.testing.assert_array_equal(info["action"][i], inf["action"])
            np.testing.assert_array_equal(obs[i], o)
        done = terms | truncs


def test_vector_wrapper_with_disabled_autoreset_uses_reset_mask():
    base = SyncVectorEnv([lambda: RecorderEnv(3) for _ in range(2)], autoreset_mode=AutoresetMode.DISABLED)
    vec = AdaptiveDeltaVectorWrapper(base)
    obs0, _ = vec.reset(seed=0)
    for _ in range(3):
        obs, _, terms, _, _ = vec.step(np.array([3, 0]))
    assert terms.all()
    obs, _ = vec.reset(options={"reset_mask": np.array([True, False])})
    np.testing.assert_array_equal(obs[0], obs0[0])
    assert not np.array_equal(obs[1, 1:], obs0[1, 1:])  # row 1 kept its controller state


def test_vector_wrapper_rejects_same_step_autoreset():
    base = SyncVectorEnv([RecorderEnv], autoreset_mode=AutoresetMode.SAME_STEP)
    with pytest.raises(ValueError, match="autoreset_mode"):
        AdaptiveDeltaVectorWrapper(base)


def test_discrete_action_set_looks_up_given_actions():
    base = RecorderEnv()
    table = [[-2.0, 0.0], [2.0, 0.0], [0.0, 10.0]]
    env = DiscreteActionSetWrapper(base, table)
    assert env.action_space == spaces.Discrete(3)
    env.reset()
    for a in [2, 0, 1]:
        *_, info = env.step(a)
        np.testing.assert_array_equal(base.received[-1], table[a])
        np.testing.assert_array_equal(info["action"], table[a])
    with pytest.raises(ValueError, match="action"):
        env.step(3)
    with pytest.raises(ValueError, match="action space"):
        DiscreteActionSetWrapper(RecorderEnv(), [[-3.0, 0.0], [0.0, 0.0]])
    with pytest.raises(ValueError, match="shape"):
        DiscreteActionSetWrapper(RecorderEnv(), [[0.0], [1.0]])
    vec = DiscreteActionSetVectorWrapper(SyncVectorEnv([RecorderEnv, RecorderEnv]), table)
    vec.reset()
    *_, info = vec.step(np.array([1, 2]))
    np.testing.assert_array_equal(info["action"], [table[1], table[2]])


def test_front_ends_are_public_and_make_fresh_n_row_copies():
    from sb3_adelta.frontends.batched import ActionTableFrontEnd, AdaptiveDeltaFrontEnd

    env = AdaptiveDeltaWrapper(RecorderEnv(), resolution=16, observe=("action", "delta", "e_prev"))
    front = env.front_end
    assert isinstance(front, AdaptiveDeltaFrontEnd) and front.n_actions == 4 and front.n_rows == 1
    env.reset(seed=0)
    env.step(3)
    rows = front.fresh(3)
    assert rows.n_rows == 3 and front.n_rows == 1 and rows.controller is not front.controller
    np.testing.assert_array_equal(rows.initial, np.repeat(AdaptiveDeltaWrapper(RecorderEnv(), resolution=16)
                                                          .front_end.initial, 3, axis=0))
    before = front.controller.A.copy()
    applied = rows.step(np.array([3, 0, 1]))
    assert applied.shape == (3, 2) and applied.dtype == np.float32
    np.testing.assert_array_equal(front.controller.A, before)  # the wrapper's row is left alone
    obs = rows.observation(np.zeros((3, 1), np.float32))
    np.testing.assert_array_equal(obs[:, 1:3], applied)  # A, then Δ and e_prev of every row
    np.testing.assert_array_equal(obs[:, 5:7], [[1, 1], [-1, -1], [-1, 1]])
    rows.keep_rows(np.array([2]))
    assert rows.n_rows == 1 and rows.initial.shape == (1, 2)
    with pytest.raises(ValueError, match="expected 1 action"):
        rows.step(np.array([0, 0]))

    table = DiscreteActionSetWrapper(RecorderEnv(), [[-2.0, 0.0], [2.0, 10.0]]).front_end
    assert isinstance(table, ActionTableFrontEnd) and table.n_actions == 2 and table.initial is None
    three = table.fresh(3)
    np.testing.assert_array_equal(three.step(np.array([1, 0, 1])), table.table[[1, 0, 1]])
    three.keep_rows(np.array([0, 2]))
    with pytest.raises(ValueError, match="2 integer"):
        three.step(np.array([0, 1, 1]))


# Every variant of the controller and the decision space, for the one-row path against the batched one.
ROW_VARIANTS = [
    {},
    {"integer_path": False},
    {"K": 1.5},
    {"K_up": 4.0, "K_down": 2.0},
    {"K_up": 1.5, "K_down": 3.0, "delta_min": 0.5},
    {"run_length": 3},
    {"run_length": 4, "K": 1.7},
    {"magnitudes": (1, 4, 16)},
    {"magnitudes": (1, 2.5), "K": 1.3},
    {"decisions": "one-at-a-time"},
    {"decisions": "one-at-a-time", "magnitudes": (1, 3), "K": 1.5},
    {"action_space": "multibinary", "observe": ("action", "delta", "e_prev")},
    {"skew": ("mu-law", 255.0)},
    {"skew": ("power", 2.0), "K": 1.5},
    {"mode": "constant", "initial_delta": 4.0},
    {"mode": "constant", "initial_delta": 2.5, "run_length": 3},
    {"initial_action": (0.3, 7.1, -0.2), "K": 2.0, "observe": ("delta", "e_prev")},
]


@pytest.mark.parametrize("index, settings", list(enumerate(ROW_VARIANTS)),
                         ids=[",".join(f"{k}={v}" for k, v in s.items()) or "default" for s in ROW_VARIANTS])
def test_step_row_matches_the_batched_step_bit_for_bit(index, settings):
    """Thousands of random decisions, resets and reads through the array views: the one-row path gives the
    batched path's A, Δ, e_prev, level, base actions and observations exactly."""
    action_space = spaces.Box(np.array([-2.0, 0.0, -1.0], np.float32), np.array([2.0, 10.0, 3.0], np.float32))
    observation_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
    settings = dict(settings)
    integer_path = settings.pop("integer_path", None)
    config = AdaptiveDeltaConfig.make(resolution=64, **settings)
    batched = AdaptiveDeltaFrontEnd(action_space, observation_space, config)
    row = AdaptiveDeltaFrontEnd(action_space, observation_space, config)
    if integer_path is not None:
        for fe in (batched, row):
            fe.controller = AdaptiveDelta(action_space.low, action_space.high, config, integer_path=integer_path)
    rng = np.random.default_rng(index)
    multibinary = row.decision_space == "multibinary"
    obs = rng.standard_normal(2).astype(np.float32)
    for t in range(3000):
        if multibinary:  # as SB3's Bernoulli policies give them (float32) every other step
            action = rng.integers(0, 2, size=3).astype(np.float32 if t % 2 else np.int64)
        else:
            action = int(rng.integers(row.n_actions)) if t % 3 else rng.integers(row.n_actions)  # int and np.int64
        a_batched = batched.step(np.asarray(action)[None] if multibinary else action)[0]
        a_row = row.step_row(action)
        assert a_row.dtype == a_batched.dtype and a_row.tobytes() == a_batched.tobytes(), t
        observation, delta = row.observe_row(obs)
        assert observation.tobytes() == batched.observation(obs[None])[0].tobytes(), t
        assert delta.tobytes() == batched.info(a_batched[None])["delta"][0].tobytes(), t
        if t % 97 == 0:  # read the array views mid-stream: the row's state is written back to them
            for name in ("A", "delta", "e_prev", "level"):
                assert getattr(row.controller, name).tobytes() == getattr(batched.controller, name).tobytes()
        if t % 211 == 0:  # a batched step on the row's controller, then the row path again
            assert row.step(action).tobytes() == batched.step(action).tobytes()
        if t % 503 == 0:
            batched.controller.reset(1)
            row.controller.reset(1)
        obs = rng.standard_normal(2).astype(np.float32)
    for name in ("A", "delta", "e_prev", "level"):
        assert getattr(row.controller, name).tobytes() == getattr(batched.controller, name).tobytes()


@pytest.mark.parametrize("settings", [{}, {"run_length": 3}, {"skew": ("mu-law", 255.0)}])
def test_step_row_remembers_a_bounded_number_of_states(monkeypatch, settings):
    """The one-row path's memory of states stops growing at ROW_STATES, and the steps stay the batched
    path's, bit for bit, whether they are remembered, new or beyond the memory."""
    monkeypatch.setattr(controller_module, "ROW_STATES", 40)
    space = spaces.Box(np.array([-2.0, -1.0], np.float32), np.array([2.0, 3.0], np.float32))
    config = AdaptiveDeltaConfig.make(resolution=32, **settings)
    row = AdaptiveDeltaFrontEnd(space, spaces.Box(-1.0, 1.0, shape=(1,)), config)
    twin = row.fresh(1)  # shares the memory, as every copy fresh() makes does
    batched = [AdaptiveDeltaFrontEnd(space, spaces.Box(-1.0, 1.0, shape=(1,)), config) for _ in range(2)]
    rng = np.random.default_rng(7)
    for t in range(4000):
        for fe, reference in zip((row, twin), batched, strict=True):
            action = int(rng.integers(4)) if t < 2000 else int(rng.integers(2)) * 3  # later: states seen
            assert fe.step_row(action).tobytes() == reference.step(action)[0].tobytes(), t
            if t % 300 == 0:
                fe.controller.reset(1)
                reference.controller.reset(1)
    assert len(row.controller._row_states) == 40
    assert len(row.controller._row_memo) > 0


def test_ppo_trains_on_multibinary_decisions():
    """SB3's PPO samples MultiBinary actions as float32 0s and 1s: the wrapper takes them (and refuses
    other numbers, naming the action)."""
    from stable_baselines3 import PPO

    env = AdaptiveDeltaWrapper(gym.make("Pendulum-v1"), action_space="multibinary")
    PPO("MlpPolicy", env, n_steps=64, batch_size=32, n_epochs=1, device="cpu", seed=0).learn(128)
    env.reset(seed=0)
    for bad in (np.array([0.5], np.float32), np.array([1, 0]), np.array(["1"])):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)


def test_wrapper_step_is_the_batched_front_end_step():
    """AdaptiveDeltaWrapper (one-row path) and the vector wrapper (batched path) on Pendulum agree exactly,
    observation and info, over episodes with resets."""
    env = AdaptiveDeltaWrapper(gym.make("Pendulum-v1", max_episode_steps=50), observe=("action", "delta", "e_prev"))
    vec = AdaptiveDeltaVectorWrapper(SyncVectorEnv([lambda: gym.make("Pendulum-v1", max_episode_steps=50)],
                                                   autoreset_mode=AutoresetMode.DISABLED),
                                     observe=("action", "delta", "e_prev"))
    rng = np.random.default_rng(3)
    for episode in range(4):
        obs, info = env.reset(seed=episode)
        vobs, vinfo = vec.reset(seed=episode)
        assert obs.tobytes() == vobs[0].tobytes()
        for _ in range(50):
            a = int(rng.integers(2))
            obs, reward, _, truncated, info = env.step(a)
            vobs, vreward, _, _, vinfo = vec.step(np.array([a]))
            assert obs.tobytes() == vobs[0].tobytes() and reward == vreward[0]
            assert info["action"].tobytes() == vinfo["action"][0].tobytes()
            assert info["delta"].tobytes() == vinfo["delta"][0].tobytes()
        assert truncated


@pytest.mark.parametrize("action", [2, -1, 1.0, np.array([0, 1])])
def test_step_row_refuses_a_bad_action_as_the_batched_step_does(action):
    env = AdaptiveDeltaWrapper(gym.make("Pendulum-v1"))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(action)


class RandomLengthEnv(RecorderEnv):
    """RecorderEnv with ``n_vars`` action variables whose episodes end after a random 1–60 steps."""

    def __init__(self, n_vars=2):
        super().__init__()
        low, high = np.array([-2.0, 0.0, -1.0], np.float32), np.array([2.0, 10.0, 3.0], np.float32)
        self.action_space = spaces.Box(low[:n_vars], high[:n_vars])

    def reset(self, *, seed=None, options=None):
        obs, info = super().reset(seed=seed, options=options)
        self.length = int(self.np_random.integers(1, 61))
        return obs, info


@pytest.mark.parametrize("n_vars, settings", [
    (1, {"initial_delta": 32.0}),  # the registered pendulum's: the integer path's table, one variable
    (2, {}),  # the table of two variables
    (3, {"resolution": 101, "K": 1.5}),  # the float path
    (2, {"observe": ("action", "delta", "e_prev"), "action_space": "multibinary"}),
])
def test_vector_wrapper_rows_equal_single_wrappers_on_a_long_stream(n_vars, settings):
    # the vector wrapper's batched controller against single wrappers' one-row path (Python numbers)
    n, steps = 12, 400
    vec = AdaptiveDeltaVectorWrapper(SyncVectorEnv([lambda: RandomLengthEnv(n_vars) for _ in range(n)]), **settings)
    singles = [AdaptiveDeltaWrapper(RandomLengthEnv(n_vars), **settings) for _ in range(n)]
    obs, _ = vec.reset(seed=7)
    np.testing.assert_array_equal(obs, np.stack([s.reset(seed=7 + i)[0] for i, s in enumerate(singles)]))
    rng = np.random.default_rng(1)
    done, resets = np.zeros(n, bool), 0
    for _ in range(steps):
        actions = rng.integers(0, 2, size=(n, n_vars)) if "action_space" in settings else \
            rng.integers(0, 2**n_vars, size=n)
        obs, _, terms, truncs, info = vec.step(actions)
        for i, s in enumerate(singles):
            if done[i]:  # next-step autoreset: this step only reset row i
                o, inf = s.reset()
                resets += 1
            else:
                o, _, term, _, inf = s.step(actions[i])
                assert term == terms[i]
                np.testing.assert_array_equal(info["action"][i], inf["action"])  # (ignored on a reset)
            np.testing.assert_array_equal(obs[i], o)
            np.testing.assert_array_equal(info["delta"][i], inf["delta"])
        done = terms | truncs
    assert resets > 100  # the stream went through many autoresets


def test_vector_wrapper_returns_arrays_the_next_step_leaves_alone():
    # as gymnasium's vector envs (copy=True): what a step returns is the caller's to keep
    vec = AdaptiveDeltaVectorWrapper(SyncVectorEnv([lambda: RandomLengthEnv(2) for _ in range(4)]),
                                     observe=("action", "delta", "e_prev"))
    obs, _ = vec.reset(seed=0)
    kept = []
    rng = np.random.default_rng(0)
    for _ in range(50):
        out = vec.step(rng.integers(0, 4, size=4))
        kept.append((out, [np.copy(x) for x in out[:4]], {k: np.copy(v) for k, v in out[4].items()}))
    for (obs, rewards, terms, truncs, info), arrays, info_copy in kept:
        for got, want in zip((obs, rewards, terms, truncs), arrays, strict=True):
            np.testing.assert_array_equal(got, want)
        for key, value in info_copy.items():
            np.testing.assert_array_equal(info[key], value)


@pytest.mark.parametrize("n_vars", [1, 2, 5, 8, 9])
def test_decisions_of_every_joint_index_are_its_bits(n_vars):
    # up to 8 variables a table decodes, beyond it the shifts: both give the bits, MSB first, as ±1
    indices = np.arange(1 << n_vars)
    want = [[1 if (j >> (n_vars - 1 - i)) & 1 else -1 for i in range(n_vars)] for j in indices.tolist()]
    e = decode_decisions(indices[::-1], n_vars, "discrete")
    assert e.dtype == np.int64 and e.flags.c_contiguous and e.flags.writeable
    np.testing.assert_array_equal(e, want[::-1])
    e[:] = 0  # the decoded array is the caller's: the table behind it is unchanged
    np.testing.assert_array_equal(decode_decisions(indices, n_vars, "discrete"), want)


@pytest.mark.parametrize("bad", [[-1], [0, 6], [np.iinfo(np.int64).min], [3, -4]])
def test_decoders_refuse_an_index_out_of_range(bad):
    # Discrete(4) (a power of two: checked by the OR of the indices) and Discrete(6) (by their maximum)
    with pytest.raises(ValueError, match=r"\[0, 4\)"):
        decode_decisions(np.array(bad), 2, "discrete")
    with pytest.raises(ValueError, match=r"\[0, 6\)"):
        decode_one_at_a_time(np.array(bad), 3)
    np.testing.assert_array_equal(decode_decisions(np.array([0, 3]), 2, "discrete"), [[-1, -1], [1, 1]])
