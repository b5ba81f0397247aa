"""The single bicycle env's one-row step (Python floats, the math module) against the batched numpy path.

Both run the same equations (``envs/bicycle.py`` passes them numpy's functions or math's), so the
single env must give the batched plant's and the vector env's floats bit for bit: compared here on
the functions themselves, on many random states and on long streams with falls, goals and resets.
"""

import math

import numpy as np
import pytest

from sb3_adelta.envs import bicycle as bicycle_module
from sb3_adelta.envs.bicycle import (
    GOAL,
    GOAL_RADIUS,
    BicycleEnv,
    BicyclePlant,
    BicycleState,
    BicycleVectorEnv,
    L,
    angle_to_goal,
    bicycle_step,
    distance_to_goal,
    randlov_angle_to_goal,
)

FLOATS, NUMPY = bicycle_module._FLOATS, bicycle_module._NUMPY
FIELDS = BicycleState._fields


def bits(x):
    """The float64 bit patterns of x (float32 widens exactly, so its bits are kept too)."""
    return np.asarray(x, dtype=np.float64).reshape(-1).view(np.uint64)


def assert_bits_equal(got, want, what=""):
    np.testing.assert_array_equal(bits(got), bits(want), err_msg=what)


def one_row(function, columns):
    """``function`` on every row of ``columns`` (arrays), in Python floats."""
    return [function(*row) for row in zip(*(np.asarray(c).tolist() for c in columns), strict=True)]


# --------------------------------------------------------------------------- the functions passed in


def _inputs(rng, n):
    """Angles, wide values, tiny values and the ranges the equations feed each function."""
    return np.concatenate([rng.uniform(-4.0, 4.0, n), rng.uniform(-1.6, 1.6, n), rng.normal(0.0, 1e-3, n),
                           rng.uniform(-1e4, 1e4, n), [0.0, -0.0, 1.0, -1.0, 1.3963, -1.3963, math.pi / 2]])


@pytest.mark.parametrize("name", ["sin", "cos", "tan", "atan", "asin", "sqrt", "abs", "sign"])
def test_math_functions_give_numpys_floats(name):
    x = _inputs(np.random.default_rng(10), 50_000)
    if name == "asin":
        x = np.concatenate([np.abs(x[np.abs(x) <= 1.0]), np.linspace(0.0, 1.0, 10_001)])
    if name == "sqrt":
        x = np.abs(x)
    assert_bits_equal(one_row(getattr(FLOATS, name), [x]), getattr(NUMPY, name)(x), name)


def test_math_atan2_min_max_give_numpys_floats():
    rng = np.random.default_rng(11)
    y, x = _inputs(rng, 50_000), _inputs(rng, 50_000)
    assert_bits_equal(one_row(FLOATS.atan2, [y, x]), NUMPY.atan2(y, x), "atan2")
    assert_bits_equal(one_row(FLOATS.minimum, [y, x]), NUMPY.minimum(y, x), "minimum")
    assert_bits_equal(one_row(FLOATS.maximum, [y, x]), NUMPY.maximum(y, x), "maximum")
    assert math.isnan(FLOATS.sign(math.nan))  # as np.sign: the batched path's NaN stays NaN


# --------------------------------------------------------------------------- the equations on random states


def _random_states(rng, n):
    """States over and past the physical range: straight and clipped handlebars, falls, every
    heading and wheelbases off by more than the 0.01 m the step corrects."""
    theta = rng.uniform(-1.6, 1.6, n)
    theta[::7] = 0.0
    theta[3::11] = -0.0
    psi = rng.uniform(-math.pi, math.pi, n)
    xb, yb = rng.uniform(-5.0, 1200.0, n), rng.uniform(-300.0, 300.0, n)
    wheelbase = L + rng.choice([0.0, 0.02, -0.03], n)
    return BicycleState(theta, rng.uniform(-3.0, 3.0, n), rng.uniform(-0.5, 0.5, n), rng.uniform(-3.0, 3.0, n),
                        xb - wheelbase * np.sin(psi), yb + wheelbase * np.cos(psi), xb, yb, psi)


def test_one_row_equations_are_the_batched_ones_bit_for_bit():
    rng = np.random.default_rng(12)
    n = 20_000
    s = _random_states(rng, n)
    torque, displacement = rng.uniform(-2.0, 2.0, n), rng.uniform(-0.04, 0.04, n)
    new, omega_d_dot = bicycle_step(s, torque, displacement)
    rows = one_row(lambda *r: bicycle_module._bicycle_step(BicycleState(*r[:9]), r[9], r[10], bicycle_module.DT,
                                                           FLOATS), [*s, torque, displacement])
    for i, f in enumerate(FIELDS):
        assert_bits_equal([row[0][i] for row in rows], getattr(new, f), f)
    assert_bits_equal([row[1] for row in rows], omega_d_dot, "omega_d_dot")
    assert np.sum(s.theta == 0.0) > 2000 and np.sum(np.abs(new.theta) == 1.3963) > 1000  # both branches taken
    positions = [new.xf, new.yf, new.xb, new.yb]
    assert_bits_equal(one_row(lambda x, y: bicycle_module._distance_to_goal(x, y, FLOATS), positions[:2]),
                      distance_to_goal(new.xf, new.yf), "distance")
    assert_bits_equal(one_row(lambda *p: bicycle_module._angle_to_goal(*p, FLOATS), positions),
                      angle_to_goal(*positions), "angle to the goal")
    assert_bits_equal(one_row(lambda *p: bicycle_module._randlov_angle_to_goal(*p, FLOATS), positions),
                      randlov_angle_to_goal(*positions), "Randløv's angle to the goal")
    fallen = one_row(lambda w: bicycle_module._fallen(w, FLOATS), [new.omega])
    np.testing.assert_array_equal(fallen, bicycle_module._fallen(new.omega, NUMPY))
    assert 0 < sum(fallen) < n


@pytest.mark.parametrize("reward", ["thesis", "lspi", "randlov"])
def test_one_row_reward_is_the_batched_one_bit_for_bit(reward):
    rng = np.random.default_rng(13)
    n = 20_000
    s = _random_states(rng, n)
    omega_prev, last = rng.uniform(-0.5, 0.5, n), rng.uniform(0.0, 1000.0, n)
    distance = last + rng.uniform(-0.03, 0.03, n)
    distance[::5] = 0.0  # inside the goal
    fallen = np.abs(s.omega) > math.pi / 15
    cfg = BicycleEnv(reward=reward).config
    rows = one_row(lambda *r: cfg.reward_fn(BicycleState(*r[:9]), *r[9:], FLOATS),
                   [*s, omega_prev, last, distance, fallen])
    assert_bits_equal(rows, cfg.reward_fn(s, omega_prev, last, distance, fallen))


# --------------------------------------------------------------------------- actions


@pytest.mark.parametrize("units", ["normalized", "physical"])
def test_one_row_controls_are_the_batched_ones(units):
    cfg = BicycleEnv(action_units=units).config
    high = cfg.action_space.high.astype(np.float64)
    rng = np.random.default_rng(14)
    actions = [rng.uniform(-high, high).astype(np.float32) for _ in range(200)]
    actions += [high.astype(np.float32), -high, high.tolist(), np.float32([high]), np.zeros(2, np.int64),
                np.float16([0.5, -0.25]) * high.astype(np.float16), np.zeros(2, np.float32).astype(">f4")]
    for a in actions:
        torque, displacement = cfg.controls(a, 1)
        got = cfg.controls_row(a)
        assert all(type(v) is float for v in got)
        assert_bits_equal(got, [torque[0], displacement[0]], repr(a))


@pytest.mark.parametrize("action", [np.zeros(3), np.zeros((2, 2)), np.array([0.0, np.nan]), np.float32([1.5, 0.0]),
                                    np.array([[1.5, 0.0]]), 0.5])
def test_one_row_controls_reject_actions_as_the_batched_ones(action):
    env = BicycleEnv()
    env.reset(seed=0)
    with pytest.raises((ValueError, TypeError)) as single:
        env.step(action)
    with pytest.raises((ValueError, TypeError)) as batched:
        env.config.controls(action, 1)
    assert type(single.value) is type(batched.value) and str(single.value) == str(batched.value)
    assert env.plant.steps[0] == 0  # a refused action moves nothing


# --------------------------------------------------------------------------- long streams


def _place(plant, row, rng):
    """Put ``row`` a few decimetres outside the goal, heading roughly at it (the episode's bookkeeping too)."""
    gap, aim = rng.uniform(0.0, 0.3), rng.uniform(-0.05, 0.05)
    xf, yf = GOAL[0] - GOAL_RADIUS - gap, GOAL[1] + rng.uniform(-1.0, 1.0)
    psi = -math.pi / 2 + aim  # east, give or take
    values = {"xf": xf, "yf": yf, "xb": xf + L * math.sin(psi), "yb": yf - L * math.cos(psi), "psi": psi}
    for name, value in values.items():
        getattr(plant.state, name)[row] = value
    plant.distance[row] = distance_to_goal(np.array([xf]), np.array([yf]))[0]
    plant.closest[row] = plant.distance[row]


INFO_KEYS = ("distance", "closest_distance", "front_tyre", "back_tyre", "is_success", "success_step", "fell", "action")


def _record(obs, reward, terminated, info, plant, row):
    """Everything one step reports and the plant row holds afterwards, as one line of floats."""
    line = [*obs.tolist(), reward, terminated]
    for key in INFO_KEYS:
        line.extend(np.atleast_1d(info[key]).tolist())
    line.extend(getattr(plant.state, f)[row] for f in FIELDS)
    line.extend((plant.omega_d_dot[row], plant.distance[row], plant.closest[row], plant.steps[row],
                 plant.success_step[row]))
    return line


def _assert_streams_equal(got, want, what):
    got, want = bits(got).reshape(len(got), -1), bits(want).reshape(len(want), -1)
    differ = np.flatnonzero((got != want).any(axis=1))
    assert len(differ) == 0, f"{what}: first difference at step {differ[0]}, columns " \
                             f"{np.flatnonzero(got[differ[0]] != want[differ[0]]).tolist()}"


@pytest.mark.parametrize("reward, start, terminate_at_goal, noise", [
    ("thesis", "random", True, 0.02), ("lspi", "standard", False, 0.02), ("randlov", "random", True, 0.0),
    ("randlov", "standard", False, 0.01),
])
def test_single_env_long_stream_is_a_row_of_the_batched_plant_and_the_vector_env(reward, start, terminate_at_goal,
                                                                                 noise):
    max_steps, seed = 100, 15
    kwargs = {"reward": reward, "terminate_at_goal": terminate_at_goal, "noise": noise}
    env = BicycleEnv(**kwargs)
    venv = BicycleVectorEnv(num_envs=1, max_episode_steps=max_steps, **kwargs)
    rows = 3 if noise == 0.0 else 1  # noise off: ours is the middle row of three (other rows, other actions)
    row = rows // 2
    plant = BicyclePlant(env.config, rows)
    plant_rng, rng, others_rng = np.random.default_rng(seed), np.random.default_rng(16), np.random.default_rng(17)
    options = {"start": start}
    obs, info = env.reset(seed=seed, options=options)
    vobs, _ = venv.reset(seed=seed, options=options)
    parsed = plant.parse_options(options, 1)
    others = np.array([r for r in range(rows) if r != row], dtype=np.int64)
    plant.start(plant_rng, np.array([row]), parsed)  # our row draws its start from the env's stream
    plant.start(others_rng, others, parsed)
    single, batched, vector = [], [], []
    ends = {"fell": 0, "goal": 0, "truncated": 0, "reached": 0}
    done = True
    for k in range(3_000):
        if done:  # a start: a random or standard one, or half the time a few decimetres from the goal
            if rng.uniform() < 0.6:
                for p, r in ((env.plant, 0), (plant, row), (venv.plant, 0)):
                    _place(p, r, np.random.default_rng(k))
                obs, vobs = env.plant.observation_row(), venv.plant.observation()[0]
            assert_bits_equal(obs, plant.observation()[row], "observation after a start")
            assert_bits_equal(vobs, obs, "vector observation after a start")
        a = rng.uniform(-1.0, 1.0, 2).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        assert type(r) is float and type(term) is bool and trunc is False
        single.append(_record(obs, r, term, info, env.plant, 0))
        actions = rng.uniform(-1.0, 1.0, (rows, 2)).astype(np.float32)
        actions[row] = a
        want_r, want_term, fallen = plant.step(actions, plant_rng)
        batched.append(_record(plant.observation()[row], want_r[row], want_term[row],
                               {**{key: v[row] for key, v in plant.info(fallen).items()},
                                "action": plant.commanded()[row]}, plant, row))
        plant.start(others_rng, others[want_term[others]], parsed)  # the other rows ride on, from new starts
        vobs, vr, vterm, vtrunc, vinfo = venv.step(a[None])
        vector.append(_record(vobs[0], vr[0], vterm[0], {key: vinfo[key][0] for key in INFO_KEYS}, venv.plant, 0))
        truncated = env.plant.steps[0] >= max_steps
        assert vtrunc[0] == truncated
        done = term or truncated
        if done:
            ends["fell" if info["fell"] else "goal" if term else "truncated"] += 1
            ends["reached"] += info["is_success"]
            obs, info = env.reset(options=options)
            plant.start(plant_rng, np.array([row]), parsed)
            vobs, vr, vterm, vtrunc, _ = venv.step(a[None])  # the autoreset step: its action is ignored
            assert vr[0] == 0.0 and not vterm[0] and not vtrunc[0]
    _assert_streams_equal(single, batched, "single env vs a row of the batched plant")
    _assert_streams_equal(single, vector, "single env vs the vector env")
    assert ends["fell"] >= 10 and ends["truncated"] >= 3 and ends["reached"] >= 10, ends
    assert (ends["goal"] == ends["reached"]) if terminate_at_goal else ends["goal"] == 0


@pytest.mark.parametrize("change, reward, torque, batched_steps", [
    ({"omega_dot": math.inf}, "thesis", 0.3, 3), ({"theta": math.nan}, "lspi", 0.3, 3),
    ({"theta_dot": 1e300}, "lspi", 0.3, 3),  # finite, but the lspi reward's square overflows to inf
    ({"xf": math.inf}, "randlov", 0.3, 3),
    ({"omega_dot": 1e305}, "randlov", 0.3, 0),  # huge but finite: the row stays on floats
    ({"xb": 0.0, "yb": L}, "thesis", 0.0, 3),  # both tyres at one point: the wheelbase fix divides by 0
])
def test_single_env_steps_a_diverging_state_as_the_batched_plant(change, reward, torque, batched_steps, monkeypatch):
    env = BicycleEnv(reward=reward)
    plant = BicyclePlant(env.config, 1)
    env.reset(seed=17)
    plant_rng = np.random.default_rng(17)
    plant.start(plant_rng, np.arange(1))
    for field, value in change.items():
        getattr(env.plant.state, field)[0] = getattr(plant.state, field)[0] = value
    calls = []
    advance = env.plant.advance
    monkeypatch.setattr(env.plant, "advance", lambda *args: calls.append(1) or advance(*args))
    a = np.float32([torque, -0.2])
    with np.errstate(all="ignore"):
        for _ in range(3):
            obs, r, term, _, info = env.step(a)
            want_r, want_term, fallen = plant.step(a, plant_rng)
            np.testing.assert_array_equal(obs, plant.observation()[0])
            assert r == want_r[0] and math.isfinite(r) and term == want_term[0] == info["fell"] == fallen[0]
            for f in FIELDS:
                np.testing.assert_array_equal(getattr(env.plant.state, f), getattr(plant.state, f), f)
    assert len(calls) == batched_steps  # the steps where math raised or the row stopped being finite
