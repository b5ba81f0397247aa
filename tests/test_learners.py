"""LSTDQ, LSPI and FQI: exact answers on small chain MDPs, then the SB3 interface on the pendulum.

On a chain with tabular (one-hot) features and a sample set that holds every (s, a, s') in
proportion to its probability, LSTDQ must return Q^π exactly and linear FQI must be value
iteration, step by step. The chain walks are Lagoudakis & Parr's (2003): L/R succeed w.p. 0.9.
"""

import dataclasses
import functools
import json
import re
import warnings
import zipfile

import gymnasium as gym
import numpy as np
import pytest
from sklearn.ensemble import ExtraTreesRegressor, RandomForestRegressor
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import EvalCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.logger import KVWriter, Logger
from stable_baselines3.common.vec_env import DummyVecEnv

import sb3_adelta
from sb3_adelta import FQI, LSPI, Transitions
from sb3_adelta.evaluation.episodes import evaluate_episodes
from sb3_adelta.learners import linear_q as linear_q_module
from sb3_adelta.learners.fqi import TreeEnsemble, fqi_linear
from sb3_adelta.learners.lspi import LSTDQ, lspi
from sb3_adelta.linear.basis import Basis, PolynomialBasis, basis_for_env
from sb3_adelta.linear.features import prepare
from sb3_adelta.linear.transitions import collect_random

GAMMA = 0.9


# ------------------------------------------------------------------ chain MDPs
class OneHot(Basis):
    """Tabular features: the observation is the state index."""

    def __init__(self, n_states: int) -> None:
        self.n_features, self.obs_dim = n_states, 1

    def features(self, obs):
        s = self._check(obs)[:, 0].astype(np.int64)
        return np.eye(self.n_features)[s]

    def config(self):
        return {"type": "onehot", "n": self.n_features}


def chain(n, rewarded, p=0.9, falls=False):
    """P[s, a, s'], reward r(s'), terminal mass T[s, a] (moving off an end when ``falls``).

    Action 0 = L, 1 = R: the intended move w.p. p, the opposite one w.p. 1 − p; at the ends the
    chain stays put, or, with ``falls``, moving off the end terminates with reward −1.
    """
    P, T = np.zeros((n, 2, n)), np.zeros((n, 2))
    for s in range(n):
        for a, d in ((0, -1), (1, +1)):
            for step, prob in ((d, p), (-d, 1 - p)):
                s2 = s + step
                if 0 <= s2 < n:
                    P[s, a, s2] += prob
                elif falls:
                    T[s, a] += prob
                else:
                    P[s, a, s] += prob
    r = np.zeros(n)
    r[list(rewarded)] = 1.0
    return P, r, T


def exact_samples(P, r, T, fall_reward=-1.0):
    """Every (s, a, s') with multiplicity 10·p (9 copies for 0.9, 1 for 0.1), sorted by action."""
    n = P.shape[0]
    obs, acts, rews, nxt, term = [], [], [], [], []
    for a in range(2):
        for s in range(n):
            for s2 in range(n):
                for _ in range(round(10 * P[s, a, s2])):
                    obs.append(s), acts.append(a), rews.append(r[s2]), nxt.append(s2), term.append(False)
            for _ in range(round(10 * T[s, a])):  # fell off: next_obs is a real state, but terminal
                obs.append(s), acts.append(a), rews.append(fall_reward), nxt.append(s), term.append(True)
    as_obs = lambda x: np.array(x, dtype=np.float64)[:, None]
    return Transitions(as_obs(obs), np.array(acts), np.array(rews), as_obs(nxt), np.array(term))


def random_samples(P, r, m, seed):
    rng = np.random.default_rng(seed)
    n = P.shape[0]
    s, a = rng.integers(0, n, m), rng.integers(0, 2, m)
    cdf = P[s, a].cumsum(axis=1)
    s2 = np.minimum((rng.random(m)[:, None] > cdf).sum(axis=1), n - 1)
    return Transitions(s[:, None].astype(float), a, r[s2], s2[:, None].astype(float), np.zeros(m, bool))


def expected_reward(P, r, T, fall_reward=-1.0):
    return P @ r + T * fall_reward  # R(s, a)


def exact_q_pi(P, r, T, policy, gamma):
    """Q^π = R + γ P V^π with V^π(s') = Q^π(s', π(s')): one linear system over (s, a)."""
    n = P.shape[0]
    P_pi = np.zeros((n * 2, n * 2))
    for s in range(n):
        for a in range(2):
            for s2 in range(n):
                P_pi[s * 2 + a, s2 * 2 + policy[s2]] += P[s, a, s2]
    q = np.linalg.solve(np.eye(2 * n) - gamma * P_pi, expected_reward(P, r, T).reshape(-1))
    return q.reshape(n, 2)


def value_iteration(P, r, T, gamma, n_iterations):
    """Q_0 = 0, Q_{i+1} = R + γ P max_a Q_i; returns [Q_1, ..., Q_N]."""
    R = expected_reward(P, r, T)
    Q, out = np.zeros(P.shape[:2]), []
    for _ in range(n_iterations):
        Q = R + gamma * P @ Q.max(axis=1)
        out.append(Q)
    return out


def as_table(w, n_states):
    return np.asarray(w).reshape(2, n_states).T  # (s, a)


@pytest.mark.parametrize("falls", [False, True])
@pytest.mark.parametrize("policy", [[1, 1, 0, 0], [0, 1, 0, 1], [0, 0, 0, 0]])
def test_lstdq_is_exact_q_pi_on_an_exact_sample_set(falls, policy):
    P, r, T = chain(4, rewarded=(1, 2), falls=falls)
    t = exact_samples(P, r, T)
    assert np.array_equal(t.actions, np.sort(t.actions))  # sorted already: prepare keeps the order
    if falls:
        assert t.terminated.sum() == 20 and T.sum() == pytest.approx(2.0)  # 9 + 1 copies at each end
    prepared = prepare(t, OneHot(4), 2)
    next_actions = np.asarray(policy)[t.next_obs[:, 0].astype(int)]
    w = LSTDQ(prepared, GAMMA).evaluate(next_actions)
    np.testing.assert_allclose(as_table(w, 4), exact_q_pi(P, r, T, policy, GAMMA), rtol=0, atol=1e-8)


@pytest.mark.parametrize("falls", [False, True])
def test_lstdq_of_the_uniform_policy_is_exact(falls):
    # next_actions=None evaluates the policy that picks each action with probability 1/2: Q = R + γ P V
    # with V(s') the mean of Q(s', ·)
    P, r, T = chain(4, rewarded=(1, 2), falls=falls)
    t = exact_samples(P, r, T)
    w = LSTDQ(prepare(t, OneHot(4), 2), GAMMA).evaluate(None)
    n = P.shape[0]
    P_u = np.zeros((2 * n, 2 * n))
    for s in range(n):
        for a in range(2):
            for s2 in range(n):
                P_u[s * 2 + a, s2 * 2 : s2 * 2 + 2] += P[s, a, s2] / 2
    exact = np.linalg.solve(np.eye(2 * n) - GAMMA * P_u, expected_reward(P, r, T).reshape(-1)).reshape(n, 2)
    np.testing.assert_allclose(as_table(w, 4), exact, rtol=0, atol=1e-8)
    first_policy = LSTDQ(prepare(t, OneHot(4), 2), GAMMA).evaluate(np.zeros(len(t), dtype=np.int64))
    assert np.abs(first_policy - w).max() > 0.1  # not the policy "always action 0"


def test_lstdq_terminal_transitions_do_not_bootstrap():
    P, r, T = chain(4, rewarded=(1, 2), falls=True)
    t = exact_samples(P, r, T)
    w = LSTDQ(prepare(t, OneHot(4), 2), GAMMA).evaluate(np.ones(len(t), dtype=np.int64))
    # the same samples with the fall bootstrapping from its next_obs would give another answer
    t_boot = Transitions(t.obs, t.actions, t.rewards, t.next_obs, np.zeros(len(t), bool))
    w_boot = LSTDQ(prepare(t_boot, OneHot(4), 2), GAMMA).evaluate(np.ones(len(t), dtype=np.int64))
    assert np.abs(w - w_boot).max() > 0.1
    np.testing.assert_allclose(as_table(w, 4), exact_q_pi(P, r, T, [1, 1, 1, 1], GAMMA), atol=1e-8)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("features", ["tabular", "polynomial"])
def test_lspi_solves_the_4_state_chain_walk(seed, features):
    P, r, _ = chain(4, rewarded=(1, 2))
    basis = OneHot(4) if features == "tabular" else PolynomialBasis([[0], [1], [2]])  # L&P's (1, s, s²)
    w, log, converged = lspi(prepare(random_samples(P, r, 1000, seed), basis, 2), GAMMA)
    policy = basis.q_values(np.arange(4.0)[:, None], w).argmax(axis=1)
    assert "".join("LR"[a] for a in policy) == "RRLL"
    assert converged and len(log) < 20


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("features", ["tabular", "polynomial"])
def test_lspi_solves_the_20_state_chain(seed, features):
    P, r, T = chain(20, rewarded=(0, 19))
    optimal = value_iteration(P, r, T, GAMMA, 500)[-1].argmax(axis=1)
    assert list(optimal) == [0] * 10 + [1] * 10  # L in the left half, R in the right
    if features == "tabular":
        basis = OneHot(20)
    else:  # L&P's degree-4 polynomial of the state
        basis = PolynomialBasis([[0], [1], [2], [3], [4]], scales=[10.0])
    w, _, converged = lspi(prepare(random_samples(P, r, 10000, seed), basis, 2), GAMMA)
    policy = basis.q_values(np.arange(20.0)[:, None], w).argmax(axis=1)
    np.testing.assert_array_equal(policy, optimal)
    assert converged


@pytest.mark.parametrize("falls", [False, True])
def test_linear_fqi_with_tabular_features_is_value_iteration(falls):
    P, r, T = chain(5, rewarded=(2,), falls=falls)
    t = exact_samples(P, r, T)
    iterates = []
    w, log = fqi_linear(prepare(t, OneHot(5), 2), GAMMA, n_iterations=15,
                        on_iteration=lambda entry, w: iterates.append(np.array(w)))
    vi = value_iteration(P, r, T, GAMMA, 15)
    assert len(iterates) == len(log) == 15
    for i, (got, want) in enumerate(zip(iterates, vi, strict=True)):
        np.testing.assert_allclose(as_table(got, 5), want, atol=1e-10, err_msg=f"iteration {i + 1}")
    np.testing.assert_array_equal(w, iterates[-1])
    assert log[0].weight_change == pytest.approx(np.linalg.norm(vi[0]))


def test_fqi_logs_the_greedy_changes_of_each_iterate():
    # the log counts the samples whose greedy action at s' changed, ties going to the lowest action
    P, r, T = chain(5, rewarded=(2,))
    p = prepare(exact_samples(P, r, T), OneHot(5), 2)
    iterates = []
    _, log = fqi_linear(p, GAMMA, n_iterations=6, on_iteration=lambda entry, w: iterates.append(np.array(w)))
    previous = np.zeros(len(p.rewards), dtype=np.int64)
    for entry, w in zip(log, iterates, strict=True):
        greedy = np.argmax(p.F_next @ w.reshape(2, -1).T, axis=1)
        assert entry.policy_changes == int((greedy != previous).sum())
        previous = greedy
    assert sum(e.policy_changes for e in log) > 0


def test_argmax_over_rows_is_numpys_with_ties_to_the_lowest():
    from sb3_adelta.linear.features import argmax_rows

    q = np.random.default_rng(0).integers(0, 3, size=(4, 1000)).astype(float)  # many ties
    np.testing.assert_array_equal(argmax_rows(q), np.argmax(q, axis=0))


def test_lspi_callback_can_stop_early():
    P, r, T = chain(4, rewarded=(1, 2))
    w, log, converged = lspi(prepare(exact_samples(P, r, T), OneHot(4), 2), GAMMA, on_iteration=lambda e, w: False)
    assert len(log) == 1 and not converged


# ------------------------------------------------------------------ LSTDQ's reused products
def reference_lstdq(p, gamma, ridge, next_actions):
    """LSTDQ built from scratch for each policy (a fresh boolean gather per block, the last block as
    Σ φ(s) φ(s')ᵀ minus the others): what the reused products must equal."""
    k, n_act = p.k, p.n_actions
    G = np.zeros((k * n_act, k * n_act))
    b, C = np.zeros(k * n_act), np.zeros_like(G)
    for a in range(n_act):
        lo, hi = p.bounds[a], p.bounds[a + 1]
        rows = slice(a * k, (a + 1) * k)
        F, F_next = p.F[lo:hi], p.F_next[lo:hi]
        G[rows, rows], b[rows], rest = F.T @ F, F.T @ p.rewards[lo:hi], F.T @ F_next
        if next_actions is None:
            C[rows] = np.tile(rest / n_act, (1, n_act))
            continue
        for a_next in range(n_act - 1):
            pick = next_actions[lo:hi] == a_next
            C[rows, a_next * k : (a_next + 1) * k] = F[pick].T @ F_next[pick]
            rest = rest - C[rows, a_next * k : (a_next + 1) * k]
        C[rows, (n_act - 1) * k :] = rest
    A = G - gamma * C + ridge * np.eye(len(G))
    try:
        w = np.linalg.solve(A, b)
        if np.all(np.isfinite(w)) and np.linalg.cond(A) < 1e12:
            return w
    except np.linalg.LinAlgError:
        pass
    return np.linalg.lstsq(A, b, rcond=None)[0]


def reference_lspi(p, gamma, ridge, n_iterations):
    """Policy iteration from the uniform policy with :func:`reference_lstdq`, no stopping rule:
    every iterate's weights and how many greedy actions changed."""
    policy, weights, changes = None, [], []
    for _ in range(n_iterations):
        w = reference_lstdq(p, gamma, ridge, policy)
        new_policy = np.argmax(p.F_next @ w.reshape(p.n_actions, -1).T, axis=1)
        changes.append(len(new_policy) if policy is None else int((new_policy != policy).sum()))
        weights.append(w)
        policy = new_policy
    return weights, changes


@functools.cache
def thesis_samples(env_id):
    """6000 random-policy samples of the adaptive-delta pendulum or bicycle with the env's basis."""
    kwargs, options = ({"max_episode_steps": 15}, {"start": "random"}) if "Bicycle" in env_id else ({}, {})
    t = collect_random(gym.make_vec(env_id, num_envs=64, **kwargs), n_transitions=6000, options=options, seed=3)
    env = gym.make(env_id)
    return prepare(t, basis_for_env(env), int(env.action_space.n))


def assert_close(got, want):
    scale = np.abs(want).max()
    assert np.abs(got - want).max() <= 1e-12 * scale, (np.abs(got - want).max(), scale)


@pytest.mark.parametrize("env_id", ["AdaptiveDeltaPendulum-v0", "AdaptiveDeltaBicycle-v0"])
@pytest.mark.parametrize("ridge", [0.0, 1e-3])
def test_lspi_weights_equal_lstdq_built_from_scratch_every_iteration(env_id, ridge):
    p = thesis_samples(env_id)
    iterates = []
    _, log, _ = lspi(p, 0.95, epsilon=0.0, max_iterations=20, ridge=ridge,
                     on_iteration=lambda entry, w: iterates.append(w.copy()))
    assert len(log) == 20
    assert any(e.policy_changes == 0 for e in log) and any(e.policy_changes > 0 for e in log[1:])
    weights, changes = reference_lspi(p, 0.95, ridge, 20)
    assert [e.policy_changes for e in log] == changes
    for got, want in zip(iterates, weights, strict=True):
        assert_close(got, want)


def test_lstdq_rebuilds_exactly_the_blocks_whose_policy_changed():
    p = thesis_samples("AdaptiveDeltaBicycle-v0")
    rng = np.random.default_rng(0)
    n, n_act = len(p.rewards), p.n_actions
    first = rng.integers(0, n_act, n)
    only_last_block = first.copy()
    only_last_block[p.bounds[-2] :] = rng.integers(0, n_act, n - p.bounds[-2])
    one_sample = only_last_block.copy()
    one_sample[p.bounds[1]] = (one_sample[p.bounds[1]] + 1) % n_act
    solver = LSTDQ(p, 0.95)
    # after the uniform policy every block must be rebuilt, even for a policy seen before
    for policy in (first, only_last_block, only_last_block, one_sample, None, one_sample, first):
        assert_close(solver.evaluate(policy), reference_lstdq(p, 0.95, 0.0, policy))
    mutated = first.copy()
    w = solver.evaluate(mutated)
    mutated[:] = 0  # the solver keeps its own copy of the policy it built for
    w[:] = 0  # and of the solution it returns again for the same policy
    assert_close(solver.evaluate(first), reference_lstdq(p, 0.95, 0.0, first))


def test_singular_lstdq_falls_back_to_the_same_least_squares_weights():
    base = thesis_samples("AdaptiveDeltaPendulum-v0")
    F, F_next = base.F.copy(), base.F_next.copy()
    F[:, 1], F_next[:, 1] = F[:, 0], F_next[:, 0]  # two equal features: A is singular
    p = dataclasses.replace(base, F=F, F_next=F_next)
    iterates = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _, log, _ = lspi(p, 0.95, epsilon=0.0, max_iterations=8,
                         on_iteration=lambda entry, w: iterates.append(w.copy()))
    message = "LSTDQ: the system is singular or ill-conditioned; using least squares"
    assert [str(c.message) for c in caught] == [message] * 8
    weights, changes = reference_lspi(p, 0.95, 0.0, 8)
    assert [e.policy_changes for e in log] == changes and 0 in changes  # a settled policy warns again
    for got, want in zip(iterates, weights, strict=True):
        assert_close(got, want)


# ------------------------------------------------------------------ SB3 interface: helpers and fixtures
class Capture(KVWriter):
    """Records every logger dump."""

    def __init__(self) -> None:
        self.rows: list[dict] = []

    def write(self, key_values, key_excluded, step=0):
        self.rows.append(dict(key_values))

    def close(self):
        pass

    def values(self, key):
        return [row[key] for row in self.rows if key in row]


def captured(model):
    cap = Capture()
    model.set_logger(Logger(None, [cap]))
    return cap


@pytest.fixture(scope="module")
def pendulum_lspi():
    model = LSPI(env="DiscretePendulum-v0", seed=0)
    cap = captured(model)
    model.learn(0, n_episodes=1000)
    return model, cap


@pytest.fixture(scope="module")
def pendulum_fqi():
    model = FQI(env="DiscretePendulum-v0", seed=0, n_iterations=10)
    model.learn(3000)
    return model


@pytest.fixture(scope="module")
def pendulum_trees():
    model = FQI(env="DiscretePendulum-v0", seed=0, regressor="extra_trees", n_estimators=5, n_iterations=5)
    model.learn(0, n_episodes=100)
    return model


def pendulum_obs(n, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-1, 1, n), rng.normal(0, 1.5, n)]).astype(np.float32)


# ------------------------------------------------------------------ construction
def test_constructs_from_id_policy_and_env_and_hyperparameters():
    m1 = LSPI(env="DiscretePendulum-v0")
    assert m1.basis.n_features == 10 and m1.action_space.n == 3 and m1.weights.shape == (30,)
    env = gym.make("DiscretePendulum-v0")
    m2 = LSPI("LinearQPolicy", env)
    assert m2.basis.config() == m1.basis.config()
    hyper = dict(gamma=0.9, ridge=1e-6, epsilon=1e-4, max_iterations=7, n_episodes=30, collection_envs=8,
                 collection_max_episode_steps=100, basis="pendulum_2d", seed=3)
    m3 = LSPI(env=env, **hyper)
    for k, v in hyper.items():
        if k != "basis":
            assert getattr(m3, k) == v
    m3.learn(0)  # n_episodes from the constructor
    assert len(m3.training_log) >= 1 and m3.num_timesteps > 0


def test_learn_collects_exactly_total_timesteps():
    model = LSPI(env="DiscretePendulum-v0", seed=0, collection_envs=7)
    cap = captured(model)
    model.learn(5000)
    assert model.num_timesteps == 5000
    assert cap.values("collect/samples") == [5000]


@pytest.fixture
def collected(monkeypatch):
    """The Transitions each ``learn`` collects."""
    seen = []

    def spy(*args, **kwargs):
        t = collect_random(*args, **kwargs)
        seen.append(t)
        return t

    monkeypatch.setattr(linear_q_module, "collect_random", spy)
    return seen


def test_learn_collects_exactly_n_episodes(collected):
    seen = collected
    model = LSPI(env="DiscretePendulum-v0", seed=0)
    cap = captured(model)
    model.learn(0, n_episodes=50)
    (t,) = seen
    assert t.episodes == 50 and t.terminated.sum() == 50  # random pendulum episodes end by falling
    assert model.num_timesteps == len(t)
    assert cap.values("collect/episodes") == [50]


def test_collect_gives_the_samples_learn_fits_on(collected):
    kwargs = {"env": "AdaptiveDeltaBicycle-v0", "seed": 4, "collection_envs": 16}
    samples = LSPI(**kwargs).collect(n_episodes=30)
    LSPI(**kwargs).learn(0, n_episodes=30)
    (fitted,) = collected[1:]
    assert len(samples) == 30 * 15  # the bicycle's 15-step random-start episodes
    for name in ("obs", "actions", "rewards", "next_obs", "terminated"):
        np.testing.assert_array_equal(getattr(samples, name), getattr(fitted, name), err_msg=name)
    other = LSPI(**{**kwargs, "seed": 5}).collect(n_episodes=30)
    assert not np.array_equal(other.obs, samples.obs)


# ------------------------------------------------------------------ predict / evaluation / callbacks / logging
def test_predict_batched_and_single(pendulum_lspi):
    model, _ = pendulum_lspi
    obs = pendulum_obs(64)
    actions, state = model.predict(obs)
    q = model.q_values(obs)
    assert state is None and actions.shape == (64,) and q.shape == (64, 3)
    np.testing.assert_array_equal(actions, q.argmax(axis=1))
    assert len(set(actions.tolist())) > 1
    np.testing.assert_allclose(q, model.basis.features(obs) @ model.weights.reshape(3, 10).T)
    for o, a in zip(obs[:10], actions[:10], strict=True):
        single, _ = model.predict(o)
        assert np.ndim(single) == 0 and int(single) == a


def test_evaluate_policy_works(pendulum_lspi):
    model, _ = pendulum_lspi
    env = gym.make("DiscretePendulum-v0", max_episode_steps=200)
    rewards, lengths = evaluate_policy(model, env, n_eval_episodes=4, return_episode_rewards=True, warn=False)
    assert lengths == [200] * 4
    assert all(-200 <= r <= 0 for r in rewards)


def test_eval_callback_runs_once_per_iteration(tmp_path):
    model = LSPI(env="DiscretePendulum-v0", seed=0)
    eval_env = gym.make("DiscretePendulum-v0", max_episode_steps=50)
    callback = EvalCallback(eval_env, n_eval_episodes=2, eval_freq=1, log_path=str(tmp_path),
                            best_model_save_path=str(tmp_path), verbose=0, warn=False)
    model.learn(0, n_episodes=300, callback=callback)
    with np.load(tmp_path / "evaluations.npz") as data:
        results, timesteps = data["results"], data["timesteps"]
        ep_lengths = data["ep_lengths"]
    assert results.shape == (len(model.training_log), 2) and len(model.training_log) >= 2
    # one TensorBoard x per iterate (the iteration), not every point on the sample count
    assert timesteps.tolist() == list(range(1, len(model.training_log) + 1))
    assert model.num_timesteps > 300  # the sample count again after learning
    assert np.all(results <= 0) and np.all(ep_lengths[-1] == 50)  # the final iterate balances
    best = LSPI.load(tmp_path / "best_model.zip")
    assert best.weights.shape == model.weights.shape


def test_progress_bar():
    model = LSPI(env="DiscretePendulum-v0", seed=0, ridge=1e-3)
    model.learn(500, progress_bar=True)
    assert model.num_timesteps == 500


@pytest.mark.parametrize("cls", [LSPI, FQI])
def test_progress_off_a_terminal_is_plain_lines_of_every_phase(cls, capsys, monkeypatch):
    from sb3_adelta.learners import progress

    monkeypatch.setattr(progress, "PLAIN_INTERVAL", 0.0)  # a line per update, as a slow phase gives every 5 s
    model = cls(env="DiscretePendulum-v0", seed=0, ridge=1e-3).learn(0, n_episodes=40, progress_bar=True)
    err = capsys.readouterr().err
    collected = [int(n) for n in re.findall(r"^collecting samples: (\d+)/40 episodes \(\d+\.\d s\)$", err, re.M)]
    assert len(collected) > 1 and collected == sorted(collected) and collected[-1] == 40
    changes = re.findall(r"^fitting: (\d+)/(\d+) iterations, weight change (\S+) \(\d+\.\d s\)$", err, re.M)
    assert [int(i) for i, _, _ in changes] == [e.iteration for e in model.training_log]
    assert {int(total) for _, total, _ in changes} == {model._max_iterations()}
    assert [float(c) for _, _, c in changes] == pytest.approx([e.weight_change for e in model.training_log], rel=1e-2)
    assert "\r" not in err


def test_progress_on_a_terminal_is_a_bar():
    import io

    from sb3_adelta.learners.progress import Progress

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    tty = Terminal()
    with Progress("fitting", 3, "iterations", every_update=True, stream=tty) as bar:
        for i in range(1, 4):
            bar.update(i, f"weight change {1.0 / i:.3g}")
    shown = tty.getvalue()
    assert "\r" in shown and "3/3" in shown and "weight change 0.333" in shown  # tqdm's redraws
    assert "fitting: 3/3 iterations (" not in shown  # no plain line


def test_collection_reports_progress_as_it_goes():
    counts = []
    LSPI(env="DiscretePendulum-v0", seed=0).collect(n_episodes=40, progress=counts.append)
    assert sum(counts) == 40 and len(counts) > 1  # in steps, not all at the end
    counts.clear()
    LSPI(env="DiscretePendulum-v0", seed=0).collect(total_timesteps=777, progress=counts.append)
    assert sum(counts) == 777 and len(counts) > 1


def test_logger_records_weight_change_and_convergence(pendulum_lspi):
    model, cap = pendulum_lspi
    changes = cap.values("train/weight_change")
    assert changes == [e.weight_change for e in model.training_log] and len(changes) >= 2
    assert cap.values("train/iteration") == list(range(1, len(changes) + 1))
    assert model.converged and changes[-1] < model.epsilon and len(changes) < model.max_iterations
    assert cap.values("train/converged") == [1]


def test_lspi_stops_at_max_iterations():
    model = LSPI(env="DiscretePendulum-v0", seed=0, max_iterations=2, epsilon=1e-12)
    cap = captured(model)
    model.learn(3000)
    assert len(model.training_log) == 2 and not model.converged
    assert cap.values("train/converged") == [0]


def test_fit_transitions_matches_the_lspi_function():
    env = gym.make_vec("DiscretePendulum-v0", num_envs=4)
    t = collect_random(env, n_transitions=3000, seed=0)
    model = LSPI(env="DiscretePendulum-v0", gamma=0.9, ridge=1e-3).fit(t)
    w, log, converged = lspi(prepare(t, model.basis, 3), 0.9, ridge=1e-3)
    np.testing.assert_allclose(model.weights, w, rtol=1e-12, atol=1e-12)
    assert len(model.training_log) == len(log) and model.converged == converged
    with pytest.raises(ValueError):
        model.fit(collect_random(gym.make_vec("AdaptiveDeltaPendulum-v0", num_envs=2), n_transitions=50, seed=0))


def test_fit_replay_buffer_equals_fit_of_the_same_transitions():
    env = gym.make("DiscretePendulum-v0", max_episode_steps=30)  # some episodes are truncated
    buffer = ReplayBuffer(2000, env.observation_space, env.action_space, device="cpu")
    rows = {k: [] for k in ("obs", "actions", "rewards", "next_obs", "terminated")}
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    truncations = 0
    for _ in range(1500):
        a = int(rng.integers(3))
        nxt, rew, term, trunc, _ = env.step(a)
        buffer.add(obs[None], nxt[None], np.array([a]), np.array([rew]), np.array([term or trunc]),
                   [{"TimeLimit.truncated": trunc and not term}])
        for k, v in zip(rows, (obs, a, np.float32(rew), nxt, term), strict=True):  # the buffer keeps float32
            rows[k].append(v)
        truncations += trunc and not term
        obs = nxt if not (term or trunc) else env.reset()[0]
    assert truncations > 0
    from_buffer = LSPI(env="DiscretePendulum-v0", ridge=1e-4).fit(buffer)
    same = Transitions(**{k: np.array(v) for k, v in rows.items()})
    from_rows = LSPI(env="DiscretePendulum-v0", ridge=1e-4).fit(same)
    np.testing.assert_array_equal(from_buffer.weights, from_rows.weights)
    assert np.abs(from_buffer.weights).max() > 0
    t = Transitions.from_replay_buffer(buffer)
    assert t.terminated.sum() == sum(rows["terminated"]) and len(t) == 1500


# ------------------------------------------------------------------ the thesis/L&P pendulum result
@pytest.mark.parametrize("seed", [None, 1, 2])
def test_lspi_balances_the_three_action_pendulum(seed):
    model = LSPI(env="DiscretePendulum-v0", seed=seed)
    model.learn(0, n_episodes=1000)
    assert model.action_space.n == 3
    results = evaluate_episodes(model, gym.make_vec("DiscretePendulum-v0", num_envs=20), seed=1, horizon=3000)
    assert np.all(results.balancing_steps == 3000) and not results.crashed.any()


def test_fixture_lspi_balances_too(pendulum_lspi):
    model, _ = pendulum_lspi
    results = evaluate_episodes(model, gym.make_vec("DiscretePendulum-v0", num_envs=20), seed=1, horizon=3000)
    assert results.success.all()


# ------------------------------------------------------------------ FQI
def test_linear_fqi_learns_the_pendulum():
    model = FQI(env="DiscretePendulum-v0", seed=0)
    model.learn(0, n_episodes=1000)
    assert len(model.training_log) == 20
    results = evaluate_episodes(model, gym.make_vec("DiscretePendulum-v0", num_envs=20), seed=1, horizon=3000)
    assert results.success.all()


def test_extra_trees_fqi_learns_the_pendulum(pendulum_trees):
    model = pendulum_trees
    assert len(model.training_log) == 5 and model.policy.forest is not None
    results = evaluate_episodes(model, gym.make_vec("DiscretePendulum-v0", num_envs=10), seed=1, horizon=200)
    # a random policy falls after ~50 steps
    assert results.success.all()


@pytest.mark.parametrize("forest_cls", [ExtraTreesRegressor, RandomForestRegressor])
def test_tree_ensemble_equals_sklearn_forest_exactly(forest_cls):
    rng = np.random.default_rng(0)
    X = rng.normal(size=(400, 3))
    y = np.sin(X[:, 0]) + X[:, 1] * X[:, 2] + rng.normal(0, 0.1, 400)
    forest = forest_cls(n_estimators=7, min_samples_split=2, random_state=0, n_jobs=1).fit(X, y)
    ensemble = TreeEnsemble.from_sklearn(forest)
    queries = rng.normal(size=(1000, 3))
    thresholds = forest.estimators_[0].tree_.threshold[forest.estimators_[0].tree_.feature >= 0]
    queries[:50, 0] = thresholds[:50] if len(thresholds) >= 50 else np.resize(thresholds, 50)  # on the splits
    np.testing.assert_array_equal(ensemble.predict(queries), forest.predict(queries))
    rebuilt = TreeEnsemble(**{k.removeprefix("tree_"): v for k, v in ensemble.arrays().items()})
    np.testing.assert_array_equal(rebuilt.predict(queries), forest.predict(queries))


def test_tree_ensemble_rejects_invalid_arrays():
    one = np.array([0])
    with pytest.raises(ValueError):
        TreeEnsemble(np.array([1]), np.array([-1]), one, np.array([0.0]), np.array([1.0]), one)  # child out of range
    with pytest.raises(ValueError):
        TreeEnsemble(np.array([-1]), np.array([-1]), one, np.array([0.0]), np.array([1.0]), np.array([], int))


# ------------------------------------------------------------------ save / load
@pytest.mark.parametrize("which", ["lspi", "fqi", "trees"])
def test_save_load_round_trip(which, tmp_path, pendulum_lspi, pendulum_fqi, pendulum_trees):
    model = {"lspi": pendulum_lspi[0], "fqi": pendulum_fqi, "trees": pendulum_trees}[which]
    cls = type(model)
    path = tmp_path / "model.zip"
    model.save(path)
    assert zipfile.is_zipfile(path)
    with np.load(path, allow_pickle=False) as data:
        config = json.loads(str(data["config"]))
        assert ("weights" in data.files) == (which != "trees")
    assert config["algorithm"] == cls.__name__
    obs = pendulum_obs(300, seed=5)
    for loaded in (cls.load(path), cls.load(path, env=gym.make("DiscretePendulum-v0"))):
        np.testing.assert_array_equal(loaded.q_values(obs), model.q_values(obs))
        np.testing.assert_array_equal(loaded.predict(obs)[0], model.predict(obs)[0])
        assert int(loaded.predict(obs[0])[0]) == int(model.predict(obs[0])[0])
        assert loaded.gamma == model.gamma and loaded.num_timesteps == model.num_timesteps
        assert loaded.basis.config() == model.basis.config()
    if which == "trees":  # saved again after loading: the same arrays
        loaded.save(tmp_path / "again.zip")
        np.testing.assert_array_equal(FQI.load(tmp_path / "again.zip").q_values(obs), model.q_values(obs))


@pytest.mark.parametrize("which", ["lspi", "fqi", "trees"])
def test_save_replaces_a_symlink_at_the_path_and_leaves_its_target_alone(which, tmp_path, pendulum_lspi,
                                                                         pendulum_fqi, pendulum_trees):
    model = {"lspi": pendulum_lspi[0], "fqi": pendulum_fqi, "trees": pendulum_trees}[which]
    target = tmp_path / "precious.txt"
    target.write_text("keep me\n")
    link = tmp_path / "models" / "model.zip"
    link.parent.mkdir()
    link.symlink_to(target)
    model.save(link)
    assert target.read_text() == "keep me\n"
    assert not link.is_symlink() and sorted(p.name for p in link.parent.iterdir()) == ["model.zip"]
    obs = pendulum_obs(50, seed=7)
    np.testing.assert_array_equal(type(model).load(link).q_values(obs), model.q_values(obs))


@pytest.mark.parametrize("which", ["lspi", "trees"])
def test_a_save_that_fails_midway_leaves_the_old_file_whole(which, tmp_path, monkeypatch, pendulum_lspi,
                                                            pendulum_trees):
    model = {"lspi": pendulum_lspi[0], "trees": pendulum_trees}[which]
    path = tmp_path / "model.zip"
    model.save(path)
    before = path.read_bytes()
    write_array, written = np.lib.format.write_array, []

    def crash_after_the_first_array(*args, **kwargs):  # as a full disk or a kill between two members would
        if written:
            raise OSError(28, "No space left on device")
        written.append(write_array(*args, **kwargs))

    monkeypatch.setattr(np.lib.format, "write_array", crash_after_the_first_array)
    with pytest.raises(OSError, match="No space left"):
        model.save(path)
    monkeypatch.undo()
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["model.zip"]
    type(model).load(path)


def test_load_finds_path_with_zip_suffix(tmp_path, pendulum_lspi):
    model, _ = pendulum_lspi
    model.save(tmp_path / "model")
    assert (tmp_path / "model.zip").exists() and not (tmp_path / "model").exists()
    for p in (tmp_path / "model", str(tmp_path / "model")):
        np.testing.assert_array_equal(LSPI.load(p).weights, model.weights)


@pytest.fixture
def saved(tmp_path, pendulum_lspi):
    path = tmp_path / "lspi.zip"
    pendulum_lspi[0].save(path)
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    return path, arrays


def rewrite(path, arrays, config=None, raw_config=None):
    out = {**arrays}
    if config is not None:
        out["config"] = np.array(json.dumps(config))
    if raw_config is not None:
        out["config"] = np.array(raw_config)
    with open(path, "wb") as f:
        np.savez(f, **out)
    return path


def test_load_rejects_truncated_file(saved, tmp_path):
    path, _ = saved
    data = path.read_bytes()
    bad = tmp_path / "truncated.zip"
    bad.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="not a readable"):
        LSPI.load(bad)


def test_load_rejects_random_bytes(tmp_path):
    bad = tmp_path / "random.zip"
    bad.write_bytes(np.random.default_rng(0).bytes(2000))
    with pytest.raises(ValueError, match="not a readable"):
        LSPI.load(bad)


def test_load_rejects_tampered_config(saved, tmp_path):
    path, arrays = saved
    text = str(arrays["config"])
    with pytest.raises(ValueError):
        LSPI.load(rewrite(tmp_path / "a.zip", arrays, raw_config=text[: len(text) // 2]))  # not JSON any more
    config = json.loads(text)
    for key, value in (("format", "something-else"), ("n_actions", "x"), ("hyperparameters", None),
                       ("observation_shape", 5), ("basis", {"type": "svm"})):
        with pytest.raises(ValueError):
            LSPI.load(rewrite(tmp_path / f"{key}.zip", arrays, config={**config, key: value}))
    with pytest.raises(ValueError, match="weights"):
        LSPI.load(rewrite(tmp_path / "n.zip", arrays, config={**config, "n_actions": 5}))
    no_config = {k: v for k, v in arrays.items() if k != "config"}
    with pytest.raises(ValueError):
        LSPI.load(rewrite(tmp_path / "none.zip", no_config))
    with pytest.raises(ValueError):  # an object array would need unpickling
        LSPI.load(rewrite(tmp_path / "obj.zip", {**arrays, "weights": np.array([{"a": 1}], dtype=object)}))


@pytest.mark.parametrize("tamper", ["not a dict", "basis null", "unknown hyperparameter"])
def test_load_rejects_structurally_tampered_config(tamper, saved, tmp_path):
    path, arrays = saved
    config = json.loads(str(arrays["config"]))
    if tamper == "not a dict":
        config = [config]
    elif tamper == "basis null":
        config["basis"] = None
    else:
        config["hyperparameters"]["learning_rate"] = 0.1
    with pytest.raises(ValueError):
        LSPI.load(rewrite(tmp_path / "t.zip", arrays, config=config))


def test_load_rejects_wrong_format_version(saved, tmp_path):
    path, arrays = saved
    config = json.loads(str(arrays["config"]))
    with pytest.raises(ValueError, match="version"):
        LSPI.load(rewrite(tmp_path / "v.zip", arrays, config={**config, "format_version": 2}))


def test_load_rejects_another_algorithm(saved):
    path, _ = saved
    with pytest.raises(ValueError, match="LSPI"):
        FQI.load(path)


def test_load_rejects_env_with_other_spaces(saved):
    path, _ = saved
    with pytest.raises(ValueError, match="match"):
        LSPI.load(path, env=gym.make("AdaptiveDeltaPendulum-v0"))
    with pytest.raises(ValueError, match="match"):
        LSPI.load(path, env=gym.make("DiscretePendulum-v0", n_actions=5))


ENVS_FOR_LOAD = {
    "an id": lambda env_id: env_id,
    "a single env": lambda env_id: gym.make(env_id),
    "a native vector env": lambda env_id: gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point"),
    "a sync vector env": lambda env_id: gym.make_vec(env_id, num_envs=2, vectorization_mode="sync"),
    "an SB3 VecEnv": lambda env_id: DummyVecEnv([lambda: gym.make(env_id)]),
}


@pytest.mark.parametrize("which", ["lspi", "fqi", "trees"])
@pytest.mark.parametrize("kind", list(ENVS_FOR_LOAD))
def test_load_takes_what_the_constructor_takes(kind, which, tmp_path, pendulum_lspi, pendulum_fqi, pendulum_trees):
    from sb3_adelta.registration import find_env_spec

    model = {"lspi": pendulum_lspi[0], "fqi": pendulum_fqi, "trees": pendulum_trees}[which]
    model.save(tmp_path / "model.zip")
    loaded = type(model).load(tmp_path / "model.zip", env=ENVS_FOR_LOAD[kind]("DiscretePendulum-v0"))
    obs = pendulum_obs(100, seed=3)
    np.testing.assert_array_equal(loaded.q_values(obs), model.q_values(obs))
    assert loaded.get_env() is not None and find_env_spec(loaded.get_env()).id == "DiscretePendulum-v0"
    assert loaded.observation_space.high[0] == np.float32(np.pi)  # the env's own box, not float32's range


def test_a_model_loaded_with_a_vector_env_keeps_learning_from_its_id_and_kwargs(tmp_path):
    LSPI(env="AdaptiveDeltaBicycle-v0", seed=0, max_iterations=1).save(tmp_path / "bicycle.zip")
    assert LSPI.load(tmp_path / "bicycle.zip", env="AdaptiveDeltaBicycle-v0").collection_max_episode_steps == 15
    LSPI(env="DiscretePendulum-v0", seed=0, ridge=1e-3).learn(300).save(tmp_path / "pendulum.zip")
    vec = gym.make_vec("DiscretePendulum-v0", num_envs=2, noise=0.0)
    loaded = LSPI.load(tmp_path / "pendulum.zip", env=vec)
    assert loaded.get_env().get_attr("spec")[0].kwargs["noise"] == 0.0
    samples = loaded.collect(total_timesteps=50)
    assert len(samples) == 50 and loaded.learn(200).num_timesteps == 200


@pytest.mark.parametrize("kind", ["a native vector env", "a sync vector env", "an id"])
def test_load_names_both_spaces_on_one_line_when_the_env_does_not_match(kind, saved):
    path, _ = saved
    env = {"an id": "AdaptiveDeltaPendulum-v0",
           "a native vector env": gym.make_vec("DiscretePendulum-v0", num_envs=2, n_actions=5),
           "a sync vector env": gym.make_vec("DiscretePendulum-v0", num_envs=2, vectorization_mode="sync",
                                             n_actions=5)}[kind]
    with pytest.raises(ValueError, match=r"env does not match the model in .*lspi.zip: the env has observations Box "
                                         r"of shape \((3|2),\) \(float32\) and actions Discrete\((2|5)\), the model "
                                         r"observations of shape \(2,\) and actions Discrete\(3\)") as err:
        LSPI.load(path, env=env)
    assert "\n" not in str(err.value)


def test_a_vector_env_without_a_spec_gives_its_spaces_and_learn_says_what_is_missing(saved):
    path, _ = saved
    vec = gym.vector.SyncVectorEnv([lambda: gym.make("DiscretePendulum-v0")])
    assert vec.spec is None  # built by hand: nothing to make one env of
    loaded = LSPI.load(path, env=vec)
    built = LSPI(env=gym.vector.SyncVectorEnv([lambda: gym.make("DiscretePendulum-v0")]))
    for model in (loaded, built, LSPI.load(path)):
        assert model.get_env() is None and model.action_space == gym.spaces.Discrete(3)
        with pytest.raises(ValueError, match=r"LSPI.learn collects samples from the model's env and this model has "
                                             r"none: give env= .* or learn offline with fit\(transitions\)"):
            model.learn(100)
    assert loaded.observation_space.high[0] == np.float32(np.pi)
    obs = pendulum_obs(20)
    np.testing.assert_array_equal(loaded.predict(obs)[0], LSPI.load(path).predict(obs)[0])


# ------------------------------------------------------------------ argument validation
@pytest.mark.parametrize("cls,kwargs,param", [
    (LSPI, {"gamma": -0.1}, "gamma"),
    (LSPI, {"gamma": 1.5}, "gamma"),
    (LSPI, {"ridge": -1.0}, "ridge"),
    (LSPI, {"epsilon": 0.0}, "epsilon"),
    (LSPI, {"epsilon": -1e-3}, "epsilon"),
    (LSPI, {"max_iterations": 0}, "max_iterations"),
    (LSPI, {"n_episodes": 0}, "n_episodes"),
    (LSPI, {"collection_envs": 0}, "collection_envs"),
    (FQI, {"n_iterations": 0}, "n_iterations"),
    (FQI, {"regressor": "svm"}, "regressor"),
    (FQI, {"n_estimators": 0}, "n_estimators"),
    (FQI, {"min_samples_split": 1}, "min_samples_split"),
    (FQI, {"gamma": 2.0}, "gamma"),
    (LSPI, {"policy": "MlpPolicy"}, "policy"),
    (FQI, {"policy": "MlpPolicy"}, "policy"),
    (LSPI, {"basis": "pendulum_3d"}, "basis"),
    (FQI, {"basis": "bicycle"}, "basis"),
])
def test_bad_constructor_argument_names_the_parameter(cls, kwargs, param):
    with pytest.raises((ValueError, TypeError), match=param):
        cls(env="DiscretePendulum-v0", **kwargs)


def test_a_linear_q_of_more_weights_than_a_model_file_may_hold_is_refused_before_it_is_allocated():
    from sb3_adelta.linear.basis import RBFBasis
    from sb3_adelta.linear.qfunctions import MAX_WEIGHTS

    grid = np.linspace(-1.0, 1.0, 316).tolist()  # 99857 features for 1344 actions: 1.07 GB of weights
    env = gym.make("DiscretePendulum-v0", n_actions=1344)
    with pytest.raises(ValueError, match="99857 features for 1344 actions .* MAX_WEIGHTS"):
        LSPI(env=env, basis=RBFBasis([grid, grid]))
    assert 99857 * 1344 > MAX_WEIGHTS


def test_a_basis_that_overflows_on_the_env_observation_box_is_refused_at_construction():
    # DiscretePendulum's θ̇ is unbounded (float32's range, 3.4e38): θ̇^400 is inf for |θ̇| > 5.9
    with pytest.raises(ValueError, match=r"basis feature 1 \(exponents \[0, 400\]\) overflows .* observation box"):
        LSPI(env="DiscretePendulum-v0", basis=PolynomialBasis([[0, 0], [0, 400]]))
    model = LSPI(env="DiscretePendulum-v0", basis=PolynomialBasis([[0, 0], [400, 0]]))  # θ within ±π: π^400 is finite
    assert np.all(np.isfinite(model.basis.features(np.array([[np.pi, 0.0], [-np.pi, 1e30]]))))


@pytest.mark.parametrize("callback", ["x", 3, EvalCallback, [lambda _locals, _globals: True, "x"], [None]])
def test_learn_refuses_what_is_not_a_callback_before_collecting(callback):
    model = LSPI(env="DiscretePendulum-v0", seed=0)
    with pytest.raises(TypeError, match="callback must be None, a BaseCallback, a callable or a list of them"):
        model.learn(100, callback=callback)
    assert model.num_timesteps == 0


def test_learn_takes_every_callback_sb3_takes():
    from stable_baselines3.common.callbacks import BaseCallback

    class Count(BaseCallback):
        def _on_step(self):
            return True

    calls = []
    count = Count()
    model = LSPI(env="DiscretePendulum-v0", seed=0, max_iterations=3)
    model.learn(200, callback=lambda _locals, _globals: calls.append(1) or True)
    first = len(model.training_log)
    model.learn(200, callback=[count, lambda _locals, _globals: calls.append(2) or True])  # a callable in a list too
    assert count.n_calls == len(model.training_log) > 0 and calls == [1] * first + [2] * count.n_calls


@pytest.mark.parametrize("total_timesteps", ["lots", -1, 1.5, None])
def test_learn_names_a_bad_total_timesteps(total_timesteps):
    with pytest.raises(ValueError, match="total_timesteps must be an integer >= 0"):
        LSPI(env="DiscretePendulum-v0").learn(total_timesteps)


@pytest.mark.parametrize("cls", [LSPI, FQI])
def test_box_action_env_is_rejected_with_value_or_type_error(cls):
    with pytest.raises((ValueError, TypeError), match="action space"):
        cls(env="ContinuousPendulum-v0")


LEARNERS = {"lspi": (LSPI, {}), "linear fqi": (FQI, {}), "extra-trees fqi": (FQI, {"regressor": "extra_trees"})}


@pytest.mark.parametrize("learner", list(LEARNERS))
def test_fit_of_an_empty_sample_set_says_so_for_every_regressor(learner):
    cls, kwargs = LEARNERS[learner]
    empty = dict(obs=np.zeros((0, 2)), actions=np.zeros(0, int), rewards=np.zeros(0), next_obs=np.zeros((0, 2)),
                 terminated=np.zeros(0, bool))
    model = cls(env="DiscretePendulum-v0", **kwargs)
    for data in (Transitions(**empty), empty):
        with pytest.raises(ValueError, match=r"^transitions: fit\(\) got an empty sample set \(0 transitions\); "
                                             r"it needs at least one$"):
            model.fit(data)


class DictObservationEnv(gym.Env):
    """A goal-style env: the observation is a Dict of two boxes."""

    observation_space = gym.spaces.Dict({"position": gym.spaces.Box(-1.0, 1.0, (2,)),
                                         "goal": gym.spaces.Box(-1.0, 1.0, (2,))})
    action_space = gym.spaces.Discrete(2)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), 0.0, False, False, {}


@pytest.mark.parametrize("learner", list(LEARNERS))
def test_a_dict_observation_space_is_refused_naming_it_and_the_fix(learner):
    cls, kwargs = LEARNERS[learner]
    with pytest.raises(TypeError, match=rf"^{cls.__name__} needs a flat observation space \(a Box of shape \(d,\)\), "
                                        r"got Dict with keys \['goal', 'position'\]; flatten it with "
                                        r"gymnasium.wrappers.FlattenObservation$"):
        cls(env=DictObservationEnv(), **kwargs)
    flat = cls(env=gym.wrappers.FlattenObservation(DictObservationEnv()), **kwargs)  # the fix it names works
    assert flat.basis.obs_dim == 4


@pytest.mark.parametrize("kwargs", [
    dict(obs=np.zeros((5, 2)), actions=np.zeros(4, int), rewards=np.zeros(5), next_obs=np.zeros((5, 2)),
         terminated=np.zeros(5, bool)),
    dict(obs=np.zeros((5, 2)), actions=np.zeros(5, int), rewards=np.zeros(5), next_obs=np.zeros((5, 3)),
         terminated=np.zeros(5, bool)),
    dict(obs=np.zeros((5, 2)), actions=np.zeros(5, int), rewards=np.zeros(4), next_obs=np.zeros((5, 2)),
         terminated=np.zeros(5, bool)),
    dict(obs=np.zeros((5, 2)), actions=np.zeros(5, int), rewards=np.zeros(5), next_obs=np.zeros((5, 2)),
         terminated=np.zeros(6, bool)),
    dict(obs=np.zeros(5), actions=np.zeros(5, int), rewards=np.zeros(5), next_obs=np.zeros(5),
         terminated=np.zeros(5, bool)),
    dict(obs=np.full((5, 2), np.nan), actions=np.zeros(5, int), rewards=np.zeros(5), next_obs=np.zeros((5, 2)),
         terminated=np.zeros(5, bool)),
    dict(obs=np.zeros((5, 2)), actions=np.zeros(5, int), rewards=np.zeros(5), next_obs=np.full((5, 2), np.inf),
         terminated=np.zeros(5, bool)),
    dict(obs=np.zeros((5, 2)), actions=np.zeros(5, int), rewards=np.array([0, 0, np.nan, 0, 0]),
         next_obs=np.zeros((5, 2)), terminated=np.zeros(5, bool)),
    dict(obs=np.zeros((5, 2)), actions=np.array([0, 1, -1, 0, 0]), rewards=np.zeros(5), next_obs=np.zeros((5, 2)),
         terminated=np.zeros(5, bool)),
    dict(obs=np.zeros((5, 2)), actions=np.full(5, 0.5), rewards=np.zeros(5), next_obs=np.zeros((5, 2)),
         terminated=np.zeros(5, bool)),
])
def test_invalid_transitions_raise(kwargs):
    with pytest.raises(ValueError):
        Transitions(**kwargs)


def test_collect_random_argument_checks():
    env = gym.make_vec("DiscretePendulum-v0", num_envs=2)
    with pytest.raises(ValueError, match="exactly one"):
        collect_random(env)
    with pytest.raises(ValueError, match="exactly one"):
        collect_random(env, n_transitions=10, n_episodes=2)
    with pytest.raises(ValueError):
        collect_random(env, n_transitions=0)
    with pytest.raises(TypeError):
        collect_random(gym.make_vec("ContinuousPendulum-v0", num_envs=2), n_transitions=10)
    with pytest.raises(ValueError):  # the action 5 is out of range for the pendulum's 3
        prepare(Transitions(np.zeros((2, 2)), [0, 5], [0, 0], np.zeros((2, 2)), [0, 0]), basis_for_env(env), 3)


# ------------------------------------------------------------------ collect_random
def _key(x):
    return np.asarray(x, dtype=np.float64).tobytes()


@pytest.mark.parametrize("num_envs,n", [(8, 1003), (1, 77), (4, 2)])
def test_collect_random_exact_transition_count(num_envs, n):
    t = collect_random(gym.make_vec("DiscretePendulum-v0", num_envs=num_envs), n_transitions=n, seed=0)
    assert len(t) == n and t.episodes == 0
    assert set(np.unique(t.actions)) <= {0, 1, 2}


@pytest.mark.parametrize("num_envs,n", [(8, 37), (8, 3), (1, 5)])
def test_collect_random_whole_episodes(num_envs, n):
    t = collect_random(gym.make_vec("DiscretePendulum-v0", num_envs=num_envs), n_episodes=n, seed=0)
    assert t.episodes == n and t.terminated.sum() == n
    # whole episodes: every non-terminal transition continues with a sample of its own
    starts = {_key(o) for o in t.obs}
    assert all(_key(s2) in starts for s2 in t.next_obs[~t.terminated])


def test_collect_random_skips_autoreset_steps():
    t = collect_random(gym.make_vec("DiscretePendulum-v0", num_envs=1), n_transitions=600, seed=0)
    assert t.terminated.sum() >= 5
    for i in range(len(t) - 1):
        if t.terminated[i]:  # the next sample is a fresh start, not the step out of the terminal state
            assert not np.array_equal(t.obs[i + 1], t.next_obs[i])
            assert np.all(np.abs(t.obs[i + 1]) <= 0.2 + 1e-6)
        else:
            np.testing.assert_array_equal(t.obs[i + 1], t.next_obs[i])
    # with several rows too: no sample starts from a terminal state
    t4 = collect_random(gym.make_vec("DiscretePendulum-v0", num_envs=4), n_transitions=2000, seed=1)
    terminal = {_key(s2) for s2 in t4.next_obs[t4.terminated]}
    assert terminal and not any(_key(o) in terminal for o in t4.obs)


def _segments(t):
    """Split a num_envs=1 collection into episodes where obs[i+1] != next_obs[i]."""
    cuts = [i + 1 for i in range(len(t) - 1) if not np.array_equal(t.obs[i + 1], t.next_obs[i])]
    return np.split(np.arange(len(t)), cuts)


def test_collect_random_bicycle_15_step_episodes_from_random_starts():
    env = gym.make_vec("DiscreteBicycle-v0", num_envs=1, max_episode_steps=15)
    t = collect_random(env, n_episodes=12, options={"start": "random"}, seed=0)
    episodes = _segments(t)
    assert len(episodes) == 12 == t.episodes and len(t) == 12 * 15
    assert all(len(e) == 15 for e in episodes)
    assert not t.terminated.any()  # the 15-step cut is a truncation: it bootstraps
    firsts = t.obs[[e[0] for e in episodes]]
    assert np.std(firsts[:, 5]) > 0.3 and len({_key(f) for f in firsts}) == 12  # ψ spread over (−π, π)
    assert np.all(np.abs(firsts[:, 0]) <= np.pi / 100 + 1e-6)
    # the standard start for comparison: every episode from the same state
    std = collect_random(gym.make_vec("DiscreteBicycle-v0", num_envs=1, max_episode_steps=15), n_episodes=3, seed=0)
    assert len({_key(std.obs[e[0]]) for e in _segments(std)}) == 1


def test_collect_random_bicycle_many_rows():
    env = gym.make_vec("DiscreteBicycle-v0", num_envs=4, max_episode_steps=15)
    t = collect_random(env, n_episodes=20, options={"start": "random"}, seed=0)
    assert t.episodes == 20 and len(t) == 20 * 15 and not t.terminated.any()


def test_learner_collects_bicycle_with_its_collection_settings(collected):
    seen = collected
    model = LSPI(env="DiscreteBicycle-v0", n_episodes=10, collection_max_episode_steps=15, collection_envs=3,
                 collection_options={"start": "random"}, ridge=1e-3, max_iterations=2, seed=0)
    model.learn(0)
    (t,) = seen
    assert len(t) == 150 and not t.terminated.any() and np.std(t.obs[:, 5]) > 0.3
    assert model.num_timesteps == 150


def test_lstdq_on_the_bicycle_terms_is_well_conditioned():
    # the README's bicycle example (at a fifth of its samples): the scaled terms solve exactly, the raw
    # terms (v·ω·ω̇ ~ 1e-6 beside ψ² ~ 3) fall back to least squares with a warning
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        LSPI(env="AdaptiveDeltaBicycle-v0", gamma=0.8, seed=0, collection_envs=256).learn(0, n_episodes=3000)
    with pytest.warns(UserWarning, match="singular or ill-conditioned"):
        LSPI(env="AdaptiveDeltaBicycle-v0", gamma=0.8, seed=0, collection_envs=256, max_iterations=1,
             basis={"type": "bicycle", "terms": "thesis", "scaled": False}).learn(0, n_episodes=3000)


def test_package_exports():
    assert sb3_adelta.LSPI is LSPI and sb3_adelta.FQI is FQI and sb3_adelta.Transitions is Transitions
    for name in sb3_adelta.__all__:  # every public name resolves (the learners on first use)
        assert getattr(sb3_adelta, name) is not None, name
    with pytest.raises(AttributeError, match="no attribute 'LinearQ'"):
        sb3_adelta.LinearQ  # noqa: B018  (the Q-function objects live in sb3_adelta.linear.qfunctions)
