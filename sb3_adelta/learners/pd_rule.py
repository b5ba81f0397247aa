"""The hand-written delta-modulated PD rule: a baseline with SB3's ``predict`` interface (no learning, no torch)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["DeltaPDPolicy"]


class DeltaPDPolicy:
    """Delta-modulate a PD target: increase A when Kp·θ + Kd·θ̇ is above the current A.

    For ``AdaptiveDeltaPendulum-v0`` (obs θ, θ̇, F; action 1 = increase). A positive force
    pushes θ back towards 0 (θ̈ has −α cos θ · u), so the target force is Kp·θ + Kd·θ̇ with
    Kp, Kd > 0; Kp must exceed g/α = 98 N/rad to overcome gravity. It exists to show that the
    adaptive-delta front end controls the real plant before any learning, and as a baseline.

    :param kp: proportional gain, N/rad.
    :param kd: derivative gain, N·s/rad.
    """

    def __init__(self, kp: float = 150.0, kd: float = 30.0) -> None:
        for name, value in (("kp", kp), ("kd", kd)):
            if not isinstance(value, (int, float)) or not np.isfinite(value):
                raise ValueError(f"{name} must be a finite number, got {value!r}")
        self.kp = float(kp)
        self.kd = float(kd)

    def predict(
        self,
        observation: NDArray,
        state: Any = None,
        episode_start: NDArray | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.int64], None]:
        """Decisions for one observation (3,) or a batch (n, 3), like ``BaseAlgorithm.predict``."""
        obs = np.asarray(observation, dtype=np.float64)
        if obs.shape[-1] != 3 or obs.ndim not in (1, 2):
            raise ValueError(f"observation must be (theta, theta_dot, F) or a batch of them, got shape {obs.shape}")
        target = self.kp * obs[..., 0] + self.kd * obs[..., 1]
        return (target > obs[..., 2]).astype(np.int64), None
