"""LSTDQ, LSPI and Fitted Q Iteration as matrix work over a whole sample set (thesis Figs 2.1–2.3).

Q(s, a) = φ(s)·w_a with block features (:mod:`sb3_adelta.basis`). Samples are sorted by action
once, so every per-action block of Φ is a contiguous slice and the matrices below are built
from a handful of BLAS products per iteration, never a Python loop per sample.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .basis import Basis
from .transitions import Transitions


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


def _block_gram(p: Prepared) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """ΦᵀΦ (block-diagonal) and Φᵀr, one k×k block per action."""
    K = p.k * p.n_actions
    G, b = np.zeros((K, K)), np.zeros(K)
    for a in range(p.n_actions):  # one BLAS product per action block
        lo, hi = p.bounds[a], p.bounds[a + 1]
        blk = slice(a * p.k, (a + 1) * p.k)
        G[blk, blk] = p.F[lo:hi].T @ p.F[lo:hi]
        b[blk] = p.F[lo:hi].T @ p.rewards[lo:hi]
    return G, b


def _solve(A: NDArray[np.float64], b: NDArray[np.float64], what: str) -> NDArray[np.float64]:
    """Solve A w = b; if A is singular, fall back to least squares with a warning."""
    try:
        w = np.linalg.solve(A, b)
        if np.all(np.isfinite(w)) and np.linalg.cond(A) < 1e12:
            return w
    except np.linalg.LinAlgError:
        pass
    warnings.warn(f"{what}: the system is singular or ill-conditioned; using least squares", stacklevel=3)
    return np.linalg.lstsq(A, b, rcond=None)[0]


class LSTDQ:
    """LSTDQ (Lagoudakis & Parr 2003, thesis Fig. 2.2) on a prepared sample set.

    A = Φᵀ(Φ − γΦ') + ridge·I, b = Φᵀr, w = A⁻¹b, with Φ' the features of (s', π(s')).
    ΦᵀΦ and Φᵀr do not depend on the policy and are computed once.
    """

    def __init__(self, prepared: Prepared, gamma: float, ridge: float = 0.0) -> None:
        self.p, self.gamma, self.ridge = prepared, gamma, ridge
        self.G, self.b = _block_gram(prepared)
        p = prepared
        self.H = [p.F[lo:hi].T @ p.F_next[lo:hi] for lo, hi in zip(p.bounds[:-1], p.bounds[1:], strict=True)]

    def evaluate(self, next_actions: NDArray[np.int64] | None) -> NDArray[np.float64]:
        """Weights of Q^π for the policy that takes ``next_actions`` at the samples' s'
        (None: the uniformly random policy, which takes each action with probability 1/A)."""
        p, k, n_act = self.p, self.p.k, self.p.n_actions
        # Φᵀ Φ' has block (a, a') = Σ over samples with action a and π(s') = a' of φ(s) φ(s')ᵀ.
        # Within action a's rows: pick the samples with π(s') = a' and take one k×k product; the
        # last block is the precomputed Σ φ(s) φ(s')ᵀ minus the others.
        C = np.zeros((k * n_act, k * n_act))
        if next_actions is None:  # E[φ(s', a')] over a uniform a': every block is Σ φ(s) φ(s')ᵀ / A
            for a in range(n_act):
                C[a * k : (a + 1) * k] = np.tile(self.H[a] / n_act, (1, n_act))
            return self._solve(C)
        for a in range(n_act):  # per action block (A² − A small products per iteration)
            lo, hi = p.bounds[a], p.bounds[a + 1]
            rows = slice(a * k, (a + 1) * k)
            rest = self.H[a].copy()
            F, F_next, chosen = p.F[lo:hi], p.F_next[lo:hi], next_actions[lo:hi]
            for a_next in range(n_act - 1):
                pick = chosen == a_next
                block = F[pick].T @ F_next[pick]
                C[rows, a_next * k : (a_next + 1) * k] = block
                rest -= block
            C[rows, (n_act - 1) * k :] = rest
        return self._solve(C)

    def _solve(self, C: NDArray[np.float64]) -> NDArray[np.float64]:
        A = self.G - self.gamma * C
        if self.ridge:
            A[np.diag_indices_from(A)] += self.ridge
        return _solve(A, self.b, "LSTDQ")


@dataclass
class IterationLog:
    """What one policy-iteration step changed."""

    iteration: int
    weight_change: float  # ‖w' − w‖
    policy_changes: int  # samples whose greedy action at s' changed


def lspi(
    prepared: Prepared,
    gamma: float,
    epsilon: float = 1e-6,
    max_iterations: int = 20,
    ridge: float = 0.0,
    w0: NDArray[np.float64] | None = None,
    on_iteration: Callable[[IterationLog, NDArray[np.float64]], bool | None] | None = None,
) -> tuple[NDArray[np.float64], list[IterationLog], bool]:
    """Policy iteration with LSTDQ (thesis Fig. 2.3): until ‖w − w'‖ < ε or ``max_iterations``.

    Without ``w0`` the first policy evaluated is the uniformly random one (the policy that
    collected the samples, and what w = 0 means with its ties broken at random). Breaking them
    towards action 0 instead starts from "always action 0", which a mirror maps to another action:
    on the bicycle that start kept policy iteration oscillating for 60 iterations and the fit of
    mirrored samples far from antisymmetric, while from the uniform policy it converges within a
    few iterations. Where policy iteration converges to the same policy either way (the pendulum
    fits we checked), the weights are the same to the bit.

    ``on_iteration(entry, weights)`` is told each step; returning False stops early. Returns the
    weights, the per-iteration log (the first entry counts every sample's greedy action as changed
    when it starts from the uniform policy) and whether it converged.
    """
    K = prepared.k * prepared.n_actions
    w = np.zeros(K) if w0 is None else np.asarray(w0, dtype=np.float64).copy()
    solver = LSTDQ(prepared, gamma, ridge)
    log: list[IterationLog] = []
    policy = None if w0 is None else greedy(prepared.F_next, w, prepared.n_actions)
    for it in range(1, max_iterations + 1):
        w_new = solver.evaluate(policy)
        new_policy = greedy(prepared.F_next, w_new, prepared.n_actions)
        changes = len(new_policy) if policy is None else int((new_policy != policy).sum())
        entry = IterationLog(it, float(np.linalg.norm(w_new - w)), changes)
        log.append(entry)
        w, policy = w_new, new_policy
        stop = on_iteration is not None and on_iteration(entry, w) is False
        if entry.weight_change < epsilon:
            return w, log, True
        if stop:
            break
    return w, log, False


def fqi_linear(
    prepared: Prepared,
    gamma: float,
    n_iterations: int = 20,
    ridge: float = 0.0,
    on_iteration: Callable[[IterationLog, NDArray[np.float64]], bool | None] | None = None,
) -> tuple[NDArray[np.float64], list[IterationLog]]:
    """Fitted Q Iteration (thesis Fig. 2.1) with least-squares regression on the basis.

    Q_{i+1} = argmin_w ‖Φw − (r + γ max_a' Q_i(s', a'))‖²; terminal samples have no max term.
    ΦᵀΦ is block-diagonal, so each action's block is factorised once and reused.
    """
    p = prepared
    k, A = p.k, p.n_actions
    G, _ = _block_gram(p)
    # the inverse of each block, computed once (pseudo-inverse where it is singular)
    inverses = []
    for a in range(A):  # one k×k factorisation per action
        blk = G[a * k : (a + 1) * k, a * k : (a + 1) * k] + ridge * np.eye(k)
        inverses.append(np.linalg.pinv(blk, hermitian=True))
    w = np.zeros(k * A)
    log: list[IterationLog] = []
    terminal = p.terminated
    rows = [slice(p.bounds[a], p.bounds[a + 1]) for a in range(A)]
    policy = np.zeros(len(p.rewards), dtype=np.int64)
    q_next = np.zeros((A, len(p.rewards)))  # Q_i(s', ·) as (A, n), so the max and argmax run along rows
    for it in range(1, n_iterations + 1):
        target = p.rewards + gamma * np.where(terminal, 0.0, q_next.max(axis=0))
        w_new = np.concatenate([inverses[a] @ (p.F[rows[a]].T @ target[rows[a]]) for a in range(A)])
        q_next = w_new.reshape(A, k) @ p.F_next.T  # used by the log now and by the next target
        new_policy = _argmax_rows(q_next)
        entry = IterationLog(it, float(np.linalg.norm(w_new - w)), int((new_policy != policy).sum()))
        log.append(entry)
        w, policy = w_new, new_policy
        if on_iteration is not None and on_iteration(entry, w) is False:
            break
    return w, log


def _argmax_rows(q: NDArray[np.float64]) -> NDArray[np.int64]:
    """np.argmax(q, axis=0) for a few rows of many columns (ties to the lowest row), one comparison
    per row: numpy's strided argmax along axis 0 is several times slower."""
    best, arg = q[0].copy(), np.zeros(q.shape[1], dtype=np.int64)
    for a in range(1, len(q)):  # per action
        better = q[a] > best
        arg[better] = a
        np.maximum(best, q[a], out=best)
    return arg
