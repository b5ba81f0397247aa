"""The integer-path controller as a finite-state machine: one table lookup per row and variable and step.

On the integer path (§4.3) the state of one action variable is finite: a level in [0, R − 1], a shift
exponent in [log2 Δmin, log2 Δmax], e_prev in {−1, 0, +1} and, for CVSD, the run counter (which matters
only up to ``run_length``). :class:`StateTable` numbers these states and records, per state and decision
code, the successor that the controller's own batched arithmetic computes (it is handed the step as a
function, so the table is bit for bit that arithmetic, not a second transcription of Fig. 4.4).

A decision *code* is ``2 m + up`` (magnitude index m, up = 1 for an increase) or the identity code
``2 M`` of a variable that does not decide this step (one-at-a-time decisions). The transitions are the
same for every variable; the tables are laid out per variable anyway, so that one index, the *entry*
``variable · n_states + state``, reads A (which differs per variable) as well as the successor: a step
is ``entries = T.take(entries · n_codes + codes)``. The tables are kept small (one value per entry, not
per entry and code), as they share the cache with the plant's step.

Only numpy is imported here, as in the controller.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

__all__ = ["StateTable", "TABLE_SIZE"]

TABLE_SIZE = 1 << 20  # at most this many entries (variables × states × codes): each table ≤ 8 MB

# successors(level, shift, e_prev, run, e, magnitude) -> (level, shift, e_prev, run), on (N, 1) int64 arrays
Successors = Callable[..., tuple[NDArray[np.int64], ...]]


class StateTable:
    """The states of one action variable, numbered, and (after :meth:`build`) the per-entry tables.

    :param resolution: R, the number of levels.
    :param shift_bounds: the smallest and largest shift exponent (log2 Δmin, log2 Δmax).
    :param run_length: CVSD's run length (2: the run counter is never used and stays 0).
    :param n_magnitudes: M, the number of step multipliers.
    :param n_vars: the number of action variables.

    After :meth:`build`: ``T`` (the successor entry of entry · n_codes + code), ``A`` (float64), ``delta``
    (Δ in levels, float64) and ``e_prev`` (int64) per entry, all flat and read-only.
    """

    def __init__(self, resolution: int, shift_bounds: tuple[int, int], run_length: int, n_magnitudes: int,
                 n_vars: int) -> None:
        self.resolution, (self.shift_min, shift_max) = resolution, shift_bounds
        self.n_shifts = shift_max - self.shift_min + 1
        self.run_length = run_length
        self.n_runs = 1 if run_length == 2 else run_length + 1  # run counts 0 (reset) .. run_length (or more)
        self.n_codes = 2 * n_magnitudes + 1  # the last one keeps the state (a variable that does not decide)
        self.n_states = resolution * self.n_shifts * 3 * self.n_runs
        self.n_vars = n_vars
        self.size = n_vars * self.n_states * self.n_codes  # of T
        self._offsets = np.arange(n_vars, dtype=np.int64) * self.n_states  # variable j's states follow j − 1's
        self.T: NDArray[np.int64] | None = None
        self.A: NDArray[np.float64] | None = None
        self.delta: NDArray[np.float64] | None = None
        self.e_prev: NDArray[np.int64] | None = None

    def state_of(self, level: NDArray, shift: NDArray, e_prev: NDArray, run: NDArray) -> NDArray[np.int64]:
        """The number of each state given by its parts (int64 arrays of one shape)."""
        state = (level * self.n_shifts + (shift - self.shift_min)) * 3 + (e_prev + 1)
        if self.n_runs == 1:
            return state
        return state * self.n_runs + np.minimum(run, self.run_length)  # a longer run steps as run_length does

    def parts(self, state: NDArray[np.int64]) -> tuple[NDArray[np.int64], ...]:
        """Level, shift, e_prev and run of numbered states (inverse of :meth:`state_of`)."""
        rest, run = np.divmod(state, self.n_runs)
        rest, e_prev = np.divmod(rest, 3)
        level, shift = np.divmod(rest, self.n_shifts)
        return level, shift + self.shift_min, e_prev - 1, run

    def entries_of(self, state: NDArray[np.int64]) -> NDArray[np.int64]:
        """The entries of states, shape ``(rows, n_vars)``: column j is variable j."""
        return state + self._offsets

    def states_of(self, entries: NDArray[np.int64]) -> NDArray[np.int64]:
        """The states of entries (inverse of :meth:`entries_of`)."""
        return entries - self._offsets

    def build(self, successors: Successors, A_by_level: NDArray[np.float64]) -> None:
        """Make the tables: ``successors`` steps rows of single-variable states by the controller's
        arithmetic (all rows with the same decision and magnitude); ``A_by_level`` is A per variable
        and level, shape ``(n_vars, R)``."""
        N, n_codes = self.n_states, self.n_codes
        state = np.arange(N, dtype=np.int64)
        level, shift, e_prev, run = (x[:, None] for x in self.parts(state))
        following = np.empty((N, n_codes), dtype=np.int64)
        for code in range(n_codes - 1):
            magnitude, up = divmod(code, 2)
            e = np.full((N, 1), 2 * up - 1, dtype=np.int64)
            following[:, code] = self.state_of(*successors(level, shift, e_prev, run, e, magnitude))[:, 0]
        following[:, -1] = state
        # (j·N + s)·n_codes + code → j·N + s': the same successors in each variable's block
        T = following[None] + self._offsets[:, None, None]
        level, shift, e_prev = level[:, 0], shift[:, 0], e_prev[:, 0]
        self.A = A_by_level[:, level].reshape(-1)
        self.delta = np.tile(np.left_shift(1, shift).astype(np.float64), self.n_vars)
        self.e_prev = np.tile(e_prev, self.n_vars)
        for table in (self.A, self.delta, self.e_prev):
            table.flags.writeable = False
        T = T.reshape(-1)
        T.flags.writeable = False
        self.T = T  # last: a table with T set is complete
