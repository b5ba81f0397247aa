"""Least-Squares Policy Iteration (Lagoudakis & Parr 2003; thesis §2.7) with SB3's interface."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray
from stable_baselines3.common.callbacks import BaseCallback

from sb3_adelta.envs._validate import require_int

from .batch import IterationLog, Prepared, lspi
from .linear_q import LinearQAlgorithm


class LSPI(LinearQAlgorithm):
    """LSPI: policy iteration with LSTDQ on a fixed random sample set (thesis Figs 2.2–2.3).

    ``LSPI(env="AdaptiveDeltaPendulum-v0").learn(0, n_episodes=1000)`` collects 1000 random
    episodes and iterates until ‖w − w'‖ < ``epsilon`` or ``max_iterations`` (20, as Lagoudakis
    & Parr), logging ``train/weight_change``, ``train/policy_changes`` and ``train/converged``.
    A singular LSTDQ system falls back to least squares with a warning. Other parameters: see
    :class:`~sb3_adelta.linear_q.LinearQAlgorithm`.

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

    def _fit(self, prepared: Prepared, callback: BaseCallback | None) -> None:
        def on_iteration(entry: IterationLog, weights: NDArray[np.float64]) -> bool:
            self.policy.weights = weights  # type: ignore[attr-defined]  # callbacks see the iterate
            return self._iteration_done(entry, callback)

        weights, _, self.converged = lspi(
            prepared, self.gamma, self.epsilon, self.max_iterations, self.ridge, on_iteration=on_iteration
        )
        self.policy.weights = weights  # type: ignore[attr-defined]
        self.logger.record("train/converged", int(self.converged))
        self.logger.dump(step=len(self.training_log))
