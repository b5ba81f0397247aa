"""Basis functions of the linear-Q learners against hand computations of the thesis's definitions.

RBF sets: §5.1.1 (2-D pendulum, 10 per action) and §5.1.2 (3-D pendulum with the force, 28 per
action); the bicycle's 29 polynomial terms: §5.2 (and LSPI's 20 riding terms without τ and v).
"""

import itertools
import json
import math

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3 import DQN

import sb3_adelta  # noqa: F401  (registers the ids)
from sb3_adelta import AdaptiveDeltaWrapper
from sb3_adelta.learners.dqn_linear import BasisFeatures, LinearDQNPolicy
from sb3_adelta.linear.basis import (
    BICYCLE_SCALES,
    BicycleBasis,
    PolynomialBasis,
    RBFBasis,
    basis_for_env,
    basis_for_space,
    basis_from_config,
    default_basis,
    make_basis,
    pendulum_basis,
)

Q = math.pi / 4


def hand_rbf(obs, centers, scales, sigma2=1.0):
    """1 followed by exp(−Σ((s_j−μ_j)/scale_j)²/(2σ²)) over itertools.product(*centers), plain Python."""
    rows = []
    for s in obs:
        row = [1.0]
        for mu in itertools.product(*centers):
            d2 = sum(((float(s[j]) - mu[j]) / scales[j]) ** 2 for j in range(len(mu)))
            row.append(math.exp(-d2 / (2.0 * sigma2)))
        rows.append(row)
    return np.array(rows)


def psi_bar(psi):
    return math.pi - psi if psi > 0 else -math.pi - psi


def hand_bicycle_29(o):
    t, td, w, wd, _wdd, psi, tau, v = (float(x) for x in o)
    pb = psi_bar(psi)
    return [
        1.0, w, wd, w**2, wd**2, w * wd, v, v * w, v * wd, v * w * wd,
        t, td, t**2, td**2, t * td, tau, tau * t, tau * td, tau * t * td,
        w * t, w * t**2, w**2 * t, tau * v, psi, psi**2, psi * t, pb, pb**2, pb * t,
    ]


def hand_bicycle_20(o):
    t, td, w, wd, _wdd, psi = (float(x) for x in o)
    pb = psi_bar(psi)
    return [
        1.0, w, wd, w**2, wd**2, w * wd,
        t, td, t**2, td**2, t * td,
        w * t, w * t**2, w**2 * t, psi, psi**2, psi * t, pb, pb**2, pb * t,
    ]


def bicycle_obs(n, dim, seed=0):
    rng = np.random.default_rng(seed)
    obs = np.column_stack([
        rng.uniform(-1.3, 1.3, n),  # θ
        rng.normal(0, 2, n),  # θ̇
        rng.uniform(-0.5, 0.5, n),  # ω
        rng.normal(0, 1, n),  # ω̇
        rng.normal(0, 5, n),  # ω̈
        rng.uniform(-math.pi, math.pi, n),  # ψ
        rng.uniform(-2, 2, n),  # τ
        rng.uniform(-0.02, 0.02, n),  # v
    ])[:, :dim]
    obs[0, 5], obs[1, 5] = 0.7, -0.7  # one of each branch of ψ̄ for sure
    return obs


def pendulum_obs(n, with_force, max_force=50.0, seed=0):
    rng = np.random.default_rng(seed)
    cols = [rng.uniform(-1.5, 1.5, n), rng.normal(0, 2, n)]
    if with_force:
        cols.append(rng.uniform(-max_force, max_force, n))
    return np.column_stack(cols)


# ------------------------------------------------------------------ RBF (thesis §5.1.1, §5.1.2)
def test_rbf_2d_pendulum_set_matches_hand_computation():
    b = pendulum_basis(False)
    obs = pendulum_obs(50, with_force=False)
    expected = hand_rbf(obs, [[-Q, 0.0, Q], [-1.0, 0.0, 1.0]], [1.0, 1.0])
    assert b.n_features == 10 and b.obs_dim == 2
    assert expected.shape == (50, 10)
    np.testing.assert_allclose(b.features(obs), expected, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("force", [50.0, 100.0])
def test_rbf_3d_pendulum_set_matches_hand_computation(force):
    b = pendulum_basis(True, force)
    obs = pendulum_obs(50, with_force=True, max_force=force)
    expected = hand_rbf(obs, [[-Q, 0.0, Q], [-2.5, 0.0, 2.5], [-force, 0.0, force]], [Q, 2.5, force])
    assert b.n_features == 28 and b.obs_dim == 3
    np.testing.assert_allclose(b.features(obs), expected, rtol=1e-12, atol=1e-15)


def test_rbf_at_a_centre_is_one_there_and_grid_order_is_product_order():
    b = pendulum_basis(True, 50.0)
    for i, mu in enumerate(itertools.product([-Q, 0.0, Q], [-2.5, 0.0, 2.5], [-50.0, 0.0, 50.0])):
        f = b.features(np.array(mu))[0]
        assert f[0] == 1.0
        assert f[1 + i] == pytest.approx(1.0)
        assert np.argmax(f[1:]) == i


def test_rbf_dims_obs_dim_and_no_constant():
    b = RBFBasis([[0.0, 1.0], [2.0]], scales=[2.0, 0.5], sigma2=0.7, dims=[3, 1], obs_dim=5, constant=False)
    obs = np.random.default_rng(1).normal(size=(7, 5))
    expected = hand_rbf(obs[:, [3, 1]], [[0.0, 1.0], [2.0]], [2.0, 0.5], sigma2=0.7)[:, 1:]
    assert b.n_features == 2 and b.obs_dim == 5
    np.testing.assert_allclose(b.features(obs), expected, rtol=1e-12)
    with pytest.raises(ValueError, match="shape"):
        b.features(np.zeros((3, 4)))


# ------------------------------------------------------------------ bicycle (thesis §5.2)
def test_bicycle_thesis_basis_is_the_29_terms_in_order():
    b = BicycleBasis("thesis", scaled=False)
    obs = bicycle_obs(40, 8)
    expected = np.array([hand_bicycle_29(o) for o in obs])
    assert b.n_features == 29 and b.obs_dim == 8 and expected.shape == (40, 29)
    np.testing.assert_allclose(b.features(obs), expected, rtol=1e-12, atol=1e-15)


def test_bicycle_lspi_basis_is_the_20_terms_without_tau_and_v():
    b = BicycleBasis("lspi", scaled=False)
    obs = bicycle_obs(40, 6)
    expected = np.array([hand_bicycle_20(o) for o in obs])
    assert b.n_features == 20 and b.obs_dim == 6
    np.testing.assert_allclose(b.features(obs), expected, rtol=1e-12, atol=1e-15)
    with pytest.raises(ValueError):
        b.features(bicycle_obs(3, 8))


@pytest.mark.parametrize("terms,dim", [("thesis", 8), ("lspi", 6)])
def test_bicycle_ignores_omega_ddot(terms, dim):
    b = BicycleBasis(terms)
    obs = bicycle_obs(20, dim)
    other = obs.copy()
    other[:, 4] = np.random.default_rng(5).normal(0, 100, len(obs))
    np.testing.assert_array_equal(b.features(obs), b.features(other))


@pytest.mark.parametrize("terms,dim", [("thesis", 8), ("lspi", 6)])
def test_scaled_bicycle_terms_are_the_raw_terms_times_a_constant_each(terms, dim):
    # each monomial of the scaled variables is the raw monomial over the product of its scales, so
    # a fitted Q (and its greedy policy) is the same up to the solve's conditioning
    raw, scaled = BicycleBasis(terms, scaled=False), BicycleBasis(terms)
    factor = np.prod(np.array(BICYCLE_SCALES, dtype=np.float64) ** -raw.exponents, axis=1)
    obs = bicycle_obs(40, dim)
    np.testing.assert_allclose(scaled.features(obs), raw.features(obs) * factor, rtol=1e-12, atol=0)
    assert scaled.config()["scaled"] and not raw.config()["scaled"]


def test_bicycle_psi_bar_branches():
    b = BicycleBasis("thesis", scaled=False)
    obs = np.zeros((2, 8))
    obs[:, 0] = 0.5  # θ, so that ψ̄θ is visible
    obs[:, 5] = [1.0, -1.0]
    f = b.features(obs)
    np.testing.assert_allclose(f[:, 26], [math.pi - 1.0, -math.pi + 1.0])
    np.testing.assert_allclose(f[:, 27], [(math.pi - 1.0) ** 2, (math.pi - 1.0) ** 2])
    np.testing.assert_allclose(f[:, 28], [0.5 * (math.pi - 1.0), 0.5 * (-math.pi + 1.0)])
    obs[:, 5] = [0.0, -0.0]  # facing the goal: ψ̄ is 0, not ±π
    f = b.features(obs)
    assert f[:, 26].tolist() == [0.0, 0.0] and f[:, 28].tolist() == [0.0, 0.0]


# ------------------------------------------------------------------ polynomial
def test_polynomial_explicit_exponents_and_scales():
    b = PolynomialBasis([(0, 0, 0), (1, 0, 0), (0, 2, 1), (3, 0, 2)], scales=[2.0, 0.5, 4.0])
    x = np.array([[1.0, 2.0, 3.0], [-4.0, 0.25, -8.0]])
    expected = []
    for a, c, e in x:
        z0, z1, z2 = a / 2.0, c / 0.5, e / 4.0
        expected.append([1.0, z0, z1**2 * z2, z0**3 * z2**2])
    assert b.n_features == 4 and b.obs_dim == 3
    np.testing.assert_allclose(b.features(x), expected, rtol=1e-12)


def test_polynomial_full_in_order_for_two_variables():
    b = PolynomialBasis.full(2, 2)
    x = np.array([[3.0, -2.0], [0.5, 7.0]])
    expected = [[1.0, u, v, u * u, u * v, v * v] for u, v in x]
    np.testing.assert_allclose(b.features(x), expected, rtol=1e-12)


@pytest.mark.parametrize("d,degree", [(3, 2), (4, 3), (6, 2)])
def test_polynomial_full_holds_every_monomial_once(d, degree):
    scales = [1.0 + j for j in range(d)]
    b = PolynomialBasis.full(d, degree, scales=scales)
    assert b.n_features == math.comb(d + degree, degree)
    x = np.random.default_rng(d).normal(size=d)
    z = x / np.array(scales)
    hand = sorted(
        math.prod(float(z[j]) for j in combo)
        for deg in range(degree + 1)
        for combo in itertools.combinations_with_replacement(range(d), deg)
    )
    np.testing.assert_allclose(np.sort(b.features(x)[0]), hand, rtol=1e-12)


# ------------------------------------------------------------------ φ(s, a) and Q
def test_phi_block_structure():
    b = pendulum_basis(True, 50.0)
    obs = pendulum_obs(30, with_force=True)
    actions = np.random.default_rng(2).integers(0, 3, 30)
    phi = b.phi(obs, actions, 3)
    f = b.features(obs)
    assert phi.shape == (30, 3 * 28)
    for i, a in enumerate(actions):
        blocks = phi[i].reshape(3, 28)
        np.testing.assert_array_equal(blocks[a], f[i])
        assert not np.any(np.delete(blocks, a, axis=0))
    with pytest.raises(ValueError):
        b.phi(obs, np.full(30, 3), 3)
    with pytest.raises(ValueError):
        b.phi(obs, actions[:-1], 3)


def test_q_values_are_features_times_weights_per_action():
    b = BicycleBasis("lspi")
    obs = bicycle_obs(25, 6)
    W = np.random.default_rng(3).normal(size=(5, 20))
    q = b.q_values(obs, W.reshape(-1))
    np.testing.assert_allclose(q, b.features(obs) @ W.T, rtol=1e-12)
    for a in range(5):  # and Q(s, a) = φ(s, a)·w
        np.testing.assert_allclose(q[:, a], b.phi(obs, np.full(25, a), 5) @ W.reshape(-1), rtol=1e-12)


# ------------------------------------------------------------------ default basis
def test_default_basis_grid_from_box_bounds():
    space = spaces.Box(np.array([-2.0, 0.0, -np.inf, -np.inf]), np.array([2.0, 10.0, np.inf, 3.0]), dtype=np.float64)
    b = default_basis(space)
    assert isinstance(b, RBFBasis) and b.n_features == 1 + 3**4
    assert b.centers == [[-1.0, 0.0, 1.0], [2.5, 5.0, 7.5], [-1.0, 0.0, 1.0], [-1.0, 0.0, 1.0]]
    assert b.scales == [1.0, 2.5, 1.0, 1.0]
    obs = np.array([[0.3, 9.0, -5.0, 1.0], [-2.0, 0.0, 0.0, 0.0]])
    expected = hand_rbf(obs, b.centers, [1.0, 2.5, 1.0, 1.0])
    np.testing.assert_allclose(b.features(obs), expected, rtol=1e-12)


def test_default_basis_above_four_dims_is_degree_two_polynomial():
    low, high = np.array([-2.0, 0.0, -1.0, -np.inf, -4.0]), np.array([2.0, 6.0, 1.0, np.inf, 4.0])
    space = spaces.Box(low, high, dtype=np.float64)
    b = default_basis(space)
    assert isinstance(b, PolynomialBasis) and b.n_features == 21
    assert b.scales == [2.0, 3.0, 1.0, 1.0, 4.0]
    x = np.array([1.0, 2.0, -0.5, 3.0, 2.0])
    z = x / np.array([2.0, 3.0, 1.0, 1.0, 4.0])
    hand = sorted([1.0, *z] + [z[i] * z[j] for i in range(5) for j in range(i, 5)])
    np.testing.assert_allclose(np.sort(b.features(x)[0]), hand, rtol=1e-12)


@pytest.mark.parametrize("env_id,centers,scales", [
    ("Pendulum-v1", [[-0.5, 0, 0.5], [-0.5, 0, 0.5], [-4, 0, 4], [-1, 0, 1]], [0.5, 0.5, 4, 1]),
    ("MountainCarContinuous-v0", [[-0.75, -0.3, 0.15], [-0.035, 0, 0.035], [-0.5, 0, 0.5]], [0.45, 0.035, 0.5]),
])
def test_default_basis_on_wrapped_gymnasium_envs(env_id, centers, scales):
    env = AdaptiveDeltaWrapper(gym.make(env_id))
    b = default_basis(env.observation_space)
    assert isinstance(b, RBFBasis) and b.n_features == 1 + 3 ** len(centers)
    for got, want in zip(b.centers, centers, strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(b.scales, scales, rtol=1e-6)
    obs, _ = env.reset(seed=0)
    batch = [obs]
    for _ in range(20):
        obs, *_ = env.step(env.action_space.sample())
        batch.append(obs)
    f = b.features(np.array(batch))
    assert f.shape == (21, b.n_features)
    assert np.all(f[:, 0] == 1) and np.all((f[:, 1:] > 0) & (f[:, 1:] <= 1))
    np.testing.assert_allclose(f, hand_rbf(batch, b.centers, b.scales), rtol=1e-12)
    # ... and a third-party env id gets this default from basis_for_env
    assert basis_for_env(env).config() == b.config()


def test_default_basis_rejects_non_box():
    with pytest.raises(TypeError):
        default_basis(spaces.Discrete(3))
    with pytest.raises(TypeError):
        default_basis(spaces.Box(-1, 1, shape=(2, 2)))


# ------------------------------------------------------------------ basis_for_env
@pytest.mark.parametrize("env_id,n,kind", [
    ("AdaptiveDeltaPendulum-v0", 28, RBFBasis),
    ("DiscretePendulum-v0", 10, RBFBasis),
    ("AdaptiveDeltaBicycle-v0", 29, BicycleBasis),
    ("DiscreteBicycle-v0", 20, BicycleBasis),
])
def test_basis_for_env_picks_the_thesis_basis(env_id, n, kind):
    env = gym.make(env_id)
    b = basis_for_env(env)
    assert type(b) is kind and b.n_features == n
    assert b.obs_dim == env.observation_space.shape[0]
    assert basis_for_env(gym.make_vec(env_id, num_envs=2)).config() == b.config()


def test_basis_for_env_thesis_configs():
    assert basis_for_env(gym.make("DiscretePendulum-v0")).config() == pendulum_basis(False).config()
    assert basis_for_env(gym.make("AdaptiveDeltaPendulum-v0")).config() == pendulum_basis(True, 50.0).config()
    assert basis_for_env(gym.make("AdaptiveDeltaBicycle-v0")).config() == {"type": "bicycle", "terms": "thesis",
                                                                             "scaled": True}
    assert basis_for_env(gym.make("DiscreteBicycle-v0")).config() == {"type": "bicycle", "terms": "lspi",
                                                                        "scaled": True}


def test_basis_for_env_force_scale_follows_max_force():
    b = basis_for_env(gym.make("AdaptiveDeltaPendulum-v0", max_force=100.0))
    assert b.n_features == 28
    assert b.scales[2] == pytest.approx(100.0) and b.centers[2] == pytest.approx([-100.0, 0.0, 100.0])
    obs = pendulum_obs(10, with_force=True, max_force=100.0)
    np.testing.assert_allclose(b.features(obs), pendulum_basis(True, 100.0).features(obs), rtol=1e-12)
    assert make_basis("pendulum_3d", gym.make("AdaptiveDeltaPendulum-v0", max_force=100.0)).scales[2] == 100.0


def test_basis_for_third_party_env_is_default():
    env = AdaptiveDeltaWrapper(gym.make("Pendulum-v1"))
    assert basis_for_env(env).config() == default_basis(env.observation_space).config()


# ------------------------------------------------------------------ config round trip and validation
ALL_BASES = {
    "pendulum_2d": pendulum_basis(False),
    "pendulum_3d_100": pendulum_basis(True, 100.0),
    "bicycle": BicycleBasis("thesis"),
    "bicycle_lspi": BicycleBasis("lspi"),
    "bicycle_raw": BicycleBasis("thesis", scaled=False),
    "rbf_custom": RBFBasis([[0.0, 1.0], [2.0, 3.0, 4.0]], scales=[2.0, 0.5], sigma2=0.3, dims=[2, 0], obs_dim=3,
                           constant=False),
    "polynomial": PolynomialBasis([(0, 0, 0), (2, 1, 0), (0, 0, 3)], scales=[1.5, 2.0, 0.25]),
    "default_rbf": default_basis(
        spaces.Box(np.array([-1.0, -np.inf, 0.0]), np.array([3.0, np.inf, 2.0]), dtype=np.float64)
    ),
    "default_poly": default_basis(spaces.Box(-2.0, 2.0, shape=(6,), dtype=np.float64)),
}


@pytest.mark.parametrize("name", list(ALL_BASES))
def test_config_round_trip_gives_identical_features(name):
    b = ALL_BASES[name]
    config = json.loads(json.dumps(b.config()))  # JSON-able, and survives JSON
    rebuilt = basis_from_config(config)
    assert type(rebuilt) is type(b) and rebuilt.n_features == b.n_features and rebuilt.obs_dim == b.obs_dim
    obs = np.random.default_rng(4).normal(size=(30, b.obs_dim))
    np.testing.assert_array_equal(rebuilt.features(obs), b.features(obs))
    assert make_basis(config).config() == b.config()


@pytest.mark.parametrize("config", [
    {},
    {"type": "svm"},
    {"type": "rbf"},
    {"type": "rbf", "centers": [[0.0]], "bogus": 1},
    {"type": "rbf", "centers": [[0.0]], "sigma2": -1.0},
    {"type": "rbf", "centers": [[0.0, "x"]]},
    {"type": "rbf", "centers": 5},
    {"type": "polynomial", "exponents": [[-1, 0]]},
    {"type": "polynomial", "exponents": [[1, 0]], "scales": [1.0]},
    {"type": "polynomial"},
    {"type": "bicycle", "terms": "all"},
    {"type": "bicycle", "terms": "thesis", "extra": True},
    {"type": "bicycle", "terms": "thesis", "scaled": "yes"},
])
def test_malformed_config_raises_value_error(config):
    with pytest.raises(ValueError):
        basis_from_config(config)


@pytest.mark.parametrize("config", [None, "rbf", [1, 2]])
def test_non_dict_config_raises_value_error(config):
    with pytest.raises(ValueError):
        basis_from_config(config)


@pytest.mark.parametrize("make", [
    lambda: RBFBasis([]),
    lambda: RBFBasis([[0.0], []]),
    lambda: RBFBasis([[0.0], [1.0]], scales=[1.0]),
    lambda: RBFBasis([[0.0]], scales=[0.0]),
    lambda: RBFBasis([[0.0]], scales=[math.inf]),
    lambda: RBFBasis([[0.0]], sigma2=0.0),
    lambda: RBFBasis([[0.0]], sigma2=math.nan),
    lambda: RBFBasis([[0.0], [1.0]], dims=[0]),
    lambda: RBFBasis([[0.0]], dims=[-1]),
    lambda: RBFBasis([[0.0]], dims=[3], obs_dim=2),
    lambda: PolynomialBasis([]),
    lambda: PolynomialBasis([[1, -1]]),
    lambda: PolynomialBasis([[1, 0], [1]]),
    lambda: PolynomialBasis([[1, 0]], scales=[1.0, 0.0]),
    lambda: PolynomialBasis([[1, 0]], scales=[1.0]),
    lambda: BicycleBasis("randlov"),
    lambda: make_basis("nope"),
    lambda: make_basis(None),
    lambda: make_basis("default"),
])
def test_bad_constructor_arguments_raise_value_error(make):
    with pytest.raises(ValueError):
        make()


# ------------------------------------------------------------------ torch features for DQN
def _obs_for(basis, n=64):
    if isinstance(basis, BicycleBasis):
        return bicycle_obs(n, basis.obs_dim, seed=7)
    if basis.obs_dim == 3 and isinstance(basis, RBFBasis) and basis.scales[2] > 10:
        return pendulum_obs(n, with_force=True, max_force=basis.scales[2], seed=7)
    return np.random.default_rng(7).normal(size=(n, basis.obs_dim))


TORCH_CASES = {
    "DiscretePendulum-v0": None,
    "AdaptiveDeltaPendulum-v0": None,
    "AdaptiveDeltaBicycle-v0": None,
    "DiscreteBicycle-v0": None,
    "default_rbf": ALL_BASES["default_rbf"],
    "default_poly": ALL_BASES["default_poly"],
    "bicycle_raw": ALL_BASES["bicycle_raw"],
}


@pytest.mark.parametrize("case", list(TORCH_CASES))
def test_torch_basis_features_equal_numpy(case):
    basis = TORCH_CASES[case]
    if basis is None:
        space = gym.make(case).observation_space
        extractor = BasisFeatures(space)  # the thesis basis of the space
        basis = basis_for_env(gym.make(case))
        assert extractor.basis.config() == basis.config()
    else:
        space = spaces.Box(-np.inf, np.inf, shape=(basis.obs_dim,))
        extractor = BasisFeatures(space, basis=basis)
    assert extractor.features_dim == basis.n_features
    obs = _obs_for(basis).astype(np.float32)
    with th.no_grad():
        got = extractor(th.as_tensor(obs)).numpy()
    assert got.dtype == np.float32 and got.shape == (len(obs), basis.n_features)
    np.testing.assert_allclose(got, basis.features(obs), rtol=2e-5, atol=2e-6)


def test_torch_basis_features_reject_mismatched_basis():
    with pytest.raises(ValueError):
        BasisFeatures(spaces.Box(-1, 1, shape=(2,)), basis="bicycle")


def test_linear_dqn_is_a_single_linear_layer_on_the_thesis_basis():
    model = DQN(LinearDQNPolicy, "AdaptiveDeltaPendulum-v0", buffer_size=1000, learning_starts=10, seed=0)
    q_net = model.q_net
    linear = [m for m in q_net.q_net.modules() if isinstance(m, th.nn.Linear)]
    assert len(q_net.q_net) == 1 and len(linear) == 1
    assert (linear[0].in_features, linear[0].out_features) == (28, 2)
    basis = basis_for_env(gym.make("AdaptiveDeltaPendulum-v0"))
    obs = pendulum_obs(32, with_force=True, seed=3).astype(np.float32)
    with th.no_grad():
        feats = q_net.features_extractor(th.as_tensor(obs)).numpy()
        q = q_net(th.as_tensor(obs)).numpy()
    np.testing.assert_allclose(feats, basis.features(obs), rtol=2e-5, atol=2e-6)
    w, bias = linear[0].weight.detach().numpy(), linear[0].bias.detach().numpy()
    np.testing.assert_allclose(q, feats @ w.T + bias, rtol=1e-5, atol=1e-6)  # Q = W φ(s) + b
    model.learn(50)  # trains as an ordinary DQN
    assert basis_for_space(model.observation_space).n_features == 28


def test_non_integer_exponents_and_dims_are_rejected():
    with pytest.raises(ValueError, match="exponents"):
        PolynomialBasis([[1.5, 0]])
    with pytest.raises(ValueError, match="dims"):
        RBFBasis([[0.0]], dims=[0.7])
