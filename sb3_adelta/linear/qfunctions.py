"""Q-function objects of the batch learners, and the regression step Fitted Q Iteration runs on them.

A Q-function maps a batch of observations to Q(s, ·), shape ``(n, n_actions)``, and saves as plain
arrays that :mod:`sb3_adelta.linear.modelfile` reads back with every size checked:

- :class:`LinearQ`: Q(s, a) = φ(s)·w_a on a :class:`~sb3_adelta.linear.basis.Basis` (LSPI, linear FQI);
- :class:`DecoupledLinearQ`: Q(s, a) = Σ_j φ(s)·w_{j, a_j}, one head per bit a_j of a ``Discrete(2^n)``
  index (``decoupled=True``: one increase/decrease decision per adaptive-delta variable);
- :class:`TreeQ`: Q(s, a) regressed on the inputs (s, a) by an ensemble of trees (Ernst et al.'s
  tree-based FQI): a fitted scikit-learn forest while training, a :class:`TreeEnsemble` of node
  arrays after loading (they predict the same values).

Each class's ``regression(...)`` prepares one sample set for FQI (thesis Fig. 2.1) and its ``fit(target,
iteration)`` is one regression Q_{i+1} ← target, so :func:`sb3_adelta.learners.fqi.fitted_q_iteration` runs the
same loop whichever regressor it has.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from sb3_adelta.linear.basis import MAX_OBSERVATION, Basis, observation_batch, observation_magnitudes
from sb3_adelta.linear.features import (
    Prepared,
    argmax_rows,
    block_gram,
    decoupled_gram,
    decoupled_greedy,
    fitted_heads,
    head_indicators,
    n_heads,
    prepare,
)
from sb3_adelta.linear.modelfile import ArraySpec
from sb3_adelta.linear.transitions import Transitions

__all__ = ["QFunction", "LinearQ", "DecoupledLinearQ", "TreeQ", "TreeEnsemble", "IterationLog", "Backup", "Regression",
           "LinearRegression", "DecoupledRegression", "TreeRegression", "expand_heads", "TREE_ARRAYS", "MAX_ABS_Q",
           "MAX_TREE_DEPTH", "MAX_WEIGHTS"]

TREE_ARRAYS = ("tree_left", "tree_right", "tree_feature", "tree_threshold", "tree_value", "tree_roots")
# k·A, the weights of a linear Q (256 MiB of float64). LSTDQ solves a dense (k·A)² system, so an LSPI
# fit stays far below (2^16 weights already need a 32 GiB matrix); linear FQI factorises A blocks of k²,
# and the pendulum's 28 features for the 2^20 actions a model file may declare still fit.
MAX_WEIGHTS = 1 << 25
# Levels of a tree: predict() takes one vectorised step per level, so a chain of 10^6 nodes would take
# seconds per call. scikit-learn's Extra-Trees on the thesis's largest sample set (450000 mirrored
# bicycle samples, split down to 2) are 47-62 levels deep, as a random split's depth grows with log n.
MAX_TREE_DEPTH = 512
# A Q-function must be bounded by this on its observation box: the largest float64 (1.8e308) less a margin
# for the rounding of the sums that evaluate it; beyond it Q is ±inf or NaN and the greedy action is noise.
MAX_ABS_Q = 1e300


@dataclass
class IterationLog:
    """What one fitting iteration (a policy-iteration step or a fitted backup) changed."""

    iteration: int
    weight_change: float  # ‖w' − w‖ (trees: the RMS change of the fitted values)
    policy_changes: int  # samples whose greedy action at s' changed (trees: not counted, 0)


class QFunction(Protocol):
    """What the learners need of a Q: its values and its arrays for a model file."""

    n_actions: int

    def q_values(self, obs: NDArray) -> NDArray[np.float64]: ...

    def arrays(self) -> dict[str, NDArray]: ...

    def check_finite(self, observation_space: Any) -> None: ...


class Backup(NamedTuple):
    """One fitted Bellman backup: Q_{i+1}, what the next target needs of it, and what changed."""

    fitted: Any  # the fitted parameters: a weight vector (LinearQ) or a forest (TreeQ)
    next_max: NDArray[np.float64]  # max_a' Q_{i+1}(s', a') per sample, in the regression's order
    weight_change: float
    policy_changes: int


class Regression(Protocol):
    """One sample set prepared for FQI's regressions; ``rewards``/``terminated`` in its sample order."""

    rewards: NDArray[np.float64]
    terminated: NDArray[np.bool_]

    def fit(self, target: NDArray[np.float64], iteration: int) -> Backup: ...


class LinearQ:
    """Q(s, a) = φ(s)·w_a: ``weights`` are blocks of ``basis.n_features``, one per action."""

    def __init__(self, basis: Basis, weights: NDArray[np.float64]) -> None:
        weights = np.asarray(weights, float)
        if weights.ndim != 1 or len(weights) == 0 or len(weights) % basis.n_features:
            raise ValueError(f"weights must be blocks of {basis.n_features} floats, one per action, "
                             f"got shape {weights.shape}")
        self.basis, self.weights = basis, weights

    @classmethod
    def zeros(cls, basis: Basis, n_actions: int) -> LinearQ:
        return cls(basis, np.zeros(cls.n_weights(basis, n_actions)))

    @staticmethod
    def n_weights(basis: Basis, n_actions: int) -> int:
        """k·A, if within :data:`MAX_WEIGHTS` (ValueError naming both, before anything is allocated)."""
        n = basis.n_features * n_actions
        if n > MAX_WEIGHTS:
            raise ValueError(f"a basis of {basis.n_features} features for {n_actions} actions needs {n} weights, "
                             f"more than {MAX_WEIGHTS = }")
        return n

    @property
    def n_actions(self) -> int:
        return len(self.weights) // self.basis.n_features

    def q_values(self, obs: NDArray) -> NDArray[np.float64]:
        """Q(s, ·) for one observation or a batch, shape (n, n_actions)."""
        return self.basis.q_values(obs, self.weights)

    def check_finite(self, observation_space: Any) -> None:
        """ValueError unless Q is finite on the observation box: every feature bounded there
        (:meth:`Basis.feature_bounds`, with :func:`observation_magnitudes`'s bounds) and
        max_a Σ_i |w_ai| · max|φ_i| within :data:`MAX_ABS_Q`."""
        bounds = self.basis.feature_bounds(observation_magnitudes(observation_space, self.basis.obs_dim))
        if bounds is None:
            return
        unbounded = np.flatnonzero(~np.isfinite(bounds))
        if len(unbounded):
            raise ValueError(f"basis {self.basis.describe_feature(int(unbounded[0]))} overflows float64 on the "
                             "observation box (each entry within the box's bounds and float32's range, "
                             f"±{MAX_OBSERVATION:.3g}), so Q would be inf or NaN there")
        with np.errstate(over="ignore"):
            largest = float((np.abs(self.weights.reshape(-1, self.basis.n_features)) @ bounds).max())
        if not largest <= MAX_ABS_Q:
            raise ValueError(f"weights can make |Q| as large as {largest:.3g} on the observation box, more "
                             f"than {MAX_ABS_Q:g} (where float64 sums overflow)")

    # ------------------------------------------------------------------ model files
    def arrays(self) -> dict[str, NDArray]:
        return {"weights": self.weights}

    @staticmethod
    def array_specs(basis: Basis, n_actions: int) -> dict[str, ArraySpec]:
        """The arrays a model file of this Q holds, with the dtypes and shapes it allows."""
        return {"weights": ArraySpec("f", (LinearQ.n_weights(basis, n_actions),))}

    @classmethod
    def from_arrays(cls, arrays: dict[str, NDArray], basis: Basis, n_actions: int) -> LinearQ:
        """The Q of a model file's (checked) arrays; ValueError for weights it cannot use."""
        weights, shape = arrays["weights"], (basis.n_features * n_actions,)
        if weights.shape != shape or weights.dtype.kind != "f":
            raise ValueError(f"weights must be {shape} floats, got {weights.shape} {weights.dtype}")
        if not np.all(np.isfinite(weights)):
            raise ValueError("weights must be finite (NaN or inf would make every Q-value NaN)")
        return cls(basis, weights.astype(np.float64))

    @classmethod
    def from_fit(cls, fitted: NDArray[np.float64], basis: Basis, n_actions: int) -> LinearQ:
        """The Q of a :class:`Backup`'s weights."""
        return cls(basis, fitted)

    # ------------------------------------------------------------------ FQI
    @staticmethod
    def regression(transitions: Transitions, basis: Basis, n_actions: int, ridge: float = 0.0,
                   **_: Any) -> LinearRegression:
        """Least squares on the basis (the thesis's FQI): features evaluated once, sorted by action."""
        return LinearRegression(prepare(transitions, basis, n_actions), ridge)


class LinearRegression:
    """Q_{i+1} = argmin_w ‖Φw − target‖² on a prepared sample set.

    ΦᵀΦ is block-diagonal, so each action's block is factorised once (pseudo-inverse where it is
    singular) and every fit is one k×k product per action.
    """

    def __init__(self, prepared: Prepared, ridge: float = 0.0) -> None:
        p = self.prepared = prepared
        k, A = p.k, p.n_actions
        G, _ = block_gram(p)
        self.inverses = [  # one k×k factorisation per action
            np.linalg.pinv(G[a * k : (a + 1) * k, a * k : (a + 1) * k] + ridge * np.eye(k), hermitian=True)
            for a in range(A)
        ]
        self.rows = [slice(p.bounds[a], p.bounds[a + 1]) for a in range(A)]
        self.rewards, self.terminated = p.rewards, p.terminated
        self.weights = np.zeros(k * A)
        self.policy = np.zeros(len(p.rewards), dtype=np.int64)

    def fit(self, target: NDArray[np.float64], iteration: int) -> Backup:
        p, A = self.prepared, self.prepared.n_actions
        w = np.concatenate([self.inverses[a] @ (p.F[self.rows[a]].T @ target[self.rows[a]]) for a in range(A)])
        q_next = w.reshape(A, p.k) @ p.F_next.T  # Q(s', ·) as (A, n), so the max and argmax run along rows
        policy = argmax_rows(q_next)
        backup = Backup(w, q_next.max(axis=0), float(np.linalg.norm(w - self.weights)),
                        int((policy != self.policy).sum()))
        self.weights, self.policy = w, policy
        return backup


class DecoupledLinearQ:
    """Q(s, a) = Σ_j φ(s)·w_{j, a_j}: the index a of ``Discrete(2^n)`` read as n bits a_j, most significant
    first (the adaptive-delta front end's order of its variables), one head of two blocks per bit.

    ``weights`` are laid out (head, choice, feature): 2n blocks of ``basis.n_features``. The greedy action
    maximises each head on its own (exact for a sum), so it costs n comparisons, not 2^n. The fits keep
    choice 0 of heads 1 .. n − 1 at zero (:func:`~sb3_adelta.linear.features.fitted_heads`): the sum form
    cannot tell a constant moved from one head to another, and this fixes the weights without changing Q.
    """

    def __init__(self, basis: Basis, weights: NDArray[np.float64], n_actions: int) -> None:
        n = n_heads(int(n_actions))
        weights = np.asarray(weights, float)
        if weights.shape != (2 * n * basis.n_features,):
            raise ValueError(f"weights must be {2 * n} blocks of {basis.n_features} floats (head, choice), "
                             f"got shape {weights.shape}")
        self.basis, self.weights, self.n_heads, self.n_actions = basis, weights, n, int(n_actions)

    @classmethod
    def zeros(cls, basis: Basis, n_actions: int) -> DecoupledLinearQ:
        return cls(basis, np.zeros(cls.n_weights(basis, n_actions)), n_actions)

    @staticmethod
    def n_weights(basis: Basis, n_actions: int) -> int:
        """2n·k for Discrete(2^n) (ValueError unless n_actions is a power of two >= 2)."""
        return 2 * n_heads(int(n_actions)) * basis.n_features

    @property
    def head_weights(self) -> NDArray[np.float64]:
        """The weights as (head, choice, feature)."""
        return self.weights.reshape(self.n_heads, 2, -1)

    def head_values(self, obs: NDArray) -> NDArray[np.float64]:
        """Q_j(s, b) = φ(s)·w_{j, b} for every head j and choice b, shape (n, heads, 2)."""
        return (self.basis.features(obs) @ self.weights.reshape(2 * self.n_heads, -1).T).reshape(-1, self.n_heads, 2)

    def decisions(self, obs: NDArray) -> NDArray[np.int64]:
        """Each head's greedy choice (1 where Q_j(s, 1) > Q_j(s, 0), ties to 0), shape (n, heads)."""
        W = self.head_weights
        return (self.basis.features(obs) @ (W[:, 1] - W[:, 0]).T > 0).astype(np.int64)

    def greedy(self, obs: NDArray) -> NDArray[np.int64]:
        """The joint index of every head's greedy choice, shape (n,)."""
        return decoupled_greedy(self.basis.features(obs), self.weights, self.n_heads)

    def joint_weights(self) -> NDArray[np.float64]:
        """The same Q as a joint :class:`LinearQ`'s weights: w_a = Σ_j w_{j, a_j}, shape (2^n, k)."""
        return head_indicators(self.n_heads) @ self.weights.reshape(2 * self.n_heads, -1)

    def q_values(self, obs: NDArray) -> NDArray[np.float64]:
        """Q(s, ·) for all 2^n joint actions, shape (n, 2^n)."""
        return self.basis.features(obs) @ self.joint_weights().T

    def check_finite(self, observation_space: Any) -> None:
        """ValueError unless Q is finite on the observation box (as :meth:`LinearQ.check_finite`, with
        Σ_j max_b Σ_i |w_{j,b,i}| · max|φ_i| as the bound)."""
        bounds = self.basis.feature_bounds(observation_magnitudes(observation_space, self.basis.obs_dim))
        if bounds is None:
            return
        LinearQ(self.basis, self.weights).check_finite(observation_space)  # the features and each block
        with np.errstate(over="ignore"):
            largest = float((np.abs(self.head_weights) @ bounds).max(axis=1).sum())
        if not largest <= MAX_ABS_Q:
            raise ValueError(f"weights can make |Q| as large as {largest:.3g} on the observation box, more "
                             f"than {MAX_ABS_Q:g} (where float64 sums overflow)")

    # ------------------------------------------------------------------ model files
    def arrays(self) -> dict[str, NDArray]:
        return {"weights": self.weights}

    @staticmethod
    def array_specs(basis: Basis, n_actions: int) -> dict[str, ArraySpec]:
        """One array, ``weights``: 2n blocks of k floats for Discrete(2^n)."""
        return {"weights": ArraySpec("f", (DecoupledLinearQ.n_weights(basis, n_actions),))}

    @classmethod
    def from_arrays(cls, arrays: dict[str, NDArray], basis: Basis, n_actions: int) -> DecoupledLinearQ:
        """The Q of a model file's (checked) arrays; ValueError for weights it cannot use."""
        weights, shape = arrays["weights"], (cls.n_weights(basis, n_actions),)
        if weights.shape != shape or weights.dtype.kind != "f":
            raise ValueError(f"weights must be {shape} floats, got {weights.shape} {weights.dtype}")
        if not np.all(np.isfinite(weights)):
            raise ValueError("weights must be finite (NaN or inf would make every Q-value NaN)")
        return cls(basis, weights.astype(np.float64), n_actions)

    @classmethod
    def from_fit(cls, fitted: NDArray[np.float64], basis: Basis, n_actions: int) -> DecoupledLinearQ:
        """The Q of a :class:`Backup`'s weights."""
        return cls(basis, fitted, n_actions)

    # ------------------------------------------------------------------ FQI
    @staticmethod
    def regression(transitions: Transitions, basis: Basis, n_actions: int, ridge: float = 0.0,
                   **_: Any) -> DecoupledRegression:
        """Least squares on the per-head features φ(s) ⊗ e_{a_j}: features evaluated once, sorted by action."""
        return DecoupledRegression(prepare(transitions, basis, n_actions), ridge)


def expand_heads(fitted: NDArray[np.float64], n: int, k: int) -> NDArray[np.float64]:
    """The (head, choice, feature) weights of a decoupled fit's unknowns (the zero blocks filled in)."""
    w = np.zeros((2 * n, k))
    w[fitted_heads(n)] = fitted.reshape(-1, k)
    return w.reshape(-1)


class DecoupledRegression:
    """Q_{i+1} = argmin ‖Ψw − target‖² on the per-head features Ψ of a prepared sample set; the target's
    max over a' is Σ_j max_b φ(s')·w_{j, b}.

    ΨᵀΨ (n + 1 blocks square, :func:`~sb3_adelta.linear.features.decoupled_gram`) is factorised once
    (pseudo-inverse where it is singular), and every fit is one product with Ψᵀ target, built from one
    k-vector product per joint action.
    """

    def __init__(self, prepared: Prepared, ridge: float = 0.0) -> None:
        p = self.prepared = prepared
        self.n = n_heads(p.n_actions)
        G, _ = decoupled_gram(p)
        self.inverse = np.linalg.pinv(G + ridge * np.eye(len(G)), hermitian=True)
        self.Z = head_indicators(self.n)[:, fitted_heads(self.n)]
        self.rewards, self.terminated = p.rewards, p.terminated
        self.weights = np.zeros(2 * self.n * p.k)
        self.policy = np.zeros(len(p.rewards), dtype=np.int64)

    def fit(self, target: NDArray[np.float64], iteration: int) -> Backup:
        p, n = self.prepared, self.n
        rhs = sum(np.kron(self.Z[a], p.F[lo:hi].T @ target[lo:hi])  # per joint action
                  for a, (lo, hi) in enumerate(zip(p.bounds[:-1], p.bounds[1:], strict=True)))
        w = expand_heads(self.inverse @ rhs, n, p.k)
        values = (p.F_next @ w.reshape(2 * n, -1).T).reshape(-1, n, 2)  # Q_j(s', b)
        policy = decoupled_greedy(p.F_next, w, n)
        backup = Backup(w, values.max(axis=2).sum(axis=1), float(np.linalg.norm(w - self.weights)),
                        int((policy != self.policy).sum()))
        self.weights, self.policy = w, policy
        return backup


def with_action(obs: NDArray, a: int | NDArray) -> NDArray[np.float64]:
    """The tree inputs (s, a): the observation rows with the action index as a last column."""
    return np.column_stack([obs, np.broadcast_to(a, len(obs))]).astype(np.float64)


class TreeQ:
    """Q(s, a) of an ensemble of regression trees over the inputs (s, a).

    :param ensemble: a fitted scikit-learn forest or a :class:`TreeEnsemble` (anything with
        ``predict(X)``); None before fitting (Q = 0).
    """

    def __init__(self, ensemble: Any, obs_dim: int, n_actions: int) -> None:
        self.ensemble, self.obs_dim, self.n_actions = ensemble, obs_dim, n_actions

    def check_finite(self, observation_space: Any) -> None:
        """ValueError unless the loaded forest's mean of leaf values stays within :data:`MAX_ABS_Q`
        (every value is finite, see :class:`TreeEnsemble`; their sum over the trees must be too)."""
        if isinstance(self.ensemble, TreeEnsemble):
            largest = float(np.abs(self.ensemble.value).max()) * len(self.ensemble.roots)
            if not largest <= MAX_ABS_Q:
                raise ValueError(f"tree values sum to as much as {largest:.3g} over the {len(self.ensemble.roots)} "
                                 f"trees, more than {MAX_ABS_Q:g} (where float64 sums overflow)")

    def q_values(self, obs: NDArray) -> NDArray[np.float64]:
        """Q(s, a) for every row and action, (n, n_actions): one ensemble call over all (s, a) pairs."""
        obs = observation_batch(obs, self.obs_dim)
        actions = np.repeat(np.arange(self.n_actions), len(obs))
        X = with_action(np.tile(obs, (self.n_actions, 1)), actions)
        values = np.zeros(len(X)) if self.ensemble is None else self.ensemble.predict(X)
        return values.reshape(self.n_actions, -1).T

    # ------------------------------------------------------------------ model files
    def arrays(self) -> dict[str, NDArray]:
        if self.ensemble is None:
            raise ValueError("an extra-trees FQI model has nothing to save before it is fitted")
        ensemble = self.ensemble if isinstance(self.ensemble, TreeEnsemble) else TreeEnsemble.from_sklearn(
            self.ensemble)
        return ensemble.arrays()

    @staticmethod
    def array_specs(basis: Basis, n_actions: int) -> dict[str, ArraySpec]:
        """One length, the forest's node count, for the five node arrays (checked, with the file's byte
        budget, before any is read; the structure once they are), and one root per tree."""
        return {k: ArraySpec("f" if k in ("tree_threshold", "tree_value") else "i",
                             (None,) if k == "tree_roots" else ("nodes",), 1) for k in TREE_ARRAYS}

    @classmethod
    def from_arrays(cls, arrays: dict[str, NDArray], basis: Basis, n_actions: int) -> TreeQ:
        """The Q of a model file's node arrays, refused unless they form a forest over (s, a)."""
        ensemble = TreeEnsemble(*(arrays[k] for k in TREE_ARRAYS), n_inputs=basis.obs_dim + 1)
        return cls(ensemble, basis.obs_dim, n_actions)

    @classmethod
    def from_fit(cls, fitted: Any, basis: Basis, n_actions: int) -> TreeQ:
        """The Q of a :class:`Backup`'s forest."""
        return cls(fitted, basis.obs_dim, n_actions)

    # ------------------------------------------------------------------ FQI
    @staticmethod
    def regression(transitions: Transitions, basis: Basis, n_actions: int, n_estimators: int = 50,
                   min_samples_split: int = 2, seed: int | None = None, **_: Any) -> TreeRegression:
        """Extra-Trees on the raw inputs (s, a), in the samples' own order (the basis is not used)."""
        return TreeRegression(transitions, n_actions, n_estimators, min_samples_split, seed)


class TreeRegression:
    """Ernst et al.'s regression step: a fresh ``ExtraTreesRegressor`` (s, a) → target per iteration
    (all inputs tried per split, seeded with ``seed + iteration``)."""

    def __init__(self, transitions: Transitions, n_actions: int, n_estimators: int = 50,
                 min_samples_split: int = 2, seed: int | None = None) -> None:
        self.samples, self.n_actions = transitions, n_actions
        self.n_estimators, self.min_samples_split, self.seed = n_estimators, min_samples_split, seed
        self.X = with_action(transitions.obs, transitions.actions)
        self.rewards, self.terminated = transitions.rewards, transitions.terminated
        self.fitted = np.zeros(len(transitions))

    def fit(self, target: NDArray[np.float64], iteration: int) -> Backup:
        from sklearn.ensemble import ExtraTreesRegressor

        forest = ExtraTreesRegressor(
            n_estimators=self.n_estimators, max_features=None, min_samples_split=self.min_samples_split,
            random_state=None if self.seed is None else self.seed + iteration, n_jobs=1,
        ).fit(self.X, target)
        q_next = TreeQ(forest, self.X.shape[1] - 1, self.n_actions).q_values(self.samples.next_obs)
        fitted = forest.predict(self.X)
        change = float(np.linalg.norm(fitted - self.fitted) / np.sqrt(len(fitted)))
        self.fitted = fitted
        return Backup(forest, q_next.max(axis=1), change, 0)


class TreeEnsemble:
    """An averaged ensemble of regression trees stored as flat node arrays.

    Node i of the ensemble: ``left[i]``/``right[i]`` children (−1 at a leaf), split on input
    ``feature[i]`` at ``threshold[i]`` (go left when x ≤ threshold), leaf value ``value[i]``;
    ``roots`` are the trees' root nodes.
    """

    def __init__(
        self, left: NDArray, right: NDArray, feature: NDArray, threshold: NDArray, value: NDArray, roots: NDArray,
        n_inputs: int | None = None,
    ) -> None:
        n = len(left)
        arrays = (left, right, feature, threshold, value)
        if any(np.shape(a) != (n,) for a in arrays) or np.ndim(roots) != 1 or len(roots) == 0:
            raise ValueError("tree arrays must be 1-D and of equal length, with at least one root")
        self.left, self.right = np.asarray(left, np.int64), np.asarray(right, np.int64)
        self.feature, self.threshold = np.asarray(feature, np.int64), np.asarray(threshold, np.float64)
        self.value, self.roots = np.asarray(value, np.float64), np.asarray(roots, np.int64)
        self._check_structure(n_inputs)

    def _check_structure(self, n_inputs: int | None) -> None:
        """Refuse anything but a forest of at most :data:`MAX_TREE_DEPTH` levels: predict() walks down
        from the roots until every sample is at a leaf, so a cycle would never end, an index out of
        range would crash deep in numpy and a deep chain would take a step per level."""
        n, inner = len(self.left), self.left >= 0
        idx = np.flatnonzero(inner)
        if np.any(inner != (self.right >= 0)) or np.any(self.left[~inner] != -1) or np.any(self.right[~inner] != -1):
            raise ValueError("tree nodes must have two children or none (-1 for both)")
        # children after their parent (as scikit-learn numbers them) makes every path finite
        if np.any(self.left[idx] <= idx) or np.any(self.right[idx] <= idx) or np.any(self.left[idx] >= n) \
                or np.any(self.right[idx] >= n) or np.any((self.roots < 0) | (self.roots >= n)):
            raise ValueError("tree links must point forward, to nodes that exist")
        # every node is a root or the child of exactly one node: reachable once, no shared subtrees
        links = np.bincount(np.concatenate([self.left[idx], self.right[idx], self.roots]), minlength=n)
        if np.any(links != 1):
            raise ValueError("every tree node must be reachable exactly once from one root")
        # level by level from the roots (each node is met once, so this is O(nodes) and MAX_TREE_DEPTH steps)
        level = self.roots
        for _ in range(MAX_TREE_DEPTH):
            inner_here = level[self.left[level] >= 0]
            if not len(inner_here):
                break
            level = np.concatenate([self.left[inner_here], self.right[inner_here]])
        if np.any(self.left[level] >= 0):
            raise ValueError(f"trees must be at most {MAX_TREE_DEPTH} levels deep (MAX_TREE_DEPTH; scikit-learn's "
                             "on the thesis's largest sample set are ~60), these go deeper")
        limit = np.iinfo(np.int64).max if n_inputs is None else n_inputs
        if np.any((self.feature[idx] < 0) | (self.feature[idx] >= limit)):
            raise ValueError(f"tree split features must be input indices in [0, {limit})")
        if not (np.all(np.isfinite(self.threshold[idx])) and np.all(np.isfinite(self.value))):
            raise ValueError("tree thresholds and values must be finite")

    @classmethod
    def from_sklearn(cls, forest: Any) -> TreeEnsemble:
        """Flatten a fitted scikit-learn forest (or list of trees) into node arrays."""
        parts, roots, offset = [], [], 0
        for est in forest.estimators_:
            t = est.tree_
            left = np.where(t.children_left >= 0, t.children_left + offset, -1)
            right = np.where(t.children_right >= 0, t.children_right + offset, -1)
            parts.append((left, right, t.feature, t.threshold, t.value[:, 0, 0]))
            roots.append(offset)
            offset += t.node_count
        left, right, feature, threshold, value = (np.concatenate(p) for p in zip(*parts, strict=True))
        return cls(left, right, feature, threshold, value, np.array(roots), forest.n_features_in_)

    def predict(self, X: NDArray) -> NDArray[np.float64]:
        """Mean over trees of each tree's leaf value, for a batch X (n, d)."""
        # scikit-learn compares float32 inputs with float64 thresholds: do the same, bit for bit
        X = np.asarray(X, dtype=np.float32).astype(np.float64)
        node = np.repeat(self.roots[:, None], len(X), axis=1)  # (trees, n): every sample in every tree
        cols = np.broadcast_to(np.arange(len(X)), node.shape)
        while True:  # one pass per tree level, vectorised over trees and samples
            inner = self.left[node] >= 0
            if not inner.any():
                break
            go_left = X[cols, np.maximum(self.feature[node], 0)] <= self.threshold[node]
            node = np.where(inner, np.where(go_left, self.left[node], self.right[node]), node)
        return self.value[node].mean(axis=0)

    def arrays(self) -> dict[str, NDArray]:
        return dict(zip(TREE_ARRAYS, (self.left, self.right, self.feature, self.threshold, self.value, self.roots),
                        strict=True))
