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

__all__ = ["Prepared", "prepare", "greedy", "block_gram", "argmax_rows"]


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
