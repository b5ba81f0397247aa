"""Next-step autoreset bookkeeping shared by the native vector envs."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray


def split_rows(prev_done: NDArray[np.bool_], all_rows: NDArray[np.bool_]) -> tuple[NDArray[np.int64], NDArray]:
    """Rows the env resets this step (indices; few per step) and the mask of rows that really step.

    ``all_rows`` (all True) is returned as the mask when nothing resets, to avoid a copy.
    """
    resetting = np.flatnonzero(prev_done)
    if not len(resetting):
        return resetting, all_rows
    live = all_rows.copy()
    live[resetting] = False
    return resetting, live


def live_noise(
    draw: Callable[[np.random.Generator, int], NDArray[np.float64] | float],
    rng: np.random.Generator,
    resetting: NDArray[np.int64],
    live: NDArray[np.bool_],
) -> NDArray[np.float64] | float:
    """Noise drawn only for the rows that really step, so one row reproduces the single env's stream."""
    if not len(resetting):
        return draw(rng, len(live))
    noise = np.zeros(len(live))
    noise[live] = draw(rng, len(live) - len(resetting))
    return noise
