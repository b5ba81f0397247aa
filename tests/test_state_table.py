"""Batched steps by the transition table (sb3_adelta/control/state_table.py) against the controller's arithmetic."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from test_wrappers import ROW_VARIANTS

from sb3_adelta import AdaptiveDelta
from sb3_adelta.control import controller as controller_module
from sb3_adelta.control.config import AdaptiveDeltaConfig
from sb3_adelta.frontends.batched import AdaptiveDeltaFrontEnd

ACTION_SPACE = spaces.Box(np.array([-2.0, 0.0, -1.0], np.float32), np.array([2.0, 10.0, 3.0], np.float32))
OBSERVATION_SPACE = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
VIEWS = ("A", "delta", "e_prev", "level")


def front_ends(settings, monkeypatch):
    """A front end as the settings make it, and one whose controller steps by the arithmetic alone."""
    settings = dict(settings)
    integer_path = settings.pop("integer_path", None)
    config = AdaptiveDeltaConfig.make(resolution=64, **settings)
    made = []
    for limit in (controller_module.TABLE_SIZE, 0):
        monkeypatch.setattr(controller_module, "TABLE_SIZE", limit)
        fe = AdaptiveDeltaFrontEnd(ACTION_SPACE, OBSERVATION_SPACE, config)
        if integer_path is not None:
            fe.controller = AdaptiveDelta(ACTION_SPACE.low, ACTION_SPACE.high, config, integer_path=integer_path)
        made.append(fe)
    tabled, reference = made
    assert reference.controller.state_table() is None and reference.controller.entries is None
    return tabled, reference


def random_actions(fe, rng, n):
    if fe.decision_space == "multibinary":  # as SB3's Bernoulli policies give them, float32
        return rng.integers(0, 2, size=(n, fe.n_vars)).astype(np.float32)
    return rng.integers(fe.n_actions, size=n)


def assert_same_views(c, reference):
    assert c.n_rows == reference.n_rows
    for name in VIEWS:
        assert getattr(c, name).tobytes() == getattr(reference, name).tobytes(), name


@pytest.mark.parametrize("index, settings", list(enumerate(ROW_VARIANTS)),
                         ids=[",".join(f"{k}={v}" for k, v in s.items()) or "default" for s in ROW_VARIANTS])
def test_the_table_steps_as_the_arithmetic_bit_for_bit(index, settings, monkeypatch):
    """Long random streams of batched steps, resets of random rows (masks and indices), keep_rows as the
    rollout drops rows, and reads of every view mid-stream: base actions, observations, Δ and the views
    are the arithmetic's, to the bit."""
    tabled, reference = front_ends(settings, monkeypatch)
    uses_table = tabled.controller.state_table() is not None
    # the table is used wherever the integer path tabulates A (not on a skewed grid, not on the float path)
    assert uses_table == (tabled.controller.integer_path and tabled.controller.skew is None)
    rng = np.random.default_rng(100 + index)
    n = 7
    for fe in (tabled, reference):
        fe.controller.reset(n)
    for t in range(2500):
        actions = random_actions(tabled, rng, n)
        a, b = tabled.step(actions), reference.step(actions)
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), t
        obs = rng.standard_normal((n, 2)).astype(np.float32)
        assert tabled.observation(obs).tobytes() == reference.observation(obs).tobytes(), t
        assert tabled.info(a)["delta"].tobytes() == reference.info(b)["delta"].tobytes(), t
        if t % 5 == 0:  # the vector wrapper's autoreset: a few row indices; reset(options=reset_mask): a mask
            rows = rng.choice(n, size=min(n, rng.integers(0, 3)), replace=False) if t % 10 else rng.random(n) < 0.3
            tabled.reset_rows(rows)
            reference.reset_rows(rows)
        if t % 37 == 0:
            assert_same_views(tabled.controller, reference.controller)
        if t % 101 == 0:  # the rollout keeps the rows whose episode goes on (in any order)
            keep = rng.permutation(n)[: rng.integers(1, n + 1)]
            tabled.keep_rows(keep)
            reference.keep_rows(keep)
            n = len(keep)
        if t % 499 == 0:
            n = int(rng.integers(1, 9))
            tabled.controller.reset(n)
            reference.controller.reset(n)
    assert_same_views(tabled.controller, reference.controller)
    if uses_table:
        assert tabled.controller.entries.shape == (n, 3)


@pytest.mark.parametrize("index, settings", list(enumerate(ROW_VARIANTS)),
                         ids=[",".join(f"{k}={v}" for k, v in s.items()) or "default" for s in ROW_VARIANTS])
def test_the_row_path_and_the_table_meet_bit_for_bit(index, settings, monkeypatch):
    """One row stepped by step_row, the table and resets in random order, its views read in between."""
    tabled, reference = front_ends(settings, monkeypatch)
    tabled, reference = tabled.fresh(1), reference.fresh(1)
    rng = np.random.default_rng(200 + index)
    for t in range(2000):
        actions = random_actions(tabled, rng, 1)
        kind = rng.integers(4)
        if kind == 0:  # a batched step
            a, b = tabled.step(actions), reference.step(actions)
        else:  # the single env's path
            action = actions[0] if tabled.decision_space == "multibinary" else int(actions[0])
            a, b = tabled.step_row(action), reference.step_row(action)
        assert a.tobytes() == b.tobytes(), t
        obs = rng.standard_normal(2).astype(np.float32)
        if rng.integers(2):
            assert tabled.observation(obs[None]).tobytes() == reference.observation(obs[None]).tobytes(), t
        else:
            assert tabled.observation_row(obs).tobytes() == reference.observation_row(obs).tobytes(), t
        if t % 7 == 0:
            assert_same_views(tabled.controller, reference.controller)
        if t % 53 == 0:
            tabled.reset_rows([0])
            reference.reset_rows([0])
    assert_same_views(tabled.controller, reference.controller)


@pytest.mark.parametrize("settings", [
    {}, {"decisions": "one-at-a-time", "magnitudes": (1, 4)}, {"run_length": 3, "K_up": 4.0, "K_down": 2.0},
])
def test_the_controllers_step_takes_the_same_decisions_on_either_path(settings, monkeypatch):
    """AdaptiveDelta.step with active masks and magnitudes (checked), and step_codes, on the table and
    on the arithmetic."""
    config = AdaptiveDeltaConfig.make(resolution=32, **settings)
    tabled = AdaptiveDelta([-1.0, 0.0], [1.0, 5.0], config)
    monkeypatch.setattr(controller_module, "TABLE_SIZE", 0)
    reference = AdaptiveDelta([-1.0, 0.0], [1.0, 5.0], config)
    M = len(tabled.magnitudes)
    rng = np.random.default_rng(5)
    for c in (tabled, reference):
        c.reset(6)
    for t in range(1500):
        e = rng.choice([-1, 1], size=(6, 2))
        active = rng.random((6, 2)) < 0.6 if t % 2 else None
        magnitude = rng.integers(M, size=(6, 2)) if t % 3 else None
        if t % 4 == 0:  # by codes
            codes = tabled.decision_codes(e, active, magnitude)
            assert tabled.step_codes(codes) is not None and reference.step_codes(codes) is None
        else:
            a = tabled.step(e, active=active, magnitude=magnitude)
            b = reference.step(e, active=active, magnitude=magnitude)
            assert a.tobytes() == b.tobytes() and not a.flags.writeable, t
        if t % 11 == 0:
            assert_same_views(tabled, reference)
    assert_same_views(tabled, reference)
    # the checks are those of the arithmetic path
    for c in (tabled, reference):
        with pytest.raises(ValueError, match="only -1"):
            c.step(np.zeros((6, 2)))
        with pytest.raises(ValueError, match="magnitude must be integers"):
            c.step(np.ones((6, 2)), magnitude=np.full((6, 2), M))
        with pytest.raises(ValueError, match="active must be a boolean mask"):
            c.step(np.ones((6, 2)), active=np.ones((6, 3), dtype=bool))


def test_the_table_is_built_on_the_first_batched_step_and_shared_by_fresh_copies():
    fe = AdaptiveDeltaFrontEnd(ACTION_SPACE, OBSERVATION_SPACE, AdaptiveDeltaConfig.make(resolution=64))
    c = fe.controller
    fe.step_row(1)  # a single env's step and observation never build it
    fe.observe_row(np.zeros(2, np.float32))
    fe.info(fe.base_action())
    assert c.state_table(build=False) is None
    batch = fe.fresh(4)
    batch.step(np.arange(4))
    table = batch.controller.state_table(build=False)
    assert table is not None and c.state_table(build=False) is table  # the settings' table, shared
    assert table.T.size == table.size and not table.T.flags.writeable
    # every entry's successor is the entry of a state of the same variable
    states = table.states_of(table.T.reshape(3, -1).transpose())  # (entries, variables)
    assert states.min() >= 0 and states.max() < table.n_states


def test_a_table_above_the_size_limit_is_not_built(monkeypatch):
    config = AdaptiveDeltaConfig.make(resolution=64)
    size = AdaptiveDelta(ACTION_SPACE.low, ACTION_SPACE.high, config).state_table(build=False)
    assert size is None  # not built yet
    small = AdaptiveDelta(ACTION_SPACE.low, ACTION_SPACE.high, config).state_table()
    monkeypatch.setattr(controller_module, "TABLE_SIZE", small.size - 1)
    c = AdaptiveDelta(ACTION_SPACE.low, ACTION_SPACE.high, config)
    c.reset(3)
    assert c.state_table() is None and c.entries is None
    assert c.step(np.ones((3, 3))).shape == (3, 3) and c.step_codes(np.zeros((3, 3), dtype=np.int64)) is None
    monkeypatch.setattr(controller_module, "TABLE_SIZE", small.size)
    assert AdaptiveDelta(ACTION_SPACE.low, ACTION_SPACE.high, config).state_table() is not None


@pytest.mark.parametrize("env_id, n_actions", [("AdaptiveDeltaPendulum-v0", 2), ("AdaptiveDeltaBicycle-v0", 4)])
def test_the_vector_wrapper_steps_by_the_table_as_by_the_arithmetic(env_id, n_actions, monkeypatch):
    """The registered ids' native vector envs, through episode ends (next-step autoreset): observations,
    rewards, ends and every info entry (its masks too) are the arithmetic's."""
    envs = []
    for limit in (controller_module.TABLE_SIZE, 0):
        monkeypatch.setattr(controller_module, "TABLE_SIZE", limit)
        envs.append(gym.make_vec(env_id, num_envs=5))
    tabled, reference = envs
    assert reference.controller.state_table() is None
    rng = np.random.default_rng(7)
    (obs, info), (obs2, info2) = (env.reset(seed=3) for env in envs)
    assert obs.tobytes() == obs2.tobytes() and info["delta"].tobytes() == info2["delta"].tobytes()
    ends = 0
    for t in range(700):
        actions = rng.integers(n_actions, size=5)
        outputs = [env.step(actions) for env in envs]
        (obs, reward, terminated, truncated, info), (obs2, reward2, terminated2, truncated2, info2) = outputs
        assert obs.tobytes() == obs2.tobytes() and reward.tobytes() == reward2.tobytes(), t
        assert (terminated == terminated2).all() and (truncated == truncated2).all(), t
        assert info.keys() == info2.keys() and {"action", "delta", "_action", "_delta"} <= info.keys()
        for key in info:
            assert np.asarray(info[key]).tobytes() == np.asarray(info2[key]).tobytes(), (t, key)
        ends += int(terminated.sum() + truncated.sum())
    assert ends > 0  # the autoreset was exercised
    assert tabled.controller.entries is not None
