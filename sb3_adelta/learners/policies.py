"""Greedy policies of the batch learners' Q-functions, in SB3's sense: ``model.policy`` of
:class:`~sb3_adelta.LSPI` and :class:`~sb3_adelta.FQI`, with ``predict`` and ``q_values`` (no torch).

The hand-written PD rule is :class:`sb3_adelta.learners.pd_rule.DeltaPDPolicy`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from sb3_adelta.linear.basis import Basis
from sb3_adelta.linear.qfunctions import DecoupledLinearQ, LinearQ, QFunction, TreeEnsemble, TreeQ

__all__ = ["GreedyQPolicy", "LinearQPolicy", "DecoupledQPolicy", "TreeQPolicy", "unfitted_policy"]


class GreedyQPolicy:
    """a = argmax_a Q(s, a) of a Q-function (ties to the lowest action); ``q`` is replaced as it is fitted."""

    def __init__(self, q: QFunction) -> None:
        self.q = q

    @property
    def n_actions(self) -> int:
        return self.q.n_actions

    def q_values(self, obs: NDArray) -> NDArray[np.float64]:
        """Q(s, ·) for one observation or a batch, shape (n, n_actions)."""
        return self.q.q_values(obs)

    def predict(
        self, observation: NDArray, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[NDArray[np.int64], None]:
        """Greedy actions for one observation or a batch, like ``BaseAlgorithm.predict``."""
        actions = np.argmax(self.q_values(observation), axis=1)  # the Q-function checks the shape
        return (actions[0] if np.ndim(observation) == 1 else actions), None


class LinearQPolicy(GreedyQPolicy):
    """Greedy policy of a linear Q: a = argmax_a φ(s)·w_a (:class:`~sb3_adelta.linear.qfunctions.LinearQ`)."""

    q: LinearQ

    def __init__(self, basis: Basis, n_actions: int, weights: NDArray[np.float64] | None = None) -> None:
        super().__init__(LinearQ.zeros(basis, n_actions) if weights is None else LinearQ(basis, weights))

    @property
    def basis(self) -> Basis:
        return self.q.basis

    @property
    def weights(self) -> NDArray[np.float64]:
        """The Q weights, blocks of ``basis.n_features`` per action."""
        return self.q.weights

    @weights.setter
    def weights(self, weights: NDArray[np.float64]) -> None:
        self.q = LinearQ(self.q.basis, weights)


class DecoupledQPolicy(GreedyQPolicy):
    """Greedy policy of a decoupled linear Q (:class:`~sb3_adelta.linear.qfunctions.DecoupledLinearQ`): each
    head's argmax on its own, returned as the joint index of ``Discrete(2^n)`` the env takes."""

    q: DecoupledLinearQ

    def __init__(self, basis: Basis, n_actions: int, weights: NDArray[np.float64] | None = None) -> None:
        super().__init__(DecoupledLinearQ.zeros(basis, n_actions) if weights is None
                         else DecoupledLinearQ(basis, weights, n_actions))

    @property
    def basis(self) -> Basis:
        return self.q.basis

    @property
    def weights(self) -> NDArray[np.float64]:
        """The Q weights, laid out (head, choice, feature)."""
        return self.q.weights

    @weights.setter
    def weights(self, weights: NDArray[np.float64]) -> None:
        self.q = DecoupledLinearQ(self.q.basis, weights, self.q.n_actions)

    def predict(
        self, observation: NDArray, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[NDArray[np.int64], None]:
        """Greedy joint actions for one observation or a batch: n comparisons per row, not 2^n."""
        actions = self.q.greedy(observation)
        return (actions[0] if np.ndim(observation) == 1 else actions), None


class TreeQPolicy(GreedyQPolicy):
    """Greedy policy of a tree-ensemble Q over inputs (s, a) (:class:`~sb3_adelta.linear.qfunctions.TreeQ`):
    ``forest`` is the fitted scikit-learn forest while training, ``ensemble`` the
    :class:`~sb3_adelta.linear.qfunctions.TreeEnsemble` after loading (they predict the same values)."""

    q: TreeQ

    def __init__(self, obs_dim: int, n_actions: int) -> None:
        super().__init__(TreeQ(None, obs_dim, n_actions))

    @property
    def obs_dim(self) -> int:
        return self.q.obs_dim

    @property
    def forest(self) -> Any:
        return None if isinstance(self.q.ensemble, TreeEnsemble) else self.q.ensemble

    @forest.setter
    def forest(self, forest: Any) -> None:
        if forest is not None or self.forest is not None:  # clearing the forest keeps a loaded ensemble
            self.q = TreeQ(forest, self.q.obs_dim, self.q.n_actions)

    @property
    def ensemble(self) -> TreeEnsemble | None:
        return self.q.ensemble if isinstance(self.q.ensemble, TreeEnsemble) else None

    @ensemble.setter
    def ensemble(self, ensemble: TreeEnsemble | None) -> None:
        if self.forest is None:  # a fitted forest, where there is one, is what predicts
            self.q = TreeQ(ensemble, self.q.obs_dim, self.q.n_actions)


def unfitted_policy(q_class: type[LinearQ] | type[DecoupledLinearQ] | type[TreeQ], basis: Basis,
                    n_actions: int) -> GreedyQPolicy:
    """The greedy policy of a ``q_class`` Q before it is fitted (Q = 0)."""
    if q_class is TreeQ:  # trees regress on the raw (s, a): of the basis only its input size matters
        return TreeQPolicy(basis.obs_dim, n_actions)
    if q_class is DecoupledLinearQ:
        return DecoupledQPolicy(basis, n_actions)
    return LinearQPolicy(basis, n_actions)
