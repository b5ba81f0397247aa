"""Decoupled linear Q (one head per bit of a Discrete(2^n) action): exact answers where the sum form is
exact, the joint fit where they must agree, model files, the mirror and bad input."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from sb3_adelta import FQI, LSPI, Transitions
from sb3_adelta.evaluation.rollout import linear_weights
from sb3_adelta.frontends.symmetry import mirror_of
from sb3_adelta.learners.fqi import fqi_linear
from sb3_adelta.learners.lspi import LSTDQ, DecoupledLSTDQ, lspi
from sb3_adelta.learners.policies import DecoupledQPolicy
from sb3_adelta.linear.basis import PolynomialBasis
from sb3_adelta.linear.features import joint_bits, joint_index, n_heads, prepare
from sb3_adelta.linear.qfunctions import DecoupledLinearQ

BASIS = PolynomialBasis([(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)])


class Bandit(gym.Env):
    """Observations in [−1, 1]², n decision bits as Discrete(2^n): a stand-in the learners can be built on."""

    def __init__(self, n_actions=4):
        self.observation_space = spaces.Box(-1.0, 1.0, (2,), np.float64)
        self.action_space = spaces.Discrete(n_actions)


def samples(n_heads, size=3000, gamma_terminal=True, seed=0):
    """Random (s, a), reward Σ_j φ(s)·c_{j, a_j} with known head weights c, and whether each head's
    choice 1 is the better one at s."""
    rng = np.random.default_rng(seed)
    obs = rng.uniform(-1, 1, (size, 2))
    actions = rng.integers(0, 1 << n_heads, size)
    c = rng.normal(size=(n_heads, 2, BASIS.n_features))
    F = BASIS.features(obs)
    bits = joint_bits(actions, n_heads)
    rewards = sum(np.einsum("ik,ik->i", F, c[j, bits[:, j]]) for j in range(n_heads))
    next_obs = np.clip(obs + rng.normal(0, 0.1, obs.shape), -1, 1)
    terminated = np.ones(size, bool) if gamma_terminal else rng.random(size) < 0.1
    better = F @ (c[:, 1] - c[:, 0]).T > 0  # (size, heads)
    return Transitions(obs, actions, rewards, next_obs, terminated), c, better


def explicit_features(obs, actions, n):
    """The per-head blocks φ(s) ⊗ e_{a_j} of the fitted unknowns (choice 0 of heads 1.. left out), built
    sample by sample: the direct construction the solvers' block products must reproduce."""
    F = BASIS.features(obs)
    rows = []
    for f, a in zip(F, actions, strict=True):
        bits = joint_bits(np.array([a]), n)[0]
        blocks = [f * (bits[0] == 0), f * (bits[0] == 1)] + [f * bits[j] for j in range(1, n)]
        rows.append(np.concatenate(blocks))
    return np.array(rows)


def fitted(w, n):
    """The fitted blocks of (head, choice, feature) weights."""
    W = w.reshape(2 * n, -1)
    return np.concatenate([W[0], W[1], *(W[2 * j + 1] for j in range(1, n))])


@pytest.mark.parametrize("n", [2, 3])
def test_separable_reward_one_step_episodes_give_the_least_squares_heads(n):
    t, c, better = samples(n)
    p = prepare(t, BASIS, 1 << n)
    w, _, converged = lspi(p, 0.9, decoupled=True)  # every episode ends after one step: γ plays no part
    assert converged
    Psi = explicit_features(t.obs, t.actions, n)
    direct = np.linalg.lstsq(Psi, t.rewards, rcond=None)[0]
    np.testing.assert_allclose(fitted(w, n), direct, rtol=1e-9, atol=1e-9)
    W = w.reshape(n, 2, -1)
    assert np.all(W[1:, 0] == 0.0)  # the blocks held at zero
    # the sum form is exact here: each head's advantage is the true one and its greedy choice the better one
    np.testing.assert_allclose(W[:, 1] - W[:, 0], c[:, 1] - c[:, 0], atol=1e-9)
    q = DecoupledLinearQ(BASIS, w, 1 << n)
    np.testing.assert_array_equal(q.decisions(t.obs), better)
    np.testing.assert_array_equal(q.greedy(t.obs), joint_index(better))
    np.testing.assert_array_equal(q.greedy(t.obs), q.q_values(t.obs).argmax(axis=1))  # joint argmax = heads'
    fqi_w, _ = fqi_linear(p, 0.9, n_iterations=3, decoupled=True)  # no bootstrap: every backup is the regression
    np.testing.assert_allclose(fqi_w, w, rtol=1e-9, atol=1e-9)


def test_lstdq_matches_the_explicit_system_for_any_policy_in_any_order():
    n, gamma = 2, 0.8
    t, _, _ = samples(n, gamma_terminal=False, seed=1)
    p = prepare(t, BASIS, 1 << n)
    Psi = explicit_features(t.obs, t.actions, n)[np.argsort(t.actions, kind="stable")]
    rng = np.random.default_rng(2)
    solver = DecoupledLSTDQ(p, gamma)
    policies = [rng.integers(0, 4, len(t)) for _ in range(2)]
    for policy in (*policies, policies[0]):  # back to the first: the incremental rows must give it again
        Psi_next = explicit_features(p.F_next[:, 1:3], policy, n)  # φ is (1, x, y, ...): s' from its features
        Psi_next[p.terminated] = 0.0
        A = Psi.T @ (Psi - gamma * Psi_next)
        direct = np.linalg.solve(A, Psi.T @ p.rewards)
        np.testing.assert_allclose(fitted(solver.evaluate(policy), n), direct, rtol=1e-8, atol=1e-8)
    # the uniform policy: E over a' of the features of (s', a')
    Psi_uniform = np.mean([explicit_features(p.F_next[:, 1:3], np.full(len(t), a), n) for a in range(4)], axis=0)
    Psi_uniform[p.terminated] = 0.0
    direct = np.linalg.solve(Psi.T @ (Psi - gamma * Psi_uniform), Psi.T @ p.rewards)
    np.testing.assert_allclose(fitted(DecoupledLSTDQ(p, gamma).evaluate(None), n), direct, rtol=1e-8, atol=1e-8)


def test_one_head_is_the_joint_fit():
    t, _, _ = samples(1, gamma_terminal=False, seed=3)
    t.actions[: len(t) // 2] = 0  # unbalanced, so the equality is not a symmetry of the data
    p = prepare(t, BASIS, 2)
    joint, log, _ = lspi(p, 0.9, ridge=1e-6)
    decoupled, dlog, _ = lspi(p, 0.9, ridge=1e-6, decoupled=True)
    assert len(log) == len(dlog) > 1
    np.testing.assert_allclose(decoupled, joint, rtol=0, atol=1e-10)
    np.testing.assert_allclose(fqi_linear(p, 0.9, 10, decoupled=True)[0], fqi_linear(p, 0.9, 10)[0], rtol=0,
                               atol=1e-10)
    np.testing.assert_allclose(DecoupledLSTDQ(p, 0.9).evaluate(p.terminated.astype(np.int64)),
                               LSTDQ(p, 0.9).evaluate(p.terminated.astype(np.int64)), rtol=0, atol=1e-10)


def test_the_learners_fit_predict_and_expose_the_joint_weights():
    t, c, better = samples(2)
    for model in (LSPI(env=Bandit(), basis=BASIS, gamma=0.5, decoupled=True),
                  FQI(env=Bandit(), basis=BASIS, gamma=0.5, n_iterations=2, decoupled=True)):
        model.fit(t)
        assert isinstance(model.policy, DecoupledQPolicy) and model.weights.shape == (4 * BASIS.n_features,)
        actions, _ = model.predict(t.obs)
        np.testing.assert_array_equal(actions, joint_index(better))
        assert model.predict(t.obs[0])[0] == actions[0] and model.action_space.contains(int(actions[0]))
        basis, w, bias = linear_weights(model)  # what the sweeps' rollout and the export read
        assert w.shape == (4, BASIS.n_features) and not bias.any()
        np.testing.assert_allclose(BASIS.features(t.obs) @ w.T, model.q_values(t.obs), rtol=1e-12)


@pytest.mark.parametrize("cls", [LSPI, FQI])
def test_save_and_load_keep_the_decoupled_q(cls, tmp_path):
    model = cls(env="AdaptiveDeltaBicycle-v0", decoupled=True, seed=0, **({"n_iterations": 5} if cls is FQI else {}))
    model.learn(0, n_episodes=300)
    model.save(tmp_path / "m.zip")
    for env in (None, "AdaptiveDeltaBicycle-v0"):
        loaded = cls.load(tmp_path / "m.zip", env=env)
        assert loaded.decoupled and isinstance(loaded.policy, DecoupledQPolicy)
        np.testing.assert_array_equal(loaded.weights, model.weights)
        obs = gym.make("AdaptiveDeltaBicycle-v0").observation_space.sample()[None].repeat(3, 0)
        np.testing.assert_array_equal(loaded.predict(obs)[0], model.predict(obs)[0])
    joint = cls(env="AdaptiveDeltaBicycle-v0", seed=0)  # a joint file stays joint
    joint.save(tmp_path / "j.zip")
    assert not cls.load(tmp_path / "j.zip").decoupled


def test_a_mirror_augmented_fit_decides_mirror_symmetrically():
    env = gym.make("AdaptiveDeltaBicycle-v0")
    mirror = mirror_of(env)
    rng = np.random.default_rng(4)
    states = env.observation_space.sample()[None].repeat(2000, 0).astype(np.float64)
    states[:, :6] = rng.uniform(-1, 1, (2000, 6)) * np.array([0.05, 0.25, 0.02, 0.025, 0.5, np.pi])
    states[:, 6:] = rng.uniform(-1, 1, (2000, 2)) * np.array([2.0, 0.02])

    def violations(model):
        W = model.policy.q.head_weights
        advantage = model.basis.features(states) @ (W[:, 1] - W[:, 0]).T
        image = model.basis.features(mirror.observations(states)) @ (W[:, 1] - W[:, 0]).T
        clear = np.all(np.abs(advantage) > 1e-9 * np.maximum(1.0, np.abs(advantage)), axis=1)
        wrong = mirror.actions(model.predict(states)[0]) != model.predict(mirror.observations(states))[0]
        np.testing.assert_allclose(image, -advantage, atol=1e-6 * np.abs(advantage).max())  # reflected: flipped
        return int((wrong & clear).sum()), int(clear.sum())

    symmetric = LSPI(env="AdaptiveDeltaBicycle-v0", decoupled=True, seed=0, symmetry="mirror").learn(0, n_episodes=600)
    wrong, clear = violations(symmetric)
    assert wrong == 0 and clear > 1900
    plain = LSPI(env="AdaptiveDeltaBicycle-v0", decoupled=True, seed=0).learn(0, n_episodes=600)
    with pytest.raises(AssertionError):  # without the mirror the heads lean
        violations(plain)


def test_bad_input_is_refused_clearly():
    with pytest.raises(ValueError, match="regressor='linear'"):
        FQI(env=Bandit(), basis=BASIS, regressor="extra_trees", decoupled=True)
    with pytest.raises(TypeError, match="action_space='discrete'"):
        LSPI(env=gym.make("AdaptiveDeltaBicycle-v0", action_space="multibinary"), decoupled=True)
    with pytest.raises(TypeError, match="Discrete action space.*Box"):
        LSPI(env="ContinuousPendulum-v0", decoupled=True)
    with pytest.raises(ValueError, match="decoupled=True .* 3 actions, not a power of two"):
        LSPI(env="DiscretePendulum-v0", decoupled=True)
    with pytest.raises(TypeError, match="decoupled must be True or False"):
        LSPI(env=Bandit(), basis=BASIS, decoupled="yes")
    with pytest.raises(ValueError, match="power of two"):
        n_heads(6)
    with pytest.raises(ValueError, match="4 blocks of 6 floats"):
        DecoupledLinearQ(BASIS, np.zeros(18), 4)
