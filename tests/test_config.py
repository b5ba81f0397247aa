"""One owner per setting: AdaptiveDeltaConfig is validated once, every front end derives from it, an id's
Δ0 lives in its record, and the learners take the thesis's settings from the id's record."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

from sb3_adelta import FQI, LSPI, AdaptiveDelta, AdaptiveDeltaConfig, AdaptiveDeltaVectorWrapper, AdaptiveDeltaWrapper
from sb3_adelta.control.config import SETTINGS
from sb3_adelta.registration import ENV_SPECS, env_ids, env_spec


def test_the_defaults_are_fig_4_4_and_resolve_as_the_thesis_says():
    c = AdaptiveDeltaConfig()
    assert (c.resolution, c.K, c.run_length, c.magnitudes, c.mode) == (256, 2.0, 2, (1,), "adaptive")
    assert c.factors == (2.0, 2.0) and c.deltas == (1.0, 256.0, 1.0)  # Δmax = R, Δ0 = Δmin
    assert AdaptiveDeltaConfig(K=1.5, K_up=3.0).factors == (3.0, 1.5)
    assert AdaptiveDeltaConfig(resolution=64, initial_delta=8).deltas == (1.0, 64.0, 8.0)


def test_a_config_is_frozen_and_normalised_once():
    c = AdaptiveDeltaConfig(magnitudes=[1, 4], observe=["e_prev", "action"], skew=("mu-law", 8), initial_action=[0, 1])
    assert c.magnitudes == (1, 4) and c.observe == ("action", "e_prev") and c.initial_action == (0.0, 1.0)
    assert c.skew == ["mu-law", 8.0]
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.K = 3.0  # type: ignore[misc]
    assert c == AdaptiveDeltaConfig(**c.kwargs()) and hash(AdaptiveDeltaConfig()) == hash(AdaptiveDeltaConfig())


@pytest.mark.parametrize("settings,message", [
    ({"resolution": 1}, "resolution must be an integer in"),
    ({"K": 1.0}, "K must be a finite number > 1"),
    ({"K_down": float("nan")}, "K_down must be a finite number > 1"),
    ({"run_length": 1}, "run_length must be an integer >= 2"),
    ({"delta_min": 4.0, "delta_max": 2.0}, "delta_min must be <= delta_max"),
    ({"initial_delta": 300.0}, r"initial_delta must lie in \[delta_min, delta_max\] = \[1.0, 256.0\]"),
    ({"mode": "fast"}, "mode must be one of"),
    ({"magnitudes": [1, 1]}, "magnitudes must be a non-empty sequence of distinct"),
    ({"observe": "action"}, "observe must be a sequence of distinct names"),
    ({"action_space": "box"}, "action_space must be one of"),
    ({"decisions": "one-at-a-time", "action_space": "multibinary"}, "it needs action_space='discrete'"),
    ({"magnitudes": [1, 4], "action_space": "multibinary"}, "they need action_space='discrete'"),
    ({"skew": ("mu-law", -1.0)}, "mu"),
    ({"initial_action": [0.0, float("inf")]}, "initial_action must be a finite number"),
])
def test_bad_settings_are_refused_naming_the_setting(settings, message):
    with pytest.raises(ValueError, match=message):
        AdaptiveDeltaConfig(**settings)


def test_replace_validates_again_and_names_unknown_settings():
    c = AdaptiveDeltaConfig(resolution=64)
    assert c.replace(K=4.0).K == 4.0 and c.replace(K=4.0).resolution == 64 and c.K == 2.0
    with pytest.raises(ValueError, match="initial_delta must lie"):
        c.replace(initial_delta=128.0)
    with pytest.raises(TypeError, match=r"unknown adaptive-delta setting\(s\) \['Kp'\]; valid: resolution, K"):
        c.replace(Kp=2.0)
    with pytest.raises(TypeError, match="unknown adaptive-delta setting"):
        AdaptiveDelta(-1.0, 1.0, Kp=2.0)
    assert AdaptiveDeltaConfig.make({"K": 3.0}, resolution=8) == AdaptiveDeltaConfig(K=3.0, resolution=8)
    with pytest.raises(TypeError, match="config must be an AdaptiveDeltaConfig"):
        AdaptiveDeltaConfig.make(3)


def test_the_controller_the_wrappers_and_the_vector_wrapper_derive_from_one_config():
    config = AdaptiveDeltaConfig(resolution=64, K_up=4.0, K_down=2.0, observe=("action", "delta"), initial_delta=4.0)
    base = gym.make("Pendulum-v1")
    by_config = AdaptiveDeltaWrapper(base, config)
    by_kwargs = AdaptiveDeltaWrapper(gym.make("Pendulum-v1"), resolution=64, K_up=4.0, K_down=2.0,
                                     observe=("action", "delta"), initial_delta=4.0)
    vector = AdaptiveDeltaVectorWrapper(gym.make_vec("Pendulum-v1", num_envs=3, vectorization_mode="sync"), config)
    for env in (by_config, by_kwargs, vector):
        c = env.controller
        assert env.front_end.config == config and c.config == config
        assert (c.resolution, c.K_up, c.K_down, c.initial_delta, env.front_end.observe) == (
            64, 4.0, 2.0, 4.0, ("action", "delta"))
    # a config with settings by name on top: the names win
    assert AdaptiveDeltaWrapper(gym.make("Pendulum-v1"), config, resolution=128).controller.resolution == 128
    # the recorded constructor arguments are the config's settings, and make the same wrapper again
    recorded = by_config.spec.additional_wrappers[-1].kwargs
    assert {k: recorded[k] for k in SETTINGS} == config.kwargs() and recorded["mirror_observation"] is None
    again = gym.make(by_config.spec)
    assert again.get_wrapper_attr("front_end").config == config
    a, b = by_config, again
    a.reset(seed=3), b.reset(seed=3)
    for action in np.random.default_rng(0).integers(0, 2, 50):
        assert np.array_equal(a.step(int(action))[0], b.step(int(action))[0])


def test_each_adaptive_delta_id_sets_its_delta0_once_in_its_record():
    for env_id in env_ids(front_end="adaptive-delta"):
        spec = env_spec(env_id)
        expected = AdaptiveDeltaConfig(initial_delta=32.0)
        if spec.array_kwarg is not None:  # the pendulum array's n decisions: MultiBinary(n) for every n
            expected = expected.replace(action_space="multibinary")
        assert spec.controller == expected
        env = gym.make(env_id)
        assert env.get_wrapper_attr("front_end").config == spec.controller
        assert gym.make(env_id, K=1.5).get_wrapper_attr("controller").config == spec.controller.replace(K=1.5)
        venv = gym.make_vec(env_id, num_envs=2, K_up=4.0)
        assert venv.front_end.config == spec.controller.replace(K_up=4.0)
    for spec in ENV_SPECS.values():
        assert (spec.controller is not None) == (spec.front_end == "adaptive-delta")


def test_the_learners_take_the_thesis_settings_from_the_ids_record():
    bicycle, pendulum = env_spec("AdaptiveDeltaBicycle-v0"), env_spec("DiscretePendulum-v0")
    assert (bicycle.gamma, bicycle.n_episodes, bicycle.fqi_iterations) == (0.8, 15000, 50)
    assert (pendulum.gamma, pendulum.n_episodes, pendulum.fqi_iterations) == (0.95, 1000, 20)
    lspi = LSPI(env="AdaptiveDeltaBicycle-v0")
    assert lspi.gamma == 0.8 and lspi.collection_max_episode_steps == 15
    assert lspi.collection_options == {"start": "random"}
    assert lspi.basis.config()["type"] == "bicycle"
    assert FQI(env="AdaptiveDeltaBicycle-v0").n_iterations == 50 and FQI(env="DiscretePendulum-v0").n_iterations == 20
    # an explicit argument always wins
    explicit = FQI(env="AdaptiveDeltaBicycle-v0", gamma=0.9, n_iterations=7, collection_max_episode_steps=30)
    assert (explicit.gamma, explicit.n_iterations, explicit.collection_max_episode_steps) == (0.9, 7, 30)
    # a user's env gets the generic defaults
    from sb3_adelta.frontends.wrappers import DiscreteActionSetWrapper

    user = DiscreteActionSetWrapper(gym.make("Pendulum-v1"), [[-2.0], [0.0], [2.0]])
    own = LSPI(env=user)
    assert own.gamma == 0.95 and own.collection_max_episode_steps is None
    assert FQI(env=user).n_iterations == 20


def test_learn_zero_collects_the_thesis_number_of_episodes(monkeypatch):
    from sb3_adelta.learners import linear_q

    counts = []
    real = linear_q.collect_random
    monkeypatch.setattr(linear_q, "collect_random", lambda *a, **k: counts.append(k["n_episodes"]) or real(*a, **k))
    LSPI(env="DiscretePendulum-v0", seed=0, max_iterations=1).learn(0)
    LSPI(env="DiscretePendulum-v0", seed=0, max_iterations=1, n_episodes=20).learn(0)
    assert counts == [1000, 20]
    from sb3_adelta.frontends.wrappers import DiscreteActionSetWrapper

    user = DiscreteActionSetWrapper(gym.make("Pendulum-v1"), [[-2.0], [0.0], [2.0]])
    with pytest.raises(ValueError, match="learn\\(0\\) collects the thesis's number of episodes on a registered id"):
        LSPI(env=user).learn(0)


@pytest.mark.parametrize("settings", [
    {"delta_max": 2**63, "initial_delta": 1},
    {"delta_max": 2**62, "magnitudes": (1, 4)},
    {"delta_max": 2.0**1000},
    {"magnitudes": (1, 2**62)},
    {"resolution": 2**32, "delta_max": 2**53},
])
def test_moves_beyond_2_52_levels_are_refused_with_the_bound(settings):
    with pytest.raises(ValueError, match=r"max\(magnitudes\) \* delta_max must be <= 2\*\*52 levels"):
        AdaptiveDeltaConfig(**settings)


def test_moves_below_2_minus_20_levels_are_refused_with_the_bound():
    with pytest.raises(ValueError, match=r"min\(magnitudes\) \* delta_min must be >= 2\*\*-20 levels"):
        AdaptiveDeltaConfig(delta_min=2.0**-21, initial_delta=1.0)
    with pytest.raises(ValueError, match=r"2\*\*-20"):
        AdaptiveDeltaConfig(delta_min=2.0**-18, magnitudes=(0.125, 1.0), initial_delta=1.0)


def test_an_id_refuses_an_overflowing_delta_max_by_name():
    with pytest.raises(ValueError, match=r"delta_max must be <= 2\*\*52"):
        gym.make("AdaptiveDeltaPendulum-v0", delta_max=2**63, initial_delta=1)


@pytest.mark.parametrize("integer_path, K", [(True, 2.0), (False, 3.0)])
def test_the_largest_accepted_move_runs_to_the_bounds_without_overflow(integer_path, K):
    # the finest grid and Δmax = 2**52 levels: 70 increases, then 70 decreases
    c = AdaptiveDelta(-1.0, 1.0, resolution=2**32, delta_max=2**52, K=K, integer_path=integer_path)
    for e, bound in ((1, 1.0), (-1, -1.0)):
        for _ in range(70):
            A = c.step(np.array([[e]]))
            assert np.all(c.delta >= c.delta_min) and np.all(c.delta <= 2**52)
        assert A[0, 0] == bound and c.level[0, 0] == (2**32 - 1 if bound > 0 else 0)


def test_the_smallest_accepted_move_moves_A_at_the_far_end_of_the_finest_grid():
    # float path: levels counted from the centre, up to 2**31 away, where float64's spacing is 2**-21
    c = AdaptiveDelta(-1.0, 1.0, resolution=2**32, delta_min=2.0**-20, initial_delta=2.0**-20,
                      initial_action=0.999999)
    assert not c.integer_path
    before = c.level.copy()
    for e in (-1, 1, -1, 1):  # alternating decisions keep Δ at Δmin
        level = c.level.copy()
        c.step(np.array([[e]]))
        assert c.level[0, 0] - level[0, 0] == e * 2.0**-20
    assert c.level[0, 0] == before[0, 0]
