"""Linear Q-learning with experience replay for many sample sets at once, as one array program.

The thesis's Q-learning/ER (§5.1.6) learns Q(s, ·) = W φ(s) + b from a fixed set of random-policy
samples by minibatch gradient steps on the TD error, with a target copy of (W, b) refreshed every
``target_update_interval`` steps. SB3's ``DQN`` with :class:`~sb3_adelta.learners.dqn_linear.LinearDQNPolicy`
is that algorithm at about a millisecond per gradient step: the thesis's protocol (10 sizes × 100
sample sets × 10000 steps) takes hours that way, so the sweeps (:mod:`sb3_adelta.experiments.units`) use
this engine instead. Here the same
algorithm — SB3 ``DQN.train``'s Huber loss, gradient-norm clipping and torch's Adam, in float32 —
runs P policies in lockstep: every gradient step is a few batched array operations over
(policy, minibatch), so its cost is shared by all P sample sets.

Each policy's randomness (its initial weights and its minibatches) comes only from its own seed,
so a policy learns the same numbers whichever policies it is trained with. The features φ(s) and
φ(s') of every sample are computed once up front (the basis is fixed): 8 (k + 1) bytes per sample.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sb3_adelta.envs.checks import is_real, require_int
from sb3_adelta.linear.basis import Basis
from sb3_adelta.linear.transitions import Transitions

__all__ = ["linear_q_learning"]

# torch.optim.Adam's defaults (SB3's DQN optimiser) and clip_grad_norm_'s guard against a zero norm.
_BETA1, _BETA2, _EPS, _NORM_EPS = 0.9, 0.999, 1e-8, 1e-6
# Minibatch indices are drawn for at most this many gradient steps at a time, to bound memory. A
# fixed constant, so that how a policy's random stream is consumed never depends on P.
_CHUNK = 500


def check_q_learning(*, gamma: Any, learning_rate: Any, batch_size: Any, n_updates: Any,
                     target_update_interval: Any, max_grad_norm: Any = 10.0, mirror_pairs: bool = False) -> None:
    """The checks of :func:`linear_q_learning`'s hyperparameters, on their own (a sweep checks them
    before it starts its workers)."""
    batch_size = require_int("batch_size", batch_size)
    require_int("n_updates", n_updates)
    require_int("target_update_interval", target_update_interval)
    if mirror_pairs and batch_size % 2:
        raise ValueError(f"batch_size must be even with mirror_pairs (pairs of a transition and its image), "
                         f"got {batch_size}")
    if not (is_real(gamma) and 0.0 <= gamma <= 1.0):
        raise ValueError(f"gamma must be a number in [0, 1], got {gamma!r}")
    if not (is_real(learning_rate) and math.isfinite(learning_rate) and learning_rate > 0):
        raise ValueError(f"learning_rate must be a finite number > 0, got {learning_rate!r}")
    if not (is_real(max_grad_norm) and max_grad_norm > 0):
        raise ValueError(f"max_grad_norm must be a number > 0, got {max_grad_norm!r}")


def linear_q_learning(
    samples: Sequence[Transitions],
    basis: Basis,
    n_actions: int,
    *,
    gamma: float,
    learning_rate: float,
    batch_size: int,
    n_updates: int,
    target_update_interval: int,
    max_grad_norm: float = 10.0,
    seeds: Sequence[int] | None = None,
    initial_weights: ArrayLike | None = None,
    initial_bias: ArrayLike | None = None,
    mirror_pairs: bool = False,
    batch_indices: Callable[[int, int], ArrayLike] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Train one linear Q-function per sample set with Q-learning/ER; all P of them at once.

    Every gradient step is SB3 ``DQN.train``'s: y = r + γ (1 − terminated) max_a' Q_target(s', a'),
    the mean Huber loss of Q(s, a) − y over a uniform minibatch, the gradient of (W, b) clipped to
    norm ``max_grad_norm``, then an Adam step (torch defaults). Schedule: exactly ``n_updates``
    gradient steps, the target copied from (W, b) after every ``target_update_interval`` of them.
    (Calling ``DQN.train(target_update_interval)`` and copying the target after each call gives the
    same schedule for ``n_updates`` a multiple of the interval.)

    :param samples: P sample sets, possibly of different sizes n_p (terminated rows do not bootstrap).
    :param basis: the fixed state features φ (k per action), evaluated once per sample set in float32.
    :param n_actions: A, the number of discrete actions.
    :param gamma: discount factor γ in [0, 1].
    :param learning_rate: Adam's step size.
    :param batch_size: B, samples per minibatch (drawn uniformly with replacement).
    :param n_updates: gradient steps per policy.
    :param target_update_interval: copy (W, b) into the target after every this many gradient steps.
    :param max_grad_norm: clip each policy's gradient of (W, b) to this Euclidean norm.
    :param seeds: one per sample set. Policy p draws its initial weights and its minibatches from two
        independent streams spawned from ``SeedSequence(seeds[p])`` (the minibatches as
        ``integers(0, n_p, (steps, B))`` per piece of at most 500 steps of one target block).
        None: fresh entropy.
    :param initial_weights: W at the start, (P, A, k); default torch ``nn.Linear``'s U(−1/√k, 1/√k).
    :param initial_bias: b at the start, (P, A); default U(−1/√k, 1/√k).
    :param mirror_pairs: every sample set is transitions followed by their mirror images in the same
        order (:meth:`~sb3_adelta.linear.transitions.Transitions.augmented`); each minibatch then draws B/2
        of the transitions and takes their images too, as
        :class:`~sb3_adelta.learners.buffers.MirroredReplayBuffer` samples. Every gradient step is then
        mirror-symmetric, so a symmetric start (zero weights) stays exactly symmetric: no lean.
    :param batch_indices: instead of the seeded draws, ``batch_indices(first_step, n_steps)`` returns
        the minibatches of those steps, (P, n_steps, B) indices into each sample set (called in
        step order, once per piece as above).
    :return: the learned weights W (P, A, k) and bias b (P, A), float64.
    """
    n_actions = require_int("n_actions", n_actions)
    check_q_learning(gamma=gamma, learning_rate=learning_rate, batch_size=batch_size, n_updates=n_updates,
                     target_update_interval=target_update_interval, max_grad_norm=max_grad_norm,
                     mirror_pairs=mirror_pairs)
    batch_size, n_updates, interval = int(batch_size), int(n_updates), int(target_update_interval)
    if isinstance(samples, Transitions) or len(samples) == 0:
        raise ValueError("samples must be a non-empty sequence of Transitions (one per policy)")
    P, k = len(samples), basis.n_features
    if seeds is None:
        roots = np.random.SeedSequence().spawn(P)
    elif len(seeds) != P:
        raise ValueError(f"seeds must give one seed per sample set ({P}), got {len(seeds)}")
    else:
        roots = [np.random.SeedSequence(require_int(f"seeds[{p}]", s, minimum=0)) for p, s in enumerate(seeds)]
    init_streams, batch_streams = zip(*(root.spawn(2) for root in roots), strict=True)
    theta = _initial_theta(init_streams, n_actions, k, initial_weights, initial_bias)
    target = theta.copy()
    adam = _Adam(theta, float(learning_rate))

    # the fixed basis: φ(s), φ(s') of every sample once, then only gathered
    feats, actions, rewards, discounts, offsets, sizes = _stack(samples, basis, n_actions, float(gamma))
    if mirror_pairs and np.any(sizes % 2):
        raise ValueError("with mirror_pairs every sample set must hold transitions and their images "
                         "(Transitions.augmented), so an even number of samples")
    rngs = [np.random.default_rng(s) for s in batch_streams]
    action_ids = np.arange(n_actions)
    inv_b = np.float32(1.0 / batch_size)
    for start, steps, copy_after in _schedule(n_updates, interval):
        if batch_indices is None:
            local = _draw_minibatches(rngs, sizes, steps, batch_size, mirror_pairs)
        else:
            local = _batch(batch_indices(start, steps), (P, steps, batch_size), sizes)
        rows_block = (local + offsets[:, None, None]).transpose(1, 0, 2).copy()  # (steps, P, B), global rows
        # the per-sample scalars of the whole piece in one gather each; the features per step below
        taken_block = actions[rows_block][:, :, None, :] == action_ids[:, None]  # (steps, P, A, B) one-hot of a
        r_block, d_block = rewards[rows_block], discounts[rows_block]
        for i in range(steps):
            f = np.take(feats, rows_block[i], axis=0)  # (P, B, 2, k + 1): φ(s) and φ(s') in one gather
            phi, taken = f[:, :, 0], taken_block[i]
            # Q as (P, A, B): the max and the pick over actions are then elementwise across A rows
            q_next = np.matmul(target, f[:, :, 1].transpose(0, 2, 1)).max(axis=1)
            y = r_block[i] + d_block[i] * q_next
            q = (np.matmul(theta, phi.transpose(0, 2, 1)) * taken).sum(axis=1)  # Q(s, a)
            # d(mean Huber)/dq, then to θ through the taken action only: (P, A, B) @ (P, B, k + 1)
            g = np.clip(q - y, -1.0, 1.0) * inv_b
            grad = np.matmul(taken * g[:, None, :], phi)
            norm = np.sqrt(np.square(grad).sum(axis=(1, 2)))
            grad *= np.minimum(max_grad_norm / (norm + _NORM_EPS), 1.0)[:, None, None]  # as clip_grad_norm_
            adam.step(grad)
        if copy_after:
            target[...] = theta
    theta64 = theta.astype(np.float64)
    return theta64[..., :k].copy(), theta64[..., k].copy()


def _initial_theta(init_streams: Sequence[np.random.SeedSequence], n_actions: int, k: int,
                   initial_weights: ArrayLike | None, initial_bias: ArrayLike | None) -> NDArray[np.float32]:
    """θ = [W | b], (P, A, k + 1): with a constant 1 appended to φ, Q = φ θᵀ and (W, b) is one array
    for the gradient, its norm and Adam. Drawn as nn.Linear draws them: W first, then b."""
    P = len(init_streams)
    bound = 1.0 / math.sqrt(k)
    draws = np.stack([np.random.default_rng(s).uniform(-bound, bound, n_actions * (k + 1)) for s in init_streams])
    theta = np.empty((P, n_actions, k + 1))
    theta[..., :k] = draws[:, : n_actions * k].reshape(P, n_actions, k)
    theta[..., k] = draws[:, n_actions * k :]
    if initial_weights is not None:
        theta[..., :k] = _shaped("initial_weights", initial_weights, (P, n_actions, k))
    if initial_bias is not None:
        theta[..., k] = _shaped("initial_bias", initial_bias, (P, n_actions))
    return theta.astype(np.float32)


def _draw_minibatches(rngs: Sequence[np.random.Generator], sizes: NDArray, steps: int, batch_size: int,
                      mirror_pairs: bool) -> NDArray[np.int64]:
    """(P, steps, B) indices into each sample set, each policy from its own stream."""
    if mirror_pairs:  # B/2 transitions, then the same ones' images
        half = np.stack([rng.integers(0, n // 2, size=(steps, batch_size // 2))
                         for rng, n in zip(rngs, sizes, strict=True)])
        return np.concatenate([half, half + (sizes // 2)[:, None, None]], axis=2)
    return np.stack([rng.integers(0, n, size=(steps, batch_size)) for rng, n in zip(rngs, sizes, strict=True)])


class _Adam:
    """torch.optim.Adam (defaults) on θ in place, in torch's order of operations (float32, the
    Python scalars rounded to float32)."""

    def __init__(self, theta: NDArray[np.float32], lr: float) -> None:
        self.theta, self.lr, self.n = theta, lr, 0
        self.m, self.v = np.zeros_like(theta), np.zeros_like(theta)
        self.one_m_b1, self.one_m_b2 = np.float32(1 - _BETA1), np.float32(1 - _BETA2)

    def step(self, grad: NDArray[np.float32]) -> None:
        self.n += 1
        self.m += self.one_m_b1 * (grad - self.m)
        self.v *= np.float32(_BETA2)
        self.v += self.one_m_b2 * grad * grad
        denom = np.sqrt(self.v) / math.sqrt(1 - _BETA2**self.n) + np.float32(_EPS)
        self.theta += (-self.lr / (1 - _BETA1**self.n)) * self.m / denom


def _schedule(n_updates: int, interval: int) -> Iterator[tuple[int, int, bool]]:
    """(first step, steps, copy the target after) per piece: blocks of ``interval`` steps, each cut
    into pieces of at most ``_CHUNK`` steps. It depends on n_updates and interval only, so every
    policy's random stream is consumed the same way whatever P is."""
    for block in range(0, n_updates, interval):
        end = min(block + interval, n_updates)
        for start in range(block, end, _CHUNK):
            stop = min(start + _CHUNK, end)
            yield start, stop - start, stop == end


def _stack(samples: Sequence[Transitions], basis: Basis, n_actions: int, gamma: float) -> tuple[NDArray, ...]:
    """All sample sets concatenated: features (N, 2, k + 1) of s and s' with a constant 1 for b,
    actions, float32 rewards and discounts γ (1 − terminated), per-set offsets and sizes."""
    for p, t in enumerate(samples):
        if not isinstance(t, Transitions):
            raise ValueError(f"samples[{p}] must be Transitions, got {type(t).__name__}")
        if len(t) == 0:
            raise ValueError(f"samples[{p}] is empty")
        if t.obs.shape[1] != basis.obs_dim:
            raise ValueError(f"samples[{p}] has observations of size {t.obs.shape[1]}, "
                             f"the basis expects {basis.obs_dim}")
        if t.actions.min() < 0 or t.actions.max() >= n_actions:
            raise ValueError(f"samples[{p}] has actions outside [0, n_actions={n_actions})")
    sizes = np.array([len(t) for t in samples], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    k = basis.n_features
    feats = np.ones((sizes.sum(), 2, k + 1), dtype=np.float32)  # filled in place: it can be large
    for t, start, n in zip(samples, offsets, sizes, strict=True):
        # SB3's replay buffer holds float32 observations; the features of those, in float32
        feats[start : start + n, 0, :k] = basis.features(t.obs.astype(np.float32))
        feats[start : start + n, 1, :k] = basis.features(t.next_obs.astype(np.float32))
    actions = np.concatenate([t.actions for t in samples])
    rewards = np.concatenate([t.rewards for t in samples]).astype(np.float32)
    discounts = np.where(np.concatenate([t.terminated for t in samples]), np.float32(0.0), np.float32(gamma))
    return feats, actions, rewards, discounts, offsets, sizes


def _shaped(name: str, value: ArrayLike, shape: tuple[int, ...]) -> NDArray[np.float64]:
    x = np.asarray(value, dtype=np.float64)
    if x.shape != shape or not np.isfinite(x).all():
        raise ValueError(f"{name} must be a finite array of shape {shape}, got shape {x.shape}")
    return x


def _batch(value: ArrayLike, shape: tuple[int, ...], sizes: NDArray[np.int64]) -> NDArray[np.int64]:
    x = np.asarray(value)
    if x.shape != shape or x.dtype.kind not in "iu":
        raise ValueError(f"batch_indices must return integers of shape {shape}, got {x.dtype} {x.shape}")
    if np.any((x < 0) | (x >= sizes[:, None, None])):
        raise ValueError("batch_indices must return indices within each sample set")
    return x.astype(np.int64)
