"""Least-Squares Policy Iteration (Lagoudakis & Parr 2003; thesis §2.7): LSTDQ, the policy-iteration
loop on a prepared sample set (:mod:`sb3_adelta.linear.features`), and :class:`LSPI` with SB3's interface."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray
from stable_baselines3.common.callbacks import BaseCallback

from sb3_adelta.envs.checks import require_int
from sb3_adelta.learners.linear_q import LinearQAlgorithm
from sb3_adelta.linear.features import (
    Prepared,
    block_gram,
    decoupled_gram,
    decoupled_greedy,
    fitted_heads,
    greedy,
    head_indicators,
    n_heads,
    prepare,
)
from sb3_adelta.linear.qfunctions import IterationLog, expand_heads
from sb3_adelta.linear.transitions import Transitions

__all__ = ["LSPI", "LSTDQ", "DecoupledLSTDQ", "lspi"]


_SINGULAR = "{}: the system is singular or ill-conditioned; using least squares"


def _solve(A: NDArray[np.float64], b: NDArray[np.float64], what: str) -> tuple[NDArray[np.float64], bool]:
    """Solve A w = b; if A is singular, fall back to least squares with a warning. Returns w and
    whether it fell back."""
    try:
        w = np.linalg.solve(A, b)
        if np.all(np.isfinite(w)) and np.linalg.cond(A) < 1e12:
            return w, False
    except np.linalg.LinAlgError:
        pass
    warnings.warn(_SINGULAR.format(what), stacklevel=3)
    return np.linalg.lstsq(A, b, rcond=None)[0], True


class LSTDQ:
    """LSTDQ (Lagoudakis & Parr 2003, thesis Fig. 2.2) on a prepared sample set.

    A = Φᵀ(Φ − γΦ') + ridge·I, b = Φᵀr, w = A⁻¹b, with Φ' the features of (s', π(s')).
    ΦᵀΦ, Φᵀr and each action's Σ φ(s) φ(s')ᵀ do not depend on the policy and are computed once.
    Φᵀ Φ' is kept between calls: an action's rows of it are rebuilt only when the policy changed
    at one of that action's samples, and when no row changed the last solution is returned, so the
    iterations after policy iteration has settled cost a comparison of policies each.
    """

    def __init__(self, prepared: Prepared, gamma: float, ridge: float = 0.0) -> None:
        self.p, self.gamma, self.ridge = prepared, gamma, ridge
        self.G, self.b = block_gram(prepared)
        p = prepared
        self.H = [p.F[lo:hi].T @ p.F_next[lo:hi] for lo, hi in zip(p.bounds[:-1], p.bounds[1:], strict=True)]
        K = p.k * p.n_actions
        self._C = np.zeros((K, K))
        # The policy the rows of _C were built for, per action block (None: not built for a policy).
        self._built: list[NDArray[np.int64] | None] = [None] * p.n_actions
        # Gather buffers for one action's samples with a given next action: reused, because a fresh
        # array of this size per block and iteration costs more in page faults than the product.
        rows = int(np.diff(p.bounds).max()) if p.n_actions else 0
        self._s_buf, self._next_buf = np.empty((rows, p.k)), np.empty((rows, p.k))
        self._solution: tuple[NDArray[np.float64], bool] | None = None  # w of _C, and whether it fell back

    def evaluate(self, next_actions: NDArray[np.int64] | None) -> NDArray[np.float64]:
        """Weights of Q^π for the policy that takes ``next_actions`` at the samples' s'
        (None: the uniformly random policy, which takes each action with probability 1/A)."""
        p, k, n_act, C = self.p, self.p.k, self.p.n_actions, self._C
        # Φᵀ Φ' has block (a, a') = Σ over samples with action a and π(s') = a' of φ(s) φ(s')ᵀ.
        # Within action a's rows: pick the samples with π(s') = a' and take one k×k product; the
        # last block is the precomputed Σ φ(s) φ(s')ᵀ minus the others.
        if next_actions is None:  # E[φ(s', a')] over a uniform a': every block is Σ φ(s) φ(s')ᵀ / A
            for a in range(n_act):
                C[a * k : (a + 1) * k] = np.tile(self.H[a] / n_act, (1, n_act))
            self._built = [None] * n_act
            return self._solve(C, rebuilt=True)
        next_actions, rebuilt = np.asarray(next_actions), False
        for a in range(n_act):  # per action block (A² − A small products per changed block)
            lo, hi = p.bounds[a], p.bounds[a + 1]
            chosen, built = next_actions[lo:hi], self._built[a]
            if built is not None and np.array_equal(chosen, built):
                continue  # same policy on these samples: same rows, to the bit
            rows = slice(a * k, (a + 1) * k)
            rest = self.H[a].copy()
            F, F_next = p.F[lo:hi], p.F_next[lo:hi]
            for a_next in range(n_act - 1):
                pick = chosen == a_next
                m = int(np.count_nonzero(pick))
                s_rows, next_rows = self._s_buf[:m], self._next_buf[:m]
                np.compress(pick, F, axis=0, out=s_rows)
                np.compress(pick, F_next, axis=0, out=next_rows)
                block = s_rows.T @ next_rows
                C[rows, a_next * k : (a_next + 1) * k] = block
                rest -= block
            C[rows, (n_act - 1) * k :] = rest
            self._built[a], rebuilt = chosen.copy(), True
        return self._solve(C, rebuilt)

    def _solve(self, C: NDArray[np.float64], rebuilt: bool) -> NDArray[np.float64]:
        if not rebuilt and self._solution is not None:  # the same system: the same solution, to the bit
            w, fell_back = self._solution
            if fell_back:
                warnings.warn(_SINGULAR.format("LSTDQ"), stacklevel=3)
            return w.copy()
        A = self.G - self.gamma * C
        if self.ridge:
            A[np.diag_indices_from(A)] += self.ridge
        w, fell_back = _solve(A, self.b, "LSTDQ")
        self._solution = (w.copy(), fell_back)
        return w


class DecoupledLSTDQ:
    """LSTDQ for a decoupled Q (:class:`~sb3_adelta.linear.qfunctions.DecoupledLinearQ`) on a prepared sample set.

    The features of (s, a) are the per-head blocks φ(s) ⊗ e_{a_j} of the fitted blocks
    (:func:`~sb3_adelta.linear.features.fitted_heads`: n + 1 of them for Discrete(2^n)), Ψ; A = Ψᵀ(Ψ − γΨ')
    + ridge·I, b = Ψᵀr. As in :class:`LSTDQ`, ΨᵀΨ, Ψᵀr and each joint action's Σ φ(s) φ(s')ᵀ are computed
    once; Ψᵀ Ψ' is built per joint action a of the samples from one k×k product per fitted block its
    samples' π(s') switches on (head 0's choice 1 as the rest of that Σ), kept between calls and rebuilt
    only for the actions where the policy changed.
    ``evaluate`` returns the weights laid out (head, choice, feature), the blocks held at zero included.
    """

    def __init__(self, prepared: Prepared, gamma: float, ridge: float = 0.0) -> None:
        self.p, self.gamma, self.ridge = prepared, gamma, ridge
        p, self.n = prepared, n_heads(prepared.n_actions)
        self.Z = head_indicators(self.n)[:, fitted_heads(self.n)]  # (2^n, m): the fitted blocks of each action
        m = self.Z.shape[1]
        self.G, self.b = decoupled_gram(prepared)
        self.H = [p.F[lo:hi].T @ p.F_next[lo:hi] for lo, hi in zip(p.bounds[:-1], p.bounds[1:], strict=True)]
        # per joint action a: Σ over its samples of φ(s) ψ(s', π(s'))ᵀ, (k, m·k), and the policy it was built for
        self._D = [np.zeros((p.k, m * p.k)) for _ in range(p.n_actions)]
        self._built: list[NDArray[np.int64] | None] = [None] * p.n_actions
        rows = int(np.diff(p.bounds).max())
        self._s_buf, self._next_buf = np.empty((rows, p.k)), np.empty((rows, p.k))
        self._solution: tuple[NDArray[np.float64], bool] | None = None

    def evaluate(self, next_actions: NDArray[np.int64] | None) -> NDArray[np.float64]:
        """Weights of Q^π for the policy that takes the joint ``next_actions`` at the samples' s' (None: the
        uniformly random policy)."""
        p, k, Z = self.p, self.p.k, self.Z
        if next_actions is None:  # E[ψ(s', a')] over a uniform a' is the mean row of Z ⊗ φ(s')
            self._D = [np.kron(Z.mean(axis=0)[None], H) for H in self.H]
            self._built = [None] * p.n_actions
            return self._solve(rebuilt=True)
        next_actions, rebuilt = np.asarray(next_actions), False
        switched = Z[next_actions] > 0  # (n_samples, m): the fitted blocks π(s') switches on
        for a in range(p.n_actions):  # per joint action of the samples
            lo, hi = p.bounds[a], p.bounds[a + 1]
            chosen, built = next_actions[lo:hi], self._built[a]
            if built is not None and np.array_equal(chosen, built):
                continue  # same policy on these samples: the same block row, to the bit
            F, F_next, D = p.F[lo:hi], p.F_next[lo:hi], self._D[a]
            for q in range(Z.shape[1]):  # per fitted block (n + 1)
                if q == 1:  # head 0's two choices split the samples: its choice 1 is the rest of Σ φ(s) φ(s')ᵀ
                    D[:, k : 2 * k] = self.H[a] - D[:, :k]
                    continue
                pick = switched[lo:hi, q]
                r = int(np.count_nonzero(pick))
                s_rows, next_rows = self._s_buf[:r], self._next_buf[:r]
                np.compress(pick, F, axis=0, out=s_rows)
                np.compress(pick, F_next, axis=0, out=next_rows)
                D[:, q * k : (q + 1) * k] = s_rows.T @ next_rows
            self._built[a], rebuilt = chosen.copy(), True
        return self._solve(rebuilt)

    def _solve(self, rebuilt: bool) -> NDArray[np.float64]:
        if not rebuilt and self._solution is not None:
            w, fell_back = self._solution
            if fell_back:
                warnings.warn(_SINGULAR.format("LSTDQ"), stacklevel=3)
            return w.copy()
        # Ψᵀ Ψ': action a's block row D_a lands in every fitted block row a switches on
        C = sum(np.kron(self.Z[a][:, None], D) for a, D in enumerate(self._D))
        A = self.G - self.gamma * C
        if self.ridge:
            A[np.diag_indices_from(A)] += self.ridge
        w, fell_back = _solve(A, self.b, "LSTDQ")
        w = expand_heads(w, self.n, self.p.k)
        self._solution = (w.copy(), fell_back)
        return w


def lspi(
    prepared: Prepared,
    gamma: float,
    epsilon: float = 1e-6,
    max_iterations: int = 20,
    ridge: float = 0.0,
    w0: NDArray[np.float64] | None = None,
    on_iteration: Callable[[IterationLog, NDArray[np.float64]], bool | None] | None = None,
    decoupled: bool = False,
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

    ``decoupled=True`` fits a decoupled Q on Discrete(2^n) (:class:`DecoupledLSTDQ`; weights laid out
    (head, choice, feature), greedy per head).
    """
    if decoupled:
        n = n_heads(prepared.n_actions)
        K, solver = 2 * n * prepared.k, DecoupledLSTDQ(prepared, gamma, ridge)
        improve = lambda w: decoupled_greedy(prepared.F_next, w, n)  # noqa: E731
    else:
        K, solver = prepared.k * prepared.n_actions, LSTDQ(prepared, gamma, ridge)
        improve = lambda w: greedy(prepared.F_next, w, prepared.n_actions)  # noqa: E731
    w = np.zeros(K) if w0 is None else np.asarray(w0, dtype=np.float64).copy()
    log: list[IterationLog] = []
    policy = None if w0 is None else improve(w)
    for it in range(1, max_iterations + 1):
        w_new = solver.evaluate(policy)
        # the same weights have the same greedy policy: skip the n × A products once it has settled
        same = policy is not None and np.array_equal(w_new, w)
        new_policy = policy if same else improve(w_new)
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


# LSTDQ's matrix is K × K for K = n_features × n_actions, dense (the policy couples the action blocks):
# 2**14 unknowns are a 2 GiB matrix and minutes of solving; beyond, memory runs out before anything is learnt.
MAX_LSTDQ_UNKNOWNS = 2**14


class LSPI(LinearQAlgorithm):
    """LSPI: policy iteration with LSTDQ on a fixed random sample set (thesis Figs 2.2–2.3).

    ``LSPI(env="AdaptiveDeltaPendulum-v0").learn(0, n_episodes=1000)`` collects 1000 random
    episodes and iterates until ‖w − w'‖ < ``epsilon`` or ``max_iterations`` (20, as Lagoudakis
    & Parr), logging ``train/weight_change``, ``train/policy_changes`` and ``train/converged``.
    A singular LSTDQ system falls back to least squares with a warning. Other parameters: see
    :class:`~sb3_adelta.learners.linear_q.LinearQAlgorithm`.

    :param epsilon: stopping threshold on the weight change.
    :param max_iterations: at most this many policy-iteration steps.
    """

    _hyperparameters: ClassVar[tuple[str, ...]] = (*LinearQAlgorithm._hyperparameters, "epsilon", "max_iterations")

    def __init__(self, *args: Any, epsilon: float = 1e-6, max_iterations: int = 20, **kwargs: Any) -> None:
        if not (isinstance(epsilon, (int, float)) and np.isfinite(epsilon) and epsilon > 0):
            raise ValueError(f"epsilon must be a finite number > 0, got {epsilon!r}")
        require_int("max_iterations", max_iterations)
        self.epsilon, self.max_iterations = float(epsilon), int(max_iterations)
        self.converged = False
        super().__init__(*args, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        n_actions = int(self.action_space.n)
        if self.decoupled:  # n + 1 fitted blocks (features.fitted_heads)
            what, blocks = "(n_heads + 1)", n_heads(n_actions) + 1
        else:
            what, blocks = "n_actions", n_actions
        K = self.basis.n_features * blocks
        if K > MAX_LSTDQ_UNKNOWNS:
            raise ValueError(f"LSPI solves a dense system of n_features * {what} unknowns, at most "
                             f"{MAX_LSTDQ_UNKNOWNS} (a {MAX_LSTDQ_UNKNOWNS}-square float64 matrix is 2 GiB); this "
                             f"basis and action space give {self.basis.n_features} * {blocks} = {K}: "
                             "use fewer features or actions, or FQI")

    def _max_iterations(self) -> int:
        return int(self.max_iterations)

    def _fit(self, transitions: Transitions, callback: BaseCallback | None) -> None:
        def on_iteration(entry: IterationLog, weights: NDArray[np.float64]) -> bool:
            self.policy.weights = weights  # type: ignore[attr-defined]  # callbacks see the iterate
            return self._iteration_done(entry, callback)

        prepared = prepare(transitions, self.basis, int(self.action_space.n))
        weights, _, self.converged = lspi(
            prepared, self.gamma, self.epsilon, self.max_iterations, self.ridge, on_iteration=on_iteration,
            decoupled=self.decoupled,
        )
        self.policy.weights = weights  # type: ignore[attr-defined]
        self.logger.record("train/converged", int(self.converged))
        self.logger.dump(step=len(self.training_log))
