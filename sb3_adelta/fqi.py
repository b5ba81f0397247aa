"""Fitted Q Iteration (Ernst, Geurts & Wehenkel 2005; thesis §2.6): linear FQI on a prepared sample
set (:mod:`sb3_adelta.features`) and :class:`FQI` with SB3's interface.

``regressor="linear"`` is the thesis's variant: least squares on the same basis as LSPI.
``regressor="extra_trees"`` regresses Q(s, a) on (s, a) with scikit-learn's
``ExtraTreesRegressor`` (Ernst et al.'s defaults: 50 trees, all inputs tried per split, splits
down to 2 samples). Trees are saved as plain node arrays (children, feature, threshold, value)
and evaluated by :class:`TreeEnsemble` in numpy, so loading never unpickles anything.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray
from stable_baselines3.common.callbacks import BaseCallback

from sb3_adelta.envs._validate import require_int

from .basis import observation_batch
from .features import IterationLog, Prepared, argmax_rows, block_gram
from .linear_q import LinearQAlgorithm, LinearQPolicy
from .modelfile import ArraySpec

_TREE_ARRAYS = ("tree_left", "tree_right", "tree_feature", "tree_threshold", "tree_value", "tree_roots")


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
    G, _ = block_gram(p)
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
        new_policy = argmax_rows(q_next)
        entry = IterationLog(it, float(np.linalg.norm(w_new - w)), int((new_policy != policy).sum()))
        log.append(entry)
        w, policy = w_new, new_policy
        if on_iteration is not None and on_iteration(entry, w) is False:
            break
    return w, log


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
        """Refuse anything but a forest: predict() walks down from the roots until every sample is
        at a leaf, so a cycle would never end and an index out of range would crash deep in numpy."""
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
        return dict(zip(_TREE_ARRAYS, (self.left, self.right, self.feature, self.threshold, self.value, self.roots),
                        strict=True))


class TreeQPolicy:
    """Greedy policy of a tree-ensemble Q over inputs (s, a): a fitted scikit-learn forest while
    training, a :class:`TreeEnsemble` after loading (they predict the same values)."""

    def __init__(self, obs_dim: int, n_actions: int) -> None:
        self.obs_dim, self.n_actions = obs_dim, n_actions
        self.forest: Any = None
        self.ensemble: TreeEnsemble | None = None

    def _predict(self, X: NDArray) -> NDArray[np.float64]:
        if self.forest is not None:
            return self.forest.predict(X)
        if self.ensemble is not None:
            return self.ensemble.predict(X)
        return np.zeros(len(X))

    def q_values(self, obs: NDArray) -> NDArray[np.float64]:
        """Q(s, a) for every row and action, (n, n_actions): one ensemble call over all (s, a) pairs."""
        obs = observation_batch(obs, self.obs_dim)
        actions = np.repeat(np.arange(self.n_actions), len(obs))
        return self._predict(_with_action(np.tile(obs, (self.n_actions, 1)), actions)).reshape(self.n_actions, -1).T

    def predict(self, observation: NDArray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[NDArray[np.int64], None]:
        actions = np.argmax(self.q_values(observation), axis=1)
        return (actions[0] if np.ndim(observation) == 1 else actions), None


def _with_action(obs: NDArray, a: int | NDArray) -> NDArray[np.float64]:
    return np.column_stack([obs, np.broadcast_to(a, len(obs))]).astype(np.float64)


class FQI(LinearQAlgorithm):
    """Fitted Q Iteration on a fixed random sample set (thesis Fig. 2.1).

    :param n_iterations: N, the number of fitted Bellman backups (thesis: 20 pendulum, 50 bicycle).
    :param regressor: ``"linear"`` (least squares on the basis) or ``"extra_trees"``.
    :param n_estimators: trees of the extra-trees regressor (Ernst et al.: 50).
    :param min_samples_split: smallest node that is split (Ernst et al.'s n_min = 2).
    Other parameters: see :class:`~sb3_adelta.linear_q.LinearQAlgorithm`.
    """

    _hyperparameters: ClassVar[tuple[str, ...]] = (
        *LinearQAlgorithm._hyperparameters, "n_iterations", "regressor", "n_estimators", "min_samples_split",
    )

    def __init__(
        self,
        *args: Any,
        n_iterations: int = 20,
        regressor: str = "linear",
        n_estimators: int = 50,
        min_samples_split: int = 2,
        **kwargs: Any,
    ) -> None:
        require_int("n_iterations", n_iterations)
        require_int("n_estimators", n_estimators)
        require_int("min_samples_split", min_samples_split, minimum=2)
        if regressor not in ("linear", "extra_trees"):
            raise ValueError(f"regressor must be 'linear' or 'extra_trees', got {regressor!r}")
        self.n_iterations, self.regressor = int(n_iterations), regressor
        self.n_estimators, self.min_samples_split = int(n_estimators), int(min_samples_split)
        super().__init__(*args, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        if self.regressor == "extra_trees":
            self.policy = TreeQPolicy(self.observation_space.shape[0], int(self.action_space.n))  # type: ignore

    def _fit(self, prepared: Prepared, callback: BaseCallback | None) -> None:
        def on_iteration(entry: IterationLog, weights: NDArray[np.float64]) -> bool:
            self.policy.weights = weights  # type: ignore[attr-defined]
            return self._iteration_done(entry, callback)

        weights, _ = fqi_linear(prepared, self.gamma, self.n_iterations, self.ridge, on_iteration=on_iteration)
        self.policy.weights = weights  # type: ignore[attr-defined]

    def _fit_samples(self, transitions: Any, callback: BaseCallback | None) -> None:
        if self.regressor == "linear":
            return super()._fit_samples(transitions, callback)
        self._fit_trees(transitions, callback)  # the trees fit from raw (s, a), not from basis features

    def _fit_trees(self, t: Any, callback: BaseCallback | None) -> None:
        """Ernst et al.'s tree-based FQI: Q_{i+1} = regress (s, a) → r + γ max_a' Q_i(s', a')."""
        from sklearn.ensemble import ExtraTreesRegressor

        X = _with_action(t.obs, t.actions)
        n_actions = int(self.action_space.n)
        q_next = np.zeros((len(t), n_actions))
        policy = self.policy  # TreeQPolicy
        previous = np.zeros(len(t))
        for it in range(1, self.n_iterations + 1):
            target = t.rewards + self.gamma * np.where(t.terminated, 0.0, q_next.max(axis=1))
            forest = ExtraTreesRegressor(
                n_estimators=self.n_estimators, max_features=None, min_samples_split=self.min_samples_split,
                random_state=None if self.seed is None else self.seed + it, n_jobs=1,
            ).fit(X, target)
            policy.forest, policy.ensemble = forest, None  # type: ignore[attr-defined]
            q_next = policy.q_values(t.next_obs)  # type: ignore[attr-defined]
            fitted = forest.predict(X)
            entry = IterationLog(it, float(np.linalg.norm(fitted - previous) / np.sqrt(len(t))), 0)
            previous = fitted
            if not self._iteration_done(entry, callback):
                break

    def _arrays(self) -> dict[str, NDArray]:
        if self.regressor == "linear":
            return super()._arrays()
        policy = self.policy  # TreeQPolicy
        if policy.forest is not None:  # type: ignore[attr-defined]
            return TreeEnsemble.from_sklearn(policy.forest).arrays()  # type: ignore[attr-defined]
        if policy.ensemble is not None:  # type: ignore[attr-defined]
            return policy.ensemble.arrays()  # type: ignore[attr-defined]
        raise ValueError("an extra-trees FQI model has nothing to save before it is fitted")

    @classmethod
    def _array_specs(cls, config: dict[str, Any], basis: Any, n_actions: int) -> dict[str, ArraySpec]:
        if config["hyperparameters"].get("regressor", "linear") == "linear":
            return super()._array_specs(config, basis, n_actions)
        # node arrays of any length (checked against the byte bound before reading), then the structure
        return {k: ArraySpec("f" if k in ("tree_threshold", "tree_value") else "i", (None,), 1) for k in _TREE_ARRAYS}

    def _set_arrays(self, arrays: dict[str, NDArray]) -> None:
        if self.regressor == "linear":
            return super()._set_arrays(arrays)
        n_inputs = self.observation_space.shape[0] + 1  # (s, a)
        self.policy.ensemble = TreeEnsemble(  # type: ignore[attr-defined]
            *(arrays[k] for k in _TREE_ARRAYS), n_inputs=n_inputs
        )


__all__ = ["FQI", "fqi_linear", "TreeEnsemble", "TreeQPolicy", "LinearQPolicy"]
