"""A sample set's features, evaluated once and sorted by action, for the linear solvers.

Q(s, a) = φ(s)·w_a with block features (:mod:`sb3_adelta.linear.basis`). :func:`prepare` sorts the samples
by action once, so every per-action block of Φ is a contiguous slice and LSTDQ (:mod:`sb3_adelta.learners.lspi`)
and linear FQI (:mod:`sb3_adelta.learners.fqi`) build their matrices from a handful of BLAS products per
iteration, never a Python loop per sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sb3_adelta.linear.basis import Basis
from sb3_adelta.linear.transitions import Transitions

__all__ = ["Prepared", "prepare", "greedy", "block_gram", "argmax_rows", "n_heads", "joint_bits", "joint_index",
           "head_indicators", "fitted_heads", "decoupled_gram", "decoupled_greedy"]


@dataclass
class Prepared:
    """Features of a sample set, sorted by action (``bounds[a]:bounds[a+1]`` are action a's rows)."""

    F: NDArray[np.float64]  # φ(s), (n, k)
    F_next: NDArray[np.float64]  # φ(s'), zero rows where terminated (no bootstrap), (n, k)
    rewards: NDArray[np.float64]  # (n,)
    bounds: NDArray[np.int64]  # (A + 1,)
    n_actions: int
    terminated: NDArray[np.bool_]  # (n,)

    @property
    def k(self) -> int:
        return self.F.shape[1]


def prepare(transitions: Transitions, basis: Basis, n_actions: int) -> Prepared:
    """Evaluate the basis once on s and s' and sort the samples by action."""
    if len(transitions) == 0:
        raise ValueError("cannot learn from an empty sample set")
    if transitions.actions.max() >= n_actions:
        raise ValueError(f"actions must lie in [0, {n_actions}), got max {transitions.actions.max()}")
    order = np.argsort(transitions.actions, kind="stable")
    F = basis.features(transitions.obs[order])
    F_next = basis.features(transitions.next_obs[order])
    F_next[transitions.terminated[order]] = 0.0  # terminal transitions do not bootstrap
    bounds = np.searchsorted(transitions.actions[order], np.arange(n_actions + 1))
    return Prepared(F, F_next, transitions.rewards[order], bounds, n_actions, transitions.terminated[order])


def greedy(F: NDArray[np.float64], w: NDArray[np.float64], n_actions: int) -> NDArray[np.int64]:
    """argmax_a φ(s)·w_a for every row (ties go to the lowest action)."""
    return np.argmax(F @ w.reshape(n_actions, -1).T, axis=1)


def block_gram(p: Prepared) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """ΦᵀΦ (block-diagonal) and Φᵀr, one k×k block per action."""
    K = p.k * p.n_actions
    G, b = np.zeros((K, K)), np.zeros(K)
    for a in range(p.n_actions):  # one BLAS product per action block
        lo, hi = p.bounds[a], p.bounds[a + 1]
        blk = slice(a * p.k, (a + 1) * p.k)
        G[blk, blk] = p.F[lo:hi].T @ p.F[lo:hi]
        b[blk] = p.F[lo:hi].T @ p.rewards[lo:hi]
    return G, b


def argmax_rows(q: NDArray[np.float64]) -> NDArray[np.int64]:
    """np.argmax(q, axis=0) for a few rows of many columns (ties to the lowest row), one comparison
    per row: numpy's strided argmax along axis 0 is several times slower."""
    best, arg = q[0].copy(), np.zeros(q.shape[1], dtype=np.int64)
    for a in range(1, len(q)):  # per action
        better = q[a] > best
        arg[better] = a
        np.maximum(best, q[a], out=best)
    return arg


# ---------------------------------------------------------------------- decoupled heads
# A decoupled Q reads the index a of Discrete(2^n) as n bits a_j (most significant first, as the adaptive-delta
# front end decodes its joint decisions) and sums one head per bit: Q(s, a) = Σ_j φ(s)·w_{j, a_j}. The features
# of (s, a) are the per-head one-hot blocks φ(s) ⊗ e_{a_j}; their sum over a head's two blocks is φ(s) for every
# head, so a constant per feature can move between heads without changing Q. The fit removes that freedom by
# keeping choice 0 of every head after the first at zero: ``fitted_heads`` are the blocks it solves for.


def n_heads(n_actions: int) -> int:
    """n for Discrete(2^n), n >= 1; ValueError for any other number of actions."""
    if n_actions < 2 or n_actions & (n_actions - 1):
        raise ValueError(f"decoupled=True reads a Discrete(2^n) action as n bits, one head per bit; this action "
                         f"space has {n_actions} actions, not a power of two >= 2")
    return n_actions.bit_length() - 1


def joint_bits(actions: NDArray, n: int) -> NDArray[np.int64]:
    """The n bits of each joint index, most significant first, shape (len(actions), n)."""
    a = np.asarray(actions, dtype=np.int64).reshape(-1, 1)
    return (a >> np.arange(n - 1, -1, -1)) & 1


def joint_index(bits: NDArray) -> NDArray[np.int64]:
    """The joint index of rows of n bits (most significant first)."""
    bits = np.asarray(bits, dtype=np.int64)
    return bits @ (1 << np.arange(bits.shape[1] - 1, -1, -1))


def head_indicators(n: int) -> NDArray[np.float64]:
    """Row a: which of the 2n blocks (head j, choice b at column 2j + b) joint action a switches on, (2^n, 2n)."""
    bits = joint_bits(np.arange(1 << n), n)
    Z = np.zeros((1 << n, n, 2))
    Z[np.arange(1 << n)[:, None], np.arange(n), bits] = 1.0
    return Z.reshape(1 << n, 2 * n)


def fitted_heads(n: int) -> NDArray[np.int64]:
    """The blocks a decoupled fit solves for: both of head 0's and choice 1 of every other head (n + 1)."""
    return np.array([0, 1, *(2 * j + 1 for j in range(1, n))], dtype=np.int64)


def decoupled_gram(p: Prepared) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """ΨᵀΨ and Ψᵀr for the fitted blocks' features Ψ, from one k×k product per joint action:
    ΨᵀΨ = Σ_a z_a z_aᵀ ⊗ Σ_{samples of a} φφᵀ with z_a the fitted blocks action a switches on."""
    n = n_heads(p.n_actions)
    Z = head_indicators(n)[:, fitted_heads(n)]
    m, k = Z.shape[1], p.k
    G, b = np.zeros((m * k, m * k)), np.zeros(m * k)
    for a in range(p.n_actions):  # per joint action (2^n of them)
        lo, hi = p.bounds[a], p.bounds[a + 1]
        G += np.kron(np.outer(Z[a], Z[a]), p.F[lo:hi].T @ p.F[lo:hi])
        b += np.kron(Z[a], p.F[lo:hi].T @ p.rewards[lo:hi])
    return G, b


def decoupled_greedy(F: NDArray[np.float64], w: NDArray[np.float64], n: int) -> NDArray[np.int64]:
    """The joint index of each head's argmax (ties to choice 0) for weights laid out (head, choice, feature)."""
    W = w.reshape(n, 2, -1)
    advantage = F @ (W[:, 1] - W[:, 0]).T  # (rows, n): Q_j(s, 1) − Q_j(s, 0)
    return joint_index(advantage > 0)
