"""Variants of Fig. 4.4: other Δ rules (separate growth and decay, CVSD run length), one variable at a
time, several step magnitudes per decision, and skewed grids."""

import math

import gymnasium as gym
import numpy as np
import pytest
from test_controller import run  # step a 1×1 controller, (A, Δ) after each decision

from sb3_adelta import LSPI, AdaptiveDelta
from sb3_adelta.control.config import AdaptiveDeltaConfig
from sb3_adelta.control.skew import make_skew
from sb3_adelta.evaluation.episodes import evaluate_episodes
from sb3_adelta.evaluation.rollout import evaluate_linear_policies
from sb3_adelta.frontends.symmetry import mirror_of

RULES = {"K_up": 4.0, "K_down": 2.0, "run_length": 3}


def delta_rule(decisions, A0, delta0, K_up, K_down, run_length, delta_min, delta_max, A_res, A_min, A_max):
    """A literal scalar transcription: Δ·K_up after ``run_length`` equal decisions in a row, Δ / K_down
    otherwise, unchanged on the first decision (no e_{n−1}); then A moves as in Fig. 4.4."""
    A, delta, e_prev, run, out = A0, delta0, 0, 0, []
    for e in decisions:
        run = run + 1 if e == e_prev else 1
        if e_prev != 0:
            delta = delta * K_up if run >= run_length else delta / K_down
        delta = min(max(delta, delta_min), delta_max)
        A = min(max(A + e * delta * (A_max - A_min) / (A_res - 1), A_min), A_max)
        e_prev = e
        out.append((A, delta))
    return out


def assert_rollout_follows_the_env(env_id, kwargs, n_episodes, options=None, **fit):
    """A policy learned on the variant: the batched rollout and the gym vector env give the same episodes."""
    model = LSPI(env=gym.make(env_id, **kwargs), seed=0, **fit).learn(0, n_episodes=n_episodes)
    batched = evaluate_linear_policies(env_id, model.policy.weights[None], model.policy.basis, 4, horizon=400,
                                       env_kwargs=kwargs, options=options)
    single = evaluate_episodes(model, gym.make_vec(env_id, num_envs=4, **kwargs), horizon=400, options=options)
    for name in ("balancing_steps", "mean_abs_action", "action_tv_per_second", "switch_rate", "episode_return"):
        np.testing.assert_array_equal(batched.policy(0)[name], getattr(single, name), err_msg=name)


@pytest.mark.parametrize("integer_path", [None, False])
def test_separate_growth_and_decay_by_hand(integer_path):
    # unit levels: A = level; Δ doubles on a repeat and is divided by 4 on a flip
    ctrl = AdaptiveDelta(0.0, 255.0, initial_action=128.0, K_up=2.0, K_down=4.0, integer_path=integer_path)
    expected = [(129, 1), (131, 2), (135, 4), (143, 8), (141, 2), (137, 4), (138, 1)]
    assert run(ctrl, [+1, +1, +1, +1, -1, -1, +1]) == expected
    assert ctrl.integer_path == (integer_path is None)  # both factors are powers of two: exact shifts


@pytest.mark.parametrize("integer_path", [None, False])
def test_run_length_three_by_hand(integer_path):
    # CVSD: Δ grows only on the third equal decision in a row and decays on every other one
    ctrl = AdaptiveDelta(0.0, 255.0, initial_action=128.0, initial_delta=4.0, run_length=3,
                         integer_path=integer_path)
    expected = [(132, 4), (134, 2), (138, 4), (146, 8), (142, 4), (144, 2), (145, 1), (147, 2)]
    assert run(ctrl, [+1, +1, +1, +1, -1, +1, +1, +1]) == expected


@pytest.mark.parametrize("rules", [dict(K_up=1.5, K_down=3.0), dict(run_length=4, K=1.7),
                                   dict(K_up=2.5, K_down=1.25, run_length=3)])
def test_matches_the_literal_rule_on_random_streams(rules):
    rng = np.random.default_rng(7)
    decisions = rng.choice([-1, 1], size=3000, p=[0.4, 0.6]).tolist()
    ctrl = AdaptiveDelta(-20.0, 30.0, resolution=64, delta_max=32.0, initial_action=5.0, **rules)
    K = rules.get("K", 2.0)
    ref = delta_rule(decisions, 5.0, 1.0, rules.get("K_up", K), rules.get("K_down", K), rules.get("run_length", 2),
                     1.0, 32.0, 64, -20.0, 30.0)
    np.testing.assert_allclose(np.array(run(ctrl, decisions)), np.array(ref), rtol=0, atol=1e-9)
    assert np.array(ref)[:, 1].max() == 32.0  # the stream reaches Δmax, so the clipping is tested too


def test_default_rule_is_fig_4_4_to_the_bit():
    rng = np.random.default_rng(3)
    default, explicit = AdaptiveDelta(-1.0, 1.0), AdaptiveDelta(-1.0, 1.0, K_up=2.0, K_down=2.0, run_length=2)
    for ctrl in (default, explicit):
        ctrl.reset(8)
    for _ in range(2000):
        e = rng.choice([-1, 1], size=(8, 1))
        assert np.array_equal(default.step(e), explicit.step(e))
        assert np.array_equal(default.delta, explicit.delta)


def test_integer_and_float_paths_agree_for_every_rule():
    rng = np.random.default_rng(0)
    low, high = np.array([-2.0, 0.0]), np.array([2.0, 10.0])
    fast = AdaptiveDelta(low, high, delta_max=64.0, **RULES)
    slow = AdaptiveDelta(low, high, delta_max=64.0, integer_path=False, **RULES)
    assert fast.integer_path and not slow.integer_path
    fast.reset(16)
    slow.reset(16)
    e = rng.choice([-1, 1], size=(16, 2))
    for t in range(10000):
        e = np.where(rng.random((16, 2)) < 0.3, -e, e)
        assert np.array_equal(fast.step(e), slow.step(e)), t
        assert np.array_equal(fast.delta, slow.delta), t
        if t == 5000:  # rows reset and dropped keep the run length of their own
            fast.reset_rows([3, 7])
            slow.reset_rows([3, 7])


def test_non_power_of_two_factors_take_the_float_path():
    assert not AdaptiveDelta(-1, 1, K_up=3.0).integer_path
    with pytest.raises(ValueError, match="K_up and K_down"):
        AdaptiveDelta(-1, 1, K_down=1.5, integer_path=True)


@pytest.mark.parametrize("kwargs, name", [
    (dict(K_up=1.0), "K_up"), (dict(K_down=0.5), "K_down"), (dict(K_up=math.inf), "K_up"),
    (dict(K_down="2"), "K_down"), (dict(run_length=1), "run_length"), (dict(run_length=2.5), "run_length"),
    (dict(run_length=True), "run_length"),
    (dict(magnitudes=()), "magnitudes"), (dict(magnitudes=(1, 0)), "magnitudes"),
    (dict(magnitudes=(2, 2)), "magnitudes"), (dict(magnitudes="ab"), "magnitudes"),
    (dict(magnitudes=(1, math.nan)), "magnitudes"),
])
def test_bad_rules_are_refused_by_name(kwargs, name):
    with pytest.raises(ValueError, match=name):
        AdaptiveDelta(-1.0, 1.0, **kwargs)
    with pytest.raises(ValueError, match=name):
        gym.make("AdaptiveDeltaPendulum-v0", **kwargs)


def test_rules_reach_the_registered_ids_vector_envs_and_copies():
    env = gym.make("AdaptiveDeltaBicycle-v0", **RULES)
    venv = gym.make_vec("AdaptiveDeltaBicycle-v0", num_envs=3, vectorization_mode="vector_entry_point", **RULES)
    for ctrl in (env.get_wrapper_attr("controller"), venv.controller, venv.front_end.fresh(5).controller):
        assert (ctrl.K_up, ctrl.K_down, ctrl.run_length) == (4.0, 2.0, 3)
    # the single env and one row of the vector env step the same controller sequence
    env.reset(seed=1)
    venv.reset(seed=1)
    actions = np.random.default_rng(2).integers(0, 4, size=40)
    for a in actions:
        _, _, _, _, info = env.step(int(a))
        _, _, _, _, vinfo = venv.step(np.full(3, a))
        np.testing.assert_array_equal(info["delta"], vinfo["delta"][0])
        np.testing.assert_array_equal(info["action"], vinfo["action"][0])


def test_batched_rollout_follows_the_env_under_a_run_length_rule():
    starts = np.random.default_rng(3).uniform(-0.2, 0.2, size=(4, 2))
    assert_rollout_follows_the_env("AdaptiveDeltaPendulum-v0", {"noise": 0.0, "run_length": 3, "K_down": 4.0}, 60,
                                   options={"state": starts})


def test_one_variable_at_a_time_by_hand():
    # unit levels on two variables; the one that does not decide keeps A, Δ and e_prev
    ctrl = AdaptiveDelta([0.0, 0.0], [255.0, 255.0], initial_action=128.0)
    steps = [(0, +1), (0, +1), (1, -1), (0, +1), (1, -1), (0, -1)]
    expected = [((129, 128), (1, 1)), ((131, 128), (2, 1)), ((131, 127), (2, 1)), ((135, 127), (4, 1)),
                ((135, 125), (4, 2)), ((133, 125), (2, 2))]
    for (j, e), (A, delta) in zip(steps, expected, strict=True):
        active = np.arange(2)[None] == j
        ctrl.step(np.where(active, e, -e), active=active)  # the inactive variable's decision is ignored
        assert tuple(ctrl.A[0]) == A and tuple(ctrl.delta[0]) == delta
    assert tuple(ctrl.e_prev[0]) == (-1, -1)


def test_one_at_a_time_front_end_is_four_actions_on_the_bicycle():
    env = gym.make("AdaptiveDeltaBicycle-v0", decisions="one-at-a-time", noise=0.0)
    assert env.action_space == gym.spaces.Discrete(4)
    env.reset(seed=0)
    ctrl = env.get_wrapper_attr("controller")
    A0 = ctrl.A[0].astype(np.float32)  # info["action"] is what the plant was given: float32
    _, _, _, _, info = env.step(1)  # increase τ only
    assert info["action"][0] > A0[0] and info["action"][1] == A0[1]
    tau = info["action"][0]
    _, _, _, _, info = env.step(2)  # decrease d only: τ keeps its A
    assert info["action"][1] < A0[1] and info["action"][0] == tau
    with pytest.raises(ValueError, match="action must be an integer in \\[0, 4\\)"):
        env.step(4)
    with pytest.raises(ValueError, match="one-at-a-time"):
        gym.make("AdaptiveDeltaBicycle-v0", decisions="one-at-a-time", action_space="multibinary")
    with pytest.raises(ValueError, match="decisions"):
        gym.make("AdaptiveDeltaBicycle-v0", decisions="two")


def test_batched_rollout_follows_the_env_one_variable_at_a_time():
    assert_rollout_follows_the_env("AdaptiveDeltaBicycle-v0", {"noise": 0.0, "decisions": "one-at-a-time"}, 300,
                                   gamma=0.8)


@pytest.mark.parametrize("integer_path", [None, False])
def test_several_magnitudes_by_hand(integer_path):
    # A moves by e · magnitude · Δ; Δ adapts on the sign alone
    ctrl = AdaptiveDelta(0.0, 255.0, initial_action=128.0, magnitudes=(1, 4), integer_path=integer_path)
    expected = [(129, 1), (137, 2), (153, 4), (151, 2), (135, 4)]
    for (e, m), (A, delta) in zip([(1, 0), (1, 1), (1, 1), (-1, 0), (-1, 1)], expected, strict=True):
        ctrl.step(np.array([[e]]), magnitude=np.array([[m]]))
        assert (ctrl.A[0, 0], ctrl.delta[0, 0]) == (A, delta)
    assert ctrl.integer_path == (integer_path is None)


def test_without_a_magnitude_index_the_first_multiplier_applies():
    ctrl = AdaptiveDelta(0.0, 255.0, initial_action=128.0, magnitudes=(2, 8))
    assert ctrl.step([[1]])[0, 0] == 130 and ctrl.step([[1]], magnitude=[[1]])[0, 0] == 146  # 2·1, then 8·2


def test_constant_delta_with_magnitudes_has_no_hidden_state():
    # the thesis's non-adaptive multi-step scheme: each step moves A by e · magnitude · Δ0, whatever came before
    ctrl = AdaptiveDelta(0.0, 255.0, initial_action=128.0, mode="constant", initial_delta=2.0, magnitudes=(1, 3, 9))
    rng = np.random.default_rng(0)
    e, m = rng.choice([-1, 1], size=30), rng.integers(0, 3, size=30)
    levels = [ctrl.step(np.array([[ei]]), magnitude=np.array([[mi]]))[0, 0] for ei, mi in zip(e, m, strict=True)]
    np.testing.assert_array_equal(levels, np.clip(128 + np.cumsum(e * np.array([1, 3, 9])[m] * 2), 0, 255))


def test_paths_agree_with_magnitudes_and_every_rule():
    rng = np.random.default_rng(4)
    kwargs = dict(delta_max=32.0, magnitudes=(1, 2, 8), **RULES)
    fast, slow = AdaptiveDelta([-1.0, 0.0], [1.0, 5.0], **kwargs), AdaptiveDelta(
        [-1.0, 0.0], [1.0, 5.0], integer_path=False, **kwargs)
    assert fast.integer_path and not slow.integer_path
    fast.reset(8)
    slow.reset(8)
    for t in range(5000):
        e, m = rng.choice([-1, 1], size=(8, 2)), rng.integers(0, 3, size=(8, 2))
        active = rng.random((8, 2)) < 0.7
        assert np.array_equal(fast.step(e, magnitude=m, active=active), slow.step(e, magnitude=m, active=active)), t


def test_magnitudes_reach_the_ids_and_their_action_spaces():
    assert gym.make("AdaptiveDeltaBicycle-v0", magnitudes=(1, 4)).action_space == gym.spaces.Discrete(16)
    assert gym.make("AdaptiveDeltaPendulum-v0", magnitudes=(1, 4, 16)).action_space == gym.spaces.Discrete(6)
    env = gym.make("AdaptiveDeltaBicycle-v0", magnitudes=(1, 2), decisions="one-at-a-time", noise=0.0)
    assert env.action_space == gym.spaces.Discrete(8)
    env.reset(seed=0)
    A0 = env.get_wrapper_attr("controller").level[0].copy()
    env.step(3)  # variable 0 (τ), magnitude index 1 (×2), increase: 2 · Δ0 = 64 levels; d keeps its level
    level = env.get_wrapper_attr("controller").level[0]
    assert level[0] - A0[0] == 2 * 32 and level[1] == A0[1]


def test_magnitudes_need_a_discrete_action_space_and_valid_indices():
    with pytest.raises(ValueError, match="action_space='discrete'"):
        gym.make("AdaptiveDeltaBicycle-v0", magnitudes=(1, 4), action_space="multibinary")
    with pytest.raises(ValueError, match="magnitude must be integers in \\[0, 2\\)"):
        AdaptiveDelta(-1.0, 1.0, magnitudes=(1, 4)).step([[1]], magnitude=[[2]])


def test_batched_rollout_follows_the_env_with_magnitudes():
    starts = np.random.default_rng(5).uniform(-0.2, 0.2, size=(4, 2))
    assert_rollout_follows_the_env("AdaptiveDeltaPendulum-v0", {"noise": 0.0, "magnitudes": (1, 4)}, 60,
                                   options={"state": starts})


@pytest.mark.parametrize("spec", [("mu-law", 100.0), ("power", 3.0), "mu-law"])
def test_named_skews_are_odd_increasing_and_invert(spec):
    f = make_skew(spec, 256)
    x = np.linspace(-1.0, 1.0, 1001)
    y = f(x)
    assert f.odd and np.array_equal(f(-x), -y) and y[0] == -1.0 and y[-1] == 1.0 and np.all(np.diff(y) > 0)
    np.testing.assert_allclose(f.inverse(y), x, atol=1e-12)
    assert abs(f(np.array([0.5]))[0]) < 0.5  # finer steps near the centre


@pytest.mark.parametrize("integer_path", [None, False])
def test_a_skewed_grid_means_mid_plus_f_of_the_level(integer_path):
    # constant Δ of one level from the bottom: every level of R = 16 is visited once
    ctrl = AdaptiveDelta(-2.0, 6.0, resolution=16, mode="constant", initial_action=-2.0, skew=("power", 2.0),
                         integer_path=integer_path)
    seen = [ctrl.A[0, 0]] + [ctrl.step([[1]])[0, 0] for _ in range(15)]
    x = (np.arange(16) - 7.5) / 7.5
    np.testing.assert_array_equal(seen, np.where(x >= 1, 6.0, np.where(x <= -1, -2.0, 2.0 + np.sign(x) * x**2 * 4)))
    assert ctrl.level[0, 0] == 15 and ctrl.integer_path == (integer_path is None)


def test_initial_action_is_found_on_the_skewed_grid():
    ctrl = AdaptiveDelta(-1.0, 1.0, resolution=257, delta_max=256, skew=("power", 2.0), initial_action=0.25)
    assert ctrl.level[0, 0] == 192 and ctrl.A[0, 0] == 0.25 and ctrl.integer_path


def test_integer_and_float_paths_agree_on_a_skewed_grid():
    rng = np.random.default_rng(9)
    fast = AdaptiveDelta(-3.0, 3.0, skew=("mu-law", 50.0), **RULES)
    slow = AdaptiveDelta(-3.0, 3.0, skew=("mu-law", 50.0), integer_path=False, **RULES)
    fast.reset(8)
    slow.reset(8)
    for t in range(3000):
        e = rng.choice([-1, 1], size=(8, 1))
        assert np.array_equal(fast.step(e), slow.step(e)), t


def test_a_users_skew_is_checked_and_only_an_odd_one_has_a_mirror():
    # x * x * x, not x**3: numpy's SIMD power (AVX-512) is not odd to the bit, a product is
    cube = make_skew(lambda x: x * x * x, 256)
    assert cube.odd and cube.inverse(np.array([0.125]))[0] == pytest.approx(0.5, abs=1e-15)
    env = gym.make("AdaptiveDeltaPendulum-v0", skew=lambda x: (np.exp(x) - np.exp(-1)) * 2 / (np.e - np.exp(-1)) - 1)
    env.reset(seed=0)
    env.step(1)  # a skew that is not odd still controls the plant
    with pytest.raises(ValueError, match="not odd"):
        mirror_of(env)
    mirror_of(gym.make("AdaptiveDeltaPendulum-v0", skew=lambda x: x * x * x))  # an odd one has its mirror


@pytest.mark.parametrize("skew, message", [
    ("a-law", "skew must be"), (("power", 0.0), "parameter > 0"), (("mu-law", math.inf), "parameter > 0"),
    (lambda x: -x, "strictly increasing"), (lambda x: 0.5 * x, "map -1 to -1"), (lambda x: x[:3], "same shape"),
    (lambda x: 1 / 0, "failed"), (("power", 2, 3), "skew must be"),
    (lambda x: np.where(x > 0.5, x * 1e308 * 10, x), "finite"),
])
def test_bad_skews_are_refused_by_name(skew, message):
    with pytest.raises(ValueError, match=message):
        AdaptiveDelta(-1.0, 1.0, skew=skew)


def _off_the_probe(x):
    """x on an evenly spaced probe of 4097 points of [-1, 1], -0.9 x elsewhere: decreasing between them."""
    on = np.isclose((x + 1) * 2048, np.rint((x + 1) * 2048), rtol=0, atol=1e-12)
    return np.where(on, x, -0.9 * x)


@pytest.mark.parametrize("skew, resolution", [
    (("power", 1e300), 256),  # every inner level is 0.0: three distinct actions
    (("power", 1e-300), 256),  # every inner level is ±1.0: two distinct actions
    (("power", 60.0), 2**21),  # distinct on 256 levels, collapses near the centre of a fine grid
    (_off_the_probe, 255),  # increasing on a probe of points, not on the grid's own levels
])
def test_skews_whose_levels_collapse_or_turn_back_are_refused(skew, resolution):
    with pytest.raises(ValueError, match="strictly increasing with distinct values"):
        AdaptiveDeltaConfig(skew=skew, resolution=resolution)


def test_every_accepted_skew_moves_A_up_on_increase():
    # the property the check protects: each "increase" of one level gives a larger action
    for skew in (("power", 40.0), ("power", 0.05), ("mu-law", 1e6), lambda x: x**3):
        ctrl = AdaptiveDelta(-1.0, 1.0, resolution=256, mode="constant", initial_action=-1.0, skew=skew)
        seen = [ctrl.A[0, 0]] + [ctrl.step([[1]])[0, 0] for _ in range(255)]
        assert np.all(np.diff(seen) > 0), skew


def test_a_skew_function_needs_a_grid_it_can_check_and_a_named_one_is_checked_on_windows():
    with pytest.raises(ValueError, match=r"resolution <= 2\*\*20"):
        AdaptiveDeltaConfig(skew=lambda x: x**3, resolution=2**21)
    assert AdaptiveDeltaConfig(skew=("mu-law", 255.0), resolution=2**32).skew == ["mu-law", 255.0]


def test_batched_rollout_follows_the_env_on_a_skewed_grid():
    starts = np.random.default_rng(6).uniform(-0.2, 0.2, size=(4, 2))
    assert_rollout_follows_the_env("AdaptiveDeltaPendulum-v0", {"noise": 0.0, "skew": ("mu-law", 50.0)}, 60,
                                   options={"state": starts})
