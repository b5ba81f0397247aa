"""The batched Q-learning/ER engine: SB3 DQN's numbers, per-policy independence, a known answer.

The engine must reproduce SB3 ``DQN.train`` with LinearDQNPolicy step for step (same minibatches,
same initial weights) to float32 rounding; a policy's result must not depend on the policies
trained with it; and on a deterministic chain with one-hot features it must converge to Q*.
"""

from __future__ import annotations

import math
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import sb3_adelta  # noqa: F401  (registers the ids)
from sb3_adelta.learners.qlearning import linear_q_learning
from sb3_adelta.linear.basis import Basis, basis_for_env
from sb3_adelta.linear.transitions import Transitions, collect_random

ENV_ID = "AdaptiveDeltaPendulum-v0"
GAMMA = 0.95


@pytest.fixture(scope="module")
def pendulum_samples() -> list[Transitions]:
    env = gym.make_vec(ENV_ID, num_envs=8, vectorization_mode="vector_entry_point")
    samples = [collect_random(env, n_episodes=n, seed=i) for i, n in enumerate((20, 5, 12, 3))]
    env.close()
    assert all(s.terminated.any() for s in samples)  # falls, which must not bootstrap
    return samples


def train(samples, **kwargs):
    kw = dict(gamma=GAMMA, learning_rate=1e-2, batch_size=32, n_updates=300, target_update_interval=100)
    return linear_q_learning(samples, basis_for_env(gym.make(ENV_ID)), 2, **{**kw, **kwargs})


# ------------------------------------------------------------------ SB3 equivalence
@pytest.fixture
def one_torch_thread():
    """As the sweep's workers run DQN (and several times faster on tiny networks)."""
    import torch as th

    threads = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(threads)


@pytest.mark.parametrize(("n_updates", "max_grad_norm"), [(300, 10.0), (250, 0.05)])
def test_matches_sb3_dqn_step_for_step(pendulum_samples, one_torch_thread, n_updates, max_grad_norm):
    from stable_baselines3 import DQN
    from stable_baselines3.common.logger import configure

    from sb3_adelta.learners.dqn_linear import LinearDQNPolicy

    samples, interval, lr = pendulum_samples[0], 100, 1e-2
    n = len(samples)
    model = DQN(LinearDQNPolicy, gym.make(ENV_ID), learning_rate=lr, buffer_size=n, batch_size=32, gamma=GAMMA,
                learning_starts=0, max_grad_norm=max_grad_norm, device="cpu", seed=0)
    buffer = model.replay_buffer  # filled as the sweeps fill it: direct writes of the sample set
    buffer.observations[:n, 0] = samples.obs
    buffer.next_observations[:n, 0] = samples.next_obs
    buffer.actions[:n, 0, 0] = samples.actions
    buffer.rewards[:n, 0] = samples.rewards
    buffer.dones[:n, 0] = samples.terminated
    buffer.pos, buffer.full = 0, True
    model.set_logger(configure(None, [""]))
    indices = np.random.default_rng(1).integers(0, n, size=(n_updates, 32))
    batches = iter(indices)
    buffer.sample = lambda batch_size, env=None: buffer._get_samples(next(batches))
    layer = model.q_net.q_net[0]
    w0, b0 = layer.weight.detach().double().numpy().copy(), layer.bias.detach().double().numpy().copy()
    for start in range(0, n_updates, interval):  # the engine's schedule: copy after every `interval` steps
        model.train(gradient_steps=min(interval, n_updates - start), batch_size=32)
        model.q_net_target.load_state_dict(model.q_net.state_dict())
    w_sb3, b_sb3 = layer.weight.detach().double().numpy(), layer.bias.detach().double().numpy()

    w, b = train([samples], learning_rate=lr, n_updates=n_updates, target_update_interval=interval,
                 max_grad_norm=max_grad_norm, initial_weights=w0[None], initial_bias=b0[None],
                 batch_indices=lambda first, steps: indices[None, first : first + steps])
    assert np.abs(w_sb3 - w0).max() > 0.5  # it learned something, so agreement means something
    # Both compute in float32; what differs is rounding (torch's vs numpy's features, summation
    # order, the norm), ~3e-7 after 300 steps here: 2e-6 leaves margin for other BLAS builds.
    np.testing.assert_allclose(w[0], w_sb3, rtol=1e-5, atol=2e-6)
    np.testing.assert_allclose(b[0], b_sb3, rtol=1e-5, atol=2e-6)


def test_mirror_pairs_match_sb3_dqn_with_the_mirrored_buffer(pendulum_samples, one_torch_thread):
    # SB3 end to end: DQN + MirroredReplayBuffer (filled by its own add, sampled by its own sample) +
    # LinearDQNPolicy(zero_init=True), against the engine on the augmented set with mirror_pairs
    from stable_baselines3 import DQN
    from stable_baselines3.common.logger import configure

    from sb3_adelta.frontends.symmetry import mirror_of
    from sb3_adelta.learners.buffers import MirroredReplayBuffer
    from sb3_adelta.learners.dqn_linear import LinearDQNPolicy

    samples, n_updates, interval, lr = pendulum_samples[0], 300, 100, 1e-2
    n = len(samples)
    model = DQN(LinearDQNPolicy, gym.make(ENV_ID), learning_rate=lr, buffer_size=2 * n, batch_size=32, gamma=GAMMA,
                learning_starts=0, device="cpu", seed=0, policy_kwargs={"zero_init": True},
                replay_buffer_class=MirroredReplayBuffer, replay_buffer_kwargs={"mirror": ENV_ID})
    buffer = model.replay_buffer
    for i in range(n):
        buffer.add(samples.obs[i : i + 1], samples.next_obs[i : i + 1], samples.actions[i : i + 1],
                   samples.rewards[i : i + 1], samples.terminated[i : i + 1], [{}])
    assert buffer.full and buffer.pos == 0
    layer = model.q_net.q_net[0]
    assert not layer.weight.detach().numpy().any() and not model.q_net_target.q_net[0].weight.detach().numpy().any()
    model.set_logger(configure(None, [""]))
    np.random.seed(123)  # noqa: NPY002  (the buffer draws pairs with numpy's global generator, as SB3's)
    for _ in range(n_updates // interval):
        model.train(gradient_steps=interval, batch_size=32)
        model.q_net_target.load_state_dict(model.q_net.state_dict())
    w_sb3, b_sb3 = layer.weight.detach().double().numpy(), layer.bias.detach().double().numpy()

    np.random.seed(123)  # noqa: NPY002

    def same_pairs(first, steps):  # the buffer's draws, in its order: pairs, then env columns
        rows = []
        for _ in range(steps):
            pairs = np.random.randint(0, n, size=16)  # noqa: NPY002
            np.random.randint(0, high=1, size=16)  # noqa: NPY002
            rows.append(np.concatenate([pairs, pairs + n]))  # augmented(): image i sits at n + i
        return np.stack(rows)[None]

    augmented = samples.augmented(mirror_of(ENV_ID))
    k = basis_for_env(gym.make(ENV_ID)).n_features
    w, b = train([augmented], learning_rate=lr, n_updates=n_updates, target_update_interval=interval,
                 mirror_pairs=True, initial_weights=np.zeros((1, 2, k)), initial_bias=np.zeros((1, 2)),
                 batch_indices=same_pairs)
    assert np.abs(w_sb3).max() > 0.5
    np.testing.assert_allclose(w[0], w_sb3, rtol=1e-5, atol=2e-6)
    np.testing.assert_allclose(b[0], b_sb3, rtol=1e-5, atol=2e-6)


def test_mirror_pairs_from_zero_learn_an_exactly_antisymmetric_q(pendulum_samples):
    from sb3_adelta.frontends.symmetry import mirror_of

    m = mirror_of(ENV_ID)
    augmented = [t.augmented(m) for t in pendulum_samples[:2]]
    basis = basis_for_env(gym.make(ENV_ID))
    zeros = dict(initial_weights=np.zeros((2, 2, basis.n_features)), initial_bias=np.zeros((2, 2)))
    states = np.random.default_rng(0).uniform([-0.5, -2, -50], [0.5, 2, 50], size=(500, 3))

    def asymmetry(w, b):  # Q(m(s), m(a)) − Q(s, a)
        q = basis.features(states) @ w.T + b
        q_image = basis.features(m.observations(states)) @ w.T + b
        return np.abs(q_image[:, ::-1] - q).max()

    w, b = train(augmented, seeds=[0, 1], mirror_pairs=True, n_updates=1000, **zeros)
    assert max(asymmetry(w[p], b[p]) for p in range(2)) < 1e-5 * np.abs(w).max()
    w_u, b_u = train(augmented, seeds=[0, 1], n_updates=1000, **zeros)  # the same samples, drawn unpaired
    assert min(asymmetry(w_u[p], b_u[p]) for p in range(2)) > 1e-3
    with pytest.raises(ValueError, match="batch_size must be even"):
        train(augmented, mirror_pairs=True, batch_size=31)
    with pytest.raises(ValueError, match="even number of samples"):
        train([_odd(pendulum_samples[0])], mirror_pairs=True)


def _odd(t):
    keep = np.arange(len(t) - (1 - len(t) % 2))
    return Transitions(t.obs[keep], t.actions[keep], t.rewards[keep], t.next_obs[keep], t.terminated[keep])


# ------------------------------------------------------------------ seeds and batching
def test_a_policy_learns_the_same_alone_or_batched(pendulum_samples):
    # n_updates not a multiple of the interval, pieces shorter than a block: every schedule path
    kw = dict(n_updates=1300, target_update_interval=600)
    w, b = train(pendulum_samples, seeds=[10, 11, 12, 13], **kw)
    for p, seed in enumerate([10, 11, 12, 13]):
        w_p, b_p = train([pendulum_samples[p]], seeds=[seed], **kw)
        assert np.array_equal(w_p[0], w[p]) and np.array_equal(b_p[0], b[p])
    w2, b2 = train([pendulum_samples[3], pendulum_samples[1]], seeds=[13, 11], **kw)
    assert np.array_equal(w2, w[[3, 1]]) and np.array_equal(b2, b[[3, 1]])


def test_seeds_reproduce_and_differ(pendulum_samples):
    samples = [pendulum_samples[0]] * 3
    w, b = train(samples, seeds=[0, 0, 1])
    assert w.shape == (3, 2, 28) and b.shape == (3, 2) and w.dtype == b.dtype == np.float64
    assert np.array_equal(w[0], w[1]) and np.array_equal(b[0], b[1])
    assert not np.allclose(w[0], w[2])
    w_again, _ = train(samples, seeds=[0, 0, 1])
    assert np.array_equal(w, w_again)
    w_none, _ = train(samples[:2])  # seeds=None: fresh entropy per policy
    assert not np.allclose(w_none[0], w_none[1])


def test_default_initial_weights_are_nn_linear_like(pendulum_samples):
    # a step this small leaves the initial draw: U(−1/√k, 1/√k) for W and b, different per seed
    w, b = train([pendulum_samples[1]] * 2, seeds=[3, 4], n_updates=1, learning_rate=1e-9)
    bound = 1 / math.sqrt(28)
    assert np.abs(w).max() <= bound + 1e-6 and np.abs(b).max() <= bound + 1e-6
    assert np.abs(w).max() > 0.8 * bound and not np.allclose(w[0], w[1])


# ------------------------------------------------------------------ a known answer
class OneHot(Basis):
    """Tabular features: the observation is the state index."""

    def __init__(self, n_states: int) -> None:
        self.n_features, self.obs_dim = n_states, 1

    def features(self, obs):
        return np.eye(self.n_features)[self._check(obs)[:, 0].astype(np.int64)]

    def config(self):
        return {"type": "onehot", "n": self.n_features}


def chain_samples(n: int, terminal: bool = True, copies: int = 1) -> Transitions:
    """A deterministic chain: L/R move one state; off the right end +1, off the left −1, both
    terminal (next_obs stays a real state, so only the flag stops the bootstrap)."""
    obs, actions, rewards, next_obs, terminated = [], [], [], [], []
    for s in range(n):
        for a, step in ((0, -1), (1, +1)):
            s2 = s + step
            off = not 0 <= s2 < n
            obs.append(s), actions.append(a), next_obs.append(s if off else s2)
            rewards.append(0.0 if not off else (1.0 if s2 == n else -1.0)), terminated.append(off and terminal)
    as_obs = lambda x: np.repeat(np.array(x, dtype=np.float64)[:, None], copies, axis=0)  # noqa: E731
    rep = lambda x: np.repeat(np.array(x), copies)  # noqa: E731
    return Transitions(as_obs(obs), rep(actions), rep(rewards), as_obs(next_obs), rep(terminated))


def q_star(t: Transitions, n: int, gamma: float) -> np.ndarray:
    """Value iteration on the chain's (deterministic) samples, Q[s, a]."""
    s, a, s2 = t.obs[:, 0].astype(int), t.actions, t.next_obs[:, 0].astype(int)
    q = np.zeros((n, 2))
    for _ in range(1000):
        q[s, a] = t.rewards + gamma * ~t.terminated * q.max(axis=1)[s2]
    return q


def test_converges_to_q_star_and_terminal_rows_do_not_bootstrap():
    n, gamma = 5, 0.9
    sets = [chain_samples(n), chain_samples(n, copies=3), chain_samples(n, terminal=False)]
    w, b = linear_q_learning(sets, OneHot(n), 2, gamma=gamma, learning_rate=0.05, batch_size=32, n_updates=3000,
                             target_update_interval=50, seeds=[0, 1, 2])
    q = w.transpose(0, 2, 1) + b[:, None, :]  # Q[p, s, a] = W[a, s] + b[a]
    expected = q_star(sets[0], n, gamma)
    assert expected[n - 1, 1] == 1.0 and expected[0, 0] == -1.0  # the terminal rows are their rewards
    np.testing.assert_allclose(q[0], expected, atol=1e-4)
    np.testing.assert_allclose(q[1], expected, atol=1e-4)  # another n_p, the same Q*
    assert q[2, n - 1, 1] > 5  # the same rows, bootstrapped: 1 + γ V(s') → 10


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(("kwargs", "message"), [
    ({"n_actions": 0}, "n_actions"),
    ({"n_actions": 1}, "actions outside"),
    ({"gamma": 1.5}, "gamma"),
    ({"gamma": float("nan")}, "gamma"),
    ({"learning_rate": 0.0}, "learning_rate"),
    ({"learning_rate": float("inf")}, "learning_rate"),
    ({"batch_size": 0}, "batch_size"),
    ({"batch_size": 2.0}, "batch_size"),
    ({"n_updates": 0}, "n_updates"),
    ({"target_update_interval": -1}, "target_update_interval"),
    ({"max_grad_norm": 0.0}, "max_grad_norm"),
    ({"seeds": [0]}, "seeds"),
    ({"seeds": [0, -1]}, "seeds"),
    ({"initial_weights": np.zeros((2, 2, 27))}, "initial_weights"),
    ({"initial_bias": np.zeros((2, 3))}, "initial_bias"),
    ({"initial_bias": np.full((2, 2), np.nan)}, "initial_bias"),
    ({"batch_indices": lambda first, steps: np.zeros((2, steps, 31), dtype=int)}, "batch_indices"),
    ({"batch_indices": lambda first, steps: np.full((2, steps, 32), 10**6)}, "batch_indices"),
])
def test_bad_input_raises_naming_the_parameter(pendulum_samples, kwargs, message):
    args = {"samples": pendulum_samples[:2], "basis": basis_for_env(gym.make(ENV_ID)), "n_actions": 2}
    hp = dict(gamma=GAMMA, learning_rate=1e-3, batch_size=32, n_updates=10, target_update_interval=5)
    for key in list(kwargs):
        (args if key in args else hp)[key] = kwargs[key]
    with pytest.raises(ValueError, match=message):
        linear_q_learning(args.pop("samples"), **args, **hp)


def test_bad_samples_raise(pendulum_samples):
    basis = basis_for_env(gym.make(ENV_ID))
    hp = dict(gamma=GAMMA, learning_rate=1e-3, batch_size=32, n_updates=10, target_update_interval=5)
    empty = Transitions(np.zeros((0, 3)), np.zeros(0, dtype=int), np.zeros(0), np.zeros((0, 3)), np.zeros(0, bool))
    with pytest.raises(ValueError, match="samples"):
        linear_q_learning([], basis, 2, **hp)
    with pytest.raises(ValueError, match="samples"):
        linear_q_learning(pendulum_samples[0], basis, 2, **hp)  # one set, not a sequence of them
    with pytest.raises(ValueError, match=r"samples\[1\] is empty"):
        linear_q_learning([pendulum_samples[0], empty], basis, 2, **hp)
    with pytest.raises(ValueError, match=r"samples\[0\] has observations of size 1"):
        linear_q_learning([chain_samples(3)], basis, 2, **hp)


def test_module_imports_no_torch():
    code = "import sys, sb3_adelta.learners.qlearning; assert 'torch' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)
