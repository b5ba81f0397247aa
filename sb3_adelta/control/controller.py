"""The adaptive-delta continuous-action controller (thesis Fig. 4.4, §4.3).

Each step the policy only decides, per action variable, *increase* (e = +1) or *decrease*
(e = -1). The step size Δ adapts like adaptive delta modulation::

    Δ_n = clip(Δ_{n-1} · K^(e_n · e_{n-1}), Δmin, Δmax)
    A_n = clip(A_{n-1} + e_n · Δ_n · (Amax − Amin) / (R − 1), Amin, Amax)

Conventions (also in docs/architecture.md, "Conventions"):

- A is held as a *level* on the grid of R levels, ``A = Amin + level · (Amax − Amin)/(R − 1)``,
  and Δ is measured in levels. Working in level units keeps the arithmetic exact (the float path
  then gives bit-for-bit the same A as the integer path of §4.3).
- Reset: e_prev = 0, so the first step uses Δ unchanged; Δ = ``initial_delta`` (default Δmin);
  A = ``initial_action`` (default: grid level ``R // 2``, the upper of the two middle levels for
  even R, e.g. +0.196 N for ±50 N at R = 256).
- ``mode="constant"`` is the thesis's non-adaptive scheme: Δ stays at ``initial_delta``.

Only numpy is imported here: the controller must start fast and run without torch.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sb3_adelta.control.config import AdaptiveDeltaConfig
from sb3_adelta.control.state_table import TABLE_SIZE, StateTable
from sb3_adelta.envs.checks import require_int

try:  # the clip ufunc itself (numpy >= 2 keeps it in _core, numpy 1 in core)
    from numpy._core.umath import clip as _clip_ufunc
except ImportError:  # pragma: no cover - numpy 1
    from numpy.core.umath import clip as _clip_ufunc

__all__ = ["AdaptiveDelta", "ROW_STATES"]

ROW_STATES = 1 << 13  # the one-row path remembers at most this many controller states (a few MB)

A_TABLE_SIZE = 1 << 20  # the integer path tabulates A per level up to this many levels × variables (8 MB)


def _is_power_of_two(x: float) -> bool:
    """True for 1, 2, 4, ... (the values a left shift of 1 can reach)."""
    return x >= 1 and float(x).is_integer() and (int(x) & (int(x) - 1)) == 0


class AdaptiveDelta:
    """Batched adaptive-delta controller over ``n_rows`` × ``n_vars`` action variables.

    :param low: Amin per action variable (scalar or 1-D array), physical units.
    :param high: Amax per action variable, same shape as ``low``; every ``low < high``.
    :param config: the settings (:class:`~sb3_adelta.control.config.AdaptiveDeltaConfig`: R, K or
        K_up/K_down, run length, Δ bounds and Δ0, A0, mode, magnitudes, skew); None: Fig. 4.4's defaults.
    :param settings: settings by name, overriding ``config`` (``AdaptiveDelta(-1, 1, K=1.5)``).
    :param integer_path: ``None`` picks the integer path (level index and shift exponent,
        §4.3) whenever it is exact: K = 2, power-of-two Δmin, Δmax, initial Δ and an initial
        action on the grid. ``True`` demands it, ``False`` forces the float path.

    On the integer path with A tabulated (no skew), batched steps run as a finite-state machine: each row
    and variable holds the number of its state, and a step looks up the successor in a table that
    :mod:`~sb3_adelta.control.state_table` made by running this arithmetic once on every state
    (:meth:`state_table`, :meth:`step_codes`). The array views are made from the numbers when read.
    """

    def __init__(
        self,
        low: ArrayLike,
        high: ArrayLike,
        config: AdaptiveDeltaConfig | None = None,
        *,
        integer_path: bool | None = None,
        **settings: Any,
    ) -> None:
        self.config = config = AdaptiveDeltaConfig.make(config, **settings)
        self.low, self.high = _check_range(low, high)
        self.n_vars = self.low.size
        self.resolution, self.K, self.mode = config.resolution, config.K, config.mode
        self.K_up, self.K_down = config.factors
        self.run_length, self.magnitudes = config.run_length, config.magnitudes
        self.skew = config.make_skew()
        self.delta_min, self.delta_max, self.initial_delta = config.deltas
        self._unit = (self.high - self.low) / (self.resolution - 1)  # one level, physical units
        self._mid, self._half = (self.low + self.high) / 2, (self.high - self.low) / 2  # for a skewed grid
        self._top = self.resolution - 1  # highest level index
        level0 = self._initial_level(config.initial_action)
        exact = (
            _is_power_of_two(self.K_up) and _is_power_of_two(self.K_down)
            and all(float(m).is_integer() for m in self.magnitudes)
            and all(_is_power_of_two(d) for d in (self.delta_min, self.delta_max, self.initial_delta))
            and bool(np.all(level0 == np.rint(level0)))
        )
        if integer_path is None:
            integer_path = exact
        elif integer_path and not exact:
            raise ValueError(
                "integer_path=True needs power-of-two K_up and K_down (K=2), power-of-two delta_min, delta_max "
                "and initial_delta (>= 1) and an initial_action on the grid"
            )
        self.integer_path = bool(integer_path)
        self._set_up_path(level0)
        # The one-row path's memory of states and their successors (integer path only; see step_row). It
        # depends on the settings alone, so the copies fresh() makes share it.
        self._row_states: list[tuple] = []
        self._row_index: dict[tuple, int] = {}
        self._row_memo: dict[int, int] | None = {} if self.integer_path else None
        # The number of the one row's state among those remembered (None: not remembered, or no row loaded):
        # the same number means the same state for this controller and the copies fresh() makes. Read it only.
        self.row_number: int | None = None
        self.reset(1)

    def _initial_level(self, initial_action: ArrayLike | None) -> NDArray[np.float64]:
        """The grid level of A after reset, per variable (default R // 2)."""
        if initial_action is None:
            return np.full(self.n_vars, float(self.resolution // 2))
        try:
            a0 = np.broadcast_to(np.asarray(initial_action, dtype=np.float64), self.low.shape)
        except (TypeError, ValueError) as err:
            raise ValueError(f"initial_action must be a number or {self.n_vars} numbers (one per action "
                             f"variable), got {initial_action!r}") from err
        if not (np.all(np.isfinite(a0)) and np.all((a0 >= self.low) & (a0 <= self.high))):
            raise ValueError(
                f"initial_action must lie in [low, high] = [{self.low}, {self.high}], got {initial_action!r}"
            )
        if self.skew is None:
            level0 = (a0 - self.low) * self._top / (self.high - self.low)
        else:  # the level whose skewed value is A0
            level0 = (self.skew.inverse(np.clip((a0 - self._mid) / self._half, -1.0, 1.0)) + 1.0) * self._top / 2
        # Snap values within rounding of a level onto it, so A = level exactly round-trips.
        nearest = np.rint(level0)
        return np.where(np.abs(level0 - nearest) < 1e-9, nearest, level0)

    def _set_up_path(self, level0: NDArray[np.float64]) -> None:
        """The constants of the integer or float path, and the Δ rule of the mode."""
        self._centre = self._top / 2
        if self.integer_path:
            self._level0 = level0.astype(np.int64)
            self._level_bounds = (0, self._top)
            self._shift_min = int(math.log2(self.delta_min))
            self._shift_max = int(math.log2(self.delta_max))
            self._shift0 = int(math.log2(self.initial_delta))
            # the exponent's move for K^(−1), K^0, K^(+1): −log2 K_down, 0, +log2 K_up
            self._shift_moves = np.array([-int(math.log2(self.K_down)), 0, int(math.log2(self.K_up))])
            self._unit_moves = bool(np.array_equal(self._shift_moves, [-1, 0, 1]))
        else:
            # The float path counts levels from the centre of the grid, so a mirrored row (level
            # R − 1 − k) is the exact negation of its twin: negation commutes with every step.
            self._level0 = level0 - self._centre
            self._level_bounds = (-self._centre, self._centre)
            # K^(e·e_prev) for e·e_prev in {-1, 0, +1}, looked up rather than raised to a power.
            self._k_pow = np.array([1.0 / self.K_down, 1.0, self.K_up])
        # the multipliers as the path's number type, looked up by the decision's magnitude index
        self._multipliers = np.array(self.magnitudes, dtype=np.int64 if self.integer_path else np.float64)
        # On the integer path A is a function of the level alone: a step looks it up in a table made by
        # _level_to_A (the same floats), one take instead of a dozen array operations. A skewed grid is
        # computed, so that every A comes from one evaluation of the skew on the same kind of array.
        self._A_table: NDArray[np.float64] | None = None
        self._A_offsets: NDArray[np.int64] | None = None
        self._tabulate = self.integer_path and self.skew is None and self.resolution * self.n_vars <= A_TABLE_SIZE
        # With A tabulated the state of a variable is finite and small enough to number: batched steps then
        # look up each row's successor (see state_table.py). The table is built on the first batched step
        # and shared by the copies fresh() makes (it depends on the settings alone).
        self.n_codes = 2 * len(self.magnitudes) + 1
        self._table: StateTable | None = None
        if self._tabulate:
            table = StateTable(self.resolution, (self._shift_min, self._shift_max), self.run_length,
                               len(self.magnitudes), self.n_vars)
            if table.size <= TABLE_SIZE:
                self._table = table
                self._entry0 = table.entries_of(table.state_of(
                    self._level0[None], np.full((1, self.n_vars), self._shift0), np.zeros((1, self.n_vars),
                                                                                           dtype=np.int64), 0))
        # The Δ rule is fixed for the controller's life: pick it once, not on every step.
        # (Stored unbound, so a shallow copy made by :meth:`fresh` steps its own arrays.)
        if self.mode == "constant":
            self._delta_rule = AdaptiveDelta._keep_delta
        elif self.integer_path:
            self._delta_rule = AdaptiveDelta._shift_delta
        else:
            self._delta_rule = AdaptiveDelta._scale_delta

    # ------------------------------------------------------------------ state
    def reset(self, n_rows: int = 1) -> NDArray[np.float64]:
        """Start ``n_rows`` fresh rows (e_prev = 0, Δ and A at their initial values); return A."""
        require_int("n_rows", n_rows)
        shape = (int(n_rows), self.n_vars)
        self._row: tuple | None = None  # the one row's state as Python numbers (see step_row)
        self.row_number = None
        self._row_ahead = False  # True while the row holds steps the batched state does not
        if self._table is not None:  # the state is the entries; the arrays are made when read
            self._entries: NDArray[np.int64] | None = np.broadcast_to(self._entry0, shape).copy()
            self._stale = True
            return self.A
        self._entries = None
        self._level = np.broadcast_to(self._level0, shape).copy()
        if self.integer_path:
            self._shift = np.full(shape, self._shift0, dtype=np.int64)
            self._delta = np.left_shift(1, self._shift)  # Δ = 2^shift, an integer number of levels
        else:
            self._delta = np.full(shape, self.initial_delta)
        self._e_prev = np.zeros(shape, dtype=np.int64)
        self._run = np.zeros(shape, dtype=np.int64)  # equal decisions in a row so far (CVSD)
        self._A = self._level_to_A(self._level)
        self._A0 = self._A[0].copy()
        return self.A

    def reset_rows(self, rows: ArrayLike, validate: bool = True) -> None:
        """Reset only some rows (e.g. the sub-envs that autoreset): ``rows`` is a boolean mask of
        length ``n_rows`` or row indices. ``validate=False`` skips the checks, for a caller that made
        the indices itself (the vector wrapper's autoreset rows, from ``nonzero()``)."""
        rows = np.asarray(rows)
        if not validate:
            pass
        elif rows.dtype == np.bool_:
            if rows.shape != (self.n_rows,):
                raise ValueError(f"rows mask must have shape ({self.n_rows},), got {rows.shape}")
        elif not np.issubdtype(rows.dtype, np.integer) or rows.size and (
                rows.min() < -self.n_rows or rows.max() >= self.n_rows):
            raise ValueError(f"rows must be a boolean mask or indices in [0, {self.n_rows}), got {rows!r}")
        self._drop_row()
        self._reset_rows(rows)

    def fresh(self, n_rows: int) -> AdaptiveDelta:
        """A controller with these settings and ``n_rows`` rows just reset; this one is unchanged."""
        new = copy.copy(self)  # the settings are shared (never written); reset gives it its own state arrays
        new.reset(n_rows)
        return new

    def keep_rows(self, rows: NDArray) -> None:
        """Keep only ``rows`` (indices, in the given order): batched rollouts drop finished rows."""
        rows = np.asarray(rows)
        if not np.issubdtype(rows.dtype, np.integer) or np.any((rows < 0) | (rows >= self.n_rows)):
            raise ValueError(f"rows must be indices in [0, {self.n_rows}), got {rows!r}")
        self._drop_row()
        if self._entries is not None:
            self._entries, self._stale = self._entries[rows], True
            return
        self._level, self._delta, self._e_prev, self._run, self._A = (
            self._level[rows], self._delta[rows], self._e_prev[rows], self._run[rows], self._A[rows]
        )
        if self.integer_path:
            self._shift = self._shift[rows]

    def _reset_rows(self, rows: NDArray) -> None:
        if self._entries is not None:
            if self.n_vars == 1 and rows.dtype != np.bool_:  # indices into a 1-D view: faster than 2-D
                self._entries.reshape(-1)[rows] = self._entry0[0, 0]
            else:
                self._entries[rows] = self._entry0[0]
            self._stale = True
            return
        if self.n_vars == 1 and rows.dtype != np.bool_:  # indices into 1-D views: a third of the 2-D cost
            self._reset_flat(rows)
            return
        self._level[rows] = self._level0
        if self.integer_path:
            self._shift[rows] = self._shift0
        self._delta[rows] = self.initial_delta
        self._e_prev[rows] = 0
        if self.run_length != 2:  # with runs of 2 the count is never read nor written: it stays 0
            self._run[rows] = 0
        self._A[rows] = self._A0

    def _reset_flat(self, rows: NDArray) -> None:
        """:meth:`_reset_rows` of a one-variable controller, by row indices (the state arrays are all
        C-contiguous, so ``reshape(-1)`` is a view)."""
        self._level.reshape(-1)[rows] = self._level0[0]
        if self.integer_path:
            self._shift.reshape(-1)[rows] = self._shift0
        self._delta.reshape(-1)[rows] = self.initial_delta
        self._e_prev.reshape(-1)[rows] = 0
        if self.run_length != 2:
            self._run.reshape(-1)[rows] = 0
        self._A.reshape(-1)[rows] = self._A0[0]

    def action_at(self, level: ArrayLike) -> NDArray[np.float64]:
        """A in physical units at grid levels in [0, R − 1] (shape ``(rows, n_vars)``), computed as a step
        computes it: the one formula for what the front end observes and what an export tabulates."""
        level = np.asarray(level, dtype=np.int64 if self.integer_path else np.float64)
        if level.ndim != 2 or level.shape[1] != self.n_vars or np.any((level < 0) | (level > self._top)):
            raise ValueError(f"level must be grid levels in [0, {self._top}] of shape (rows, {self.n_vars}), "
                             f"got shape {level.shape}")
        return self._level_to_A(level if self.integer_path else level - self._centre)

    def _level_to_A(self, level: NDArray) -> NDArray[np.float64]:
        """A = Amin + level · (Amax − Amin)/(R − 1), counted from the nearer bound.

        Levels in the upper half are counted down from Amax (Amax − (R − 1 − level) · unit), so both
        bounds are hit exactly and the grid is mirror-symmetric to the bit: level R − 1 − k gives
        Amin + Amax − A(k), which is exactly −A(k) on a symmetric range (floating-point negation is
        exact). Mirrored transitions of a symmetric plant then reproduce bit for bit.
        """
        x = level - self._centre if self.integer_path else level  # levels from the centre
        if self.skew is not None:
            return self._skewed(x)
        A = np.empty(x.shape)
        for j in range(x.shape[1]):  # per variable: (rows, 1–2) arrays broadcast slowly against (n_vars,)
            xj, unit = x[:, j], self._unit[j]
            below = xj + self._centre
            below *= unit
            below += self.low[j]
            above = self._centre - xj
            above *= unit
            np.subtract(self.high[j], above, out=above)
            A[:, j] = np.where(xj <= 0, below, above)
        return A

    def _skewed(self, x: NDArray) -> NDArray[np.float64]:
        """A = mid + f(x / centre) · half, with the bounds hit exactly (f(±1) = ±1); an odd f on a
        symmetric range gives exactly −A for the mirrored level, as the uniform grid does."""
        y = self.skew(np.asarray(x, dtype=np.float64) / self._centre)
        return np.where(y >= 1.0, self.high, np.where(y <= -1.0, self.low, self._mid + y * self._half))

    @property
    def n_rows(self) -> int:
        """Number of independent rows (e.g. sub-environments)."""
        return (self._level if self._entries is None else self._entries).shape[0]

    @property
    def A(self) -> NDArray[np.float64]:
        """Current action, physical units, shape ``(n_rows, n_vars)`` (read-only view)."""
        self._sync_arrays()
        return _read_only(self._A)

    @property
    def level(self) -> NDArray:
        """Current action as a grid level in [0, R − 1] (read-only)."""
        self._sync_arrays()
        return _read_only(self._level if self.integer_path else self._level + self._centre)

    @property
    def delta(self) -> NDArray[np.float64]:
        """Current Δ in levels, shape ``(n_rows, n_vars)`` (a float64 copy)."""
        self._sync_arrays()
        return self._delta.astype(np.float64)

    @property
    def e_prev(self) -> NDArray[np.int64]:
        """Last decision per variable (0 right after reset), read-only view."""
        self._sync_arrays()
        return _read_only(self._e_prev)

    # ------------------------------------------------------------------ step
    def step(self, e: ArrayLike, validate: bool = True, active: ArrayLike | None = None,
             magnitude: ArrayLike | None = None, copy: bool = True) -> NDArray[np.float64]:
        """Apply decisions ``e`` (shape ``(n_rows, n_vars)``, values ±1); return the new A (read-only).

        The controller keeps its own copy of ``e`` as e_prev, so the caller may reuse its array.
        ``validate=False`` skips the checks of ``e``, for callers that made it themselves as ±1
        integers of the right shape (the front ends' :func:`~sb3_adelta.frontends.batched.decode_decisions`).
        ``active``: a boolean ``(n_rows, n_vars)`` mask of the variables that decide this step; the
        others keep A, Δ and e_prev (deciding one variable at a time, thesis §4.4).
        ``magnitude``: per row and variable, the index of the multiplier in ``magnitudes`` (default 0).
        ``copy=False`` (with ``validate=False``) keeps ``e`` itself as e_prev, for a caller that made it
        for this step and hands it over (the front ends' decoders): one array copy less per step (on the
        arithmetic path; a step by the transition table keeps no array of the caller's).
        """
        self._drop_row()
        if active is not None:
            keep = ~np.asarray(active, dtype=np.bool_)
            if keep.shape != (self.n_rows, self.n_vars):
                raise ValueError(f"active must be a boolean mask of shape (n_rows, n_vars) = "
                                 f"{(self.n_rows, self.n_vars)}, got {keep.shape}")
            if self._entries is None:
                return self._step_some(e, keep, validate, magnitude)
            e = np.where(keep, 1, e)  # as _step_some: an inactive variable's decision is not looked at
        if validate:
            self._check_magnitude(magnitude)
            e = self._check_e(e)
        if self._entries is not None:  # by the transition table: the codes of the decisions
            self.step_codes(self.decision_codes(e, None if active is None else ~keep, magnitude))
            return _read_only(self._table.A.take(self._entries))
        mult = self._multiplier(magnitude)
        if validate or copy or not (isinstance(e, np.ndarray) and e.dtype == np.int64 and e.flags.c_contiguous):
            e = np.array(e, dtype=np.int64)  # np.array copies: e_prev is ours
        return self._step(e, mult)

    def _check_e(self, e: ArrayLike) -> NDArray:
        """``e`` as an array, checked: shape (n_rows, n_vars), numbers −1 or +1."""
        e = np.asarray(e)
        if e.shape != (self.n_rows, self.n_vars):
            raise ValueError(f"e must have shape (n_rows, n_vars) = {(self.n_rows, self.n_vars)}, got {e.shape}")
        if e.dtype.kind not in "iuf":
            raise ValueError(f"e must hold numbers -1 or +1, got dtype {e.dtype}")
        if not np.all((e == 1) | (e == -1)):
            raise ValueError(f"e must contain only -1 (decrease) or +1 (increase), got {np.unique(e)}")
        return e

    def _check_magnitude(self, magnitude: ArrayLike | None) -> None:
        """Magnitude indices must be integers in [0, M) of shape (n_rows, n_vars) (None: index 0)."""
        if magnitude is None:
            return
        m = np.asarray(magnitude)
        if m.shape != (self.n_rows, self.n_vars) or m.dtype.kind not in "iu" or m.size and (
                m.min() < 0 or m.max() >= len(self.magnitudes)):
            raise ValueError(f"magnitude must be integers in [0, {len(self.magnitudes)}) of shape "
                             f"{(self.n_rows, self.n_vars)}, got {m!r}")

    def _multiplier(self, magnitude: ArrayLike | None) -> NDArray | None:
        """The multipliers of the magnitude indices (None: index 0; None back when it is all 1)."""
        if magnitude is None:
            return None if self.magnitudes[0] == 1 else self._multipliers[0]
        if len(self.magnitudes) == 1 and self.magnitudes[0] == 1:
            return None
        return self._multipliers[np.asarray(magnitude)]

    def decision_codes(self, e: ArrayLike, active: ArrayLike | None = None,
                       magnitude: ArrayLike | None = None) -> NDArray[np.int64]:
        """The code of each decision, as :meth:`step_codes` takes them: ``2 m + 1`` increases by magnitude
        index m, ``2 m`` decreases, ``n_codes − 1`` keeps a variable that does not decide (``active`` False).
        The arguments are those of :meth:`step`, unchecked."""
        codes = (np.asarray(e) > 0).astype(np.int64)
        if magnitude is not None:
            codes += 2 * np.asarray(magnitude, dtype=np.int64)
        if active is not None:
            codes = np.where(active, codes, self.n_codes - 1)
        return codes

    def step_codes(self, codes: NDArray[np.int64]) -> NDArray[np.int64] | None:
        """:meth:`step` by decision codes (int64, shape ``(n_rows, n_vars)``, values in [0, n_codes), as
        :meth:`decision_codes` makes them; not checked). With a transition table (:meth:`state_table`) a
        step is one lookup per row and variable, and the new entries are returned (the caller must not
        change them); else None, after the arithmetic of :meth:`step`."""
        self._drop_row()
        table = self._table
        if table is None or table.T is None and self.state_table() is None:
            magnitude, up = np.divmod(codes, 2)
            active = codes != self.n_codes - 1
            self.step(np.where(up == 1, 1, -1), validate=False, active=None if active.all() else active,
                      magnitude=None if len(self.magnitudes) == 1 else np.minimum(magnitude, len(self.magnitudes) - 1))
            return None
        entries = self._entries * table.n_codes
        entries += codes
        self._entries = entries = table.T.take(entries)
        self._stale = True
        return entries

    def state_table(self, build: bool = True) -> StateTable | None:
        """The transition table of batched steps and its per-entry A, Δ and e_prev (built on the first
        call; ``build=False``: None until built), or None where the state is not tabulated (float path,
        skewed grid, too many states)."""
        table = self._table
        if table is not None and table.T is None:
            if not build:
                return None
            table.build(self._successors, self._A_by_level().reshape(self.n_vars, self.resolution))
        return table

    @property
    def entries(self) -> NDArray[np.int64] | None:
        """The state of each row and variable as its entry in :meth:`state_table` (the caller must not
        change it), or None without a table."""
        self._sync_state()
        return self._entries

    def _successors(self, level: NDArray[np.int64], shift: NDArray[np.int64], e_prev: NDArray[np.int64],
                    run: NDArray[np.int64], e: NDArray[np.int64], magnitude: int) -> tuple[NDArray[np.int64], ...]:
        """One :meth:`_step` of rows of single-variable states (shape (N, 1)), all with decision ``e`` and
        magnitude index ``magnitude``: the arithmetic the transition table records."""
        rows = copy.copy(self)  # the settings, with arrays of its own (a copy without a table steps by _step)
        rows._table, rows._entries, rows._row_ahead, rows._tabulate = None, None, False, False
        rows._level, rows._shift, rows._e_prev, rows._run = level.copy(), shift.copy(), e_prev.copy(), run.copy()
        rows._delta = np.left_shift(1, rows._shift)
        rows._step(e.copy(), rows._multiplier(np.full(e.shape, magnitude)))
        return rows._level, rows._shift, rows._e_prev, rows._run

    def _step(self, e: NDArray[np.int64], mult: NDArray | None = None) -> NDArray[np.float64]:
        """Thesis Fig. 4.4 on every row and variable at once; ``e`` is a ±1 int64 array we own."""
        # e_n ← π(s): the decisions were made by the policy (and decoded by the front end).
        # Δ_n ← Δ_{n−1} K^(e_n × e_{n−1}), then clipped to [Δmin, Δmax] (constant mode: Δ_n ← Δ_{n−1}).
        # The exponent is e_n × e_{n−1}; with run_length > 2 it is +1 only after that many equal decisions.
        self._delta_rule(self, e * self._e_prev if self.run_length == 2 else self._run_exponent(e))
        self._e_prev = e  # e_{n−1} of the next step (Fig. 4.4 returns it; we keep it "static")
        # A_n ← A_{n−1} + e_n × Δ_n × (Amax − Amin)/(A_res − 1): in level units the last factor is 1 level.
        e = e * self._delta
        if mult is not None:  # several step magnitudes: e_n × magnitude × Δ_n
            e *= mult
        self._level += e
        _clip(self._level, *self._level_bounds)  # A_n clipped to [Amin, Amax] (levels [0, R − 1])
        self._A = self._level_A()  # A_n in physical units; Δ_n and e_n stay as state
        return self.A

    def _A_by_level(self) -> NDArray[np.float64]:
        """The integer path's table of A per variable and level (variable-major, flat), made by
        _level_to_A (the same floats) on first use: a single env never needs it."""
        if self._A_table is None:
            R = self.resolution
            levels = np.broadcast_to(np.arange(R, dtype=np.int64)[:, None], (R, self.n_vars))
            self._A_table = np.ascontiguousarray(self._level_to_A(levels).T).reshape(-1)
            self._A_offsets = np.arange(self.n_vars, dtype=np.int64) * R
        return self._A_table

    def _level_A(self) -> NDArray[np.float64]:
        """A of the current levels (a new array): looked up in the integer path's table, else computed."""
        if not self._tabulate:
            return self._level_to_A(self._level)
        table = self._A_by_level()
        if self.n_vars == 1:
            return table.take(self._level)
        return table.take(self._level + self._A_offsets)

    def _step_some(self, e: ArrayLike, keep: NDArray[np.bool_], validate: bool,
                   magnitude: ArrayLike | None) -> NDArray[np.float64]:
        """A step of the variables ``keep`` does not mark: the others' state is put back as it was."""
        names = ("_level", "_delta", "_e_prev", "_run") + (("_shift",) if self.integer_path else ())
        before = {name: getattr(self, name).copy() for name in names}
        self.step(np.where(keep, 1, e), validate=validate, magnitude=magnitude)  # inactive ones are put back
        for name, old in before.items():
            np.copyto(getattr(self, name), old, where=keep)
        self._A = self._level_A()
        return self.A

    def _run_exponent(self, e: NDArray[np.int64]) -> NDArray[np.int64]:
        """CVSD's exponent of K: +1 once ``run_length`` equal decisions are in a row, −1 before that,
        0 on the first decision after a reset (no e_{n−1}, as in Fig. 4.4)."""
        self._run = np.where(e == self._e_prev, self._run + 1, 1)
        return np.where(self._e_prev == 0, 0, np.where(self._run >= self.run_length, 1, -1))

    def _keep_delta(self, m: NDArray[np.int64]) -> None:
        """Constant mode (the thesis's non-adaptive scheme): Δ_n = Δ_{n−1} = ``initial_delta``."""

    def _shift_delta(self, m: NDArray[np.int64]) -> None:
        """Δ_n on the integer path (§4.3): Δ = 2^shift, and Δ·K^m moves shift by m·log2 K (K = 2: by m)."""
        self._shift += m if self._unit_moves else self._shift_moves[m + 1]
        _clip(self._shift, self._shift_min, self._shift_max)  # Δmin ≤ Δ_n ≤ Δmax as exponents
        np.left_shift(1, self._shift, out=self._delta)

    def _scale_delta(self, m: NDArray[np.int64]) -> None:
        """Δ_n on the float path: K^m looked up for m in {−1, 0, +1} (1/K_down, 1, K_up), then clipped."""
        self._delta *= self._k_pow[m + 1]
        _clip(self._delta, self.delta_min, self.delta_max)

    # ------------------------------------------------------------------ one row
    def step_row(self, e: list[int], active: list[bool] | None = None, magnitude: list[int] | None = None,
                 validate: bool = True, code: int | None = None) -> list[float]:
        """:meth:`step` of a one-row controller in Python numbers, for a single env: bit for bit the same
        A, Δ and e_prev, without numpy's per-call cost. ``e``: n_vars decisions ±1; ``active``: which
        variables decide (None: all); ``magnitude``: their multiplier indices (None: 0). Returns A (a list
        the caller must not change).

        ``validate=False`` skips the checks, for the front end's decoders (which made the lists).
        ``code``: an int in [0, 2**16) that names these decisions for the caller, always the same code for
        the same (e, active, magnitude) (the front end passes its action index). On the integer path the
        row then remembers each state's successor under each code, so a step seen before costs one lookup
        (the states are finite: levels, shift exponents and e_prev are integers in fixed ranges)."""
        row = self._row
        if row is None:
            row = self._load_row()
        memo = self._row_memo
        if code is not None and memo is not None and self.row_number is not None:
            sid = memo.get(self.row_number << 16 | code)
            if sid is not None:
                self.row_number = sid
                self._row = row = self._row_states[sid]
                self._row_ahead = True
                return row[5]
        n = self.n_vars
        if validate:
            if len(e) != n or any(v not in (-1, 1) for v in e):
                raise ValueError(f"e must be {n} decisions -1 (decrease) or +1 (increase), got {e!r}")
            if active is not None and len(active) != n:
                raise ValueError(f"active must be {n} booleans (one per action variable), got {active!r}")
            if magnitude is not None and (len(magnitude) != n or any(
                    type(m) is not int or not 0 <= m < len(self.magnitudes) for m in magnitude)):
                raise ValueError(f"magnitude must be {n} integers in [0, {len(self.magnitudes)}), got {magnitude!r}")
            e = [int(v) for v in e]
        # new lists: a remembered state is never changed (the float path, which remembers none, steps in place)
        level, delta, shift, e_prev, run, A, _ = row if memo is None else [
            None if x is None else list(x) for x in row]
        integer, adaptive, run_length, mults, lo, hi, centre = self._row_constants
        for j in range(n):
            if active is not None and not active[j]:
                continue  # an inactive variable keeps A, Δ, e_prev and its run
            ej, ep = e[j], e_prev[j]
            if run_length == 2:
                m = ej * ep
            else:  # CVSD, as _run_exponent
                run[j] = r = run[j] + 1 if ej == ep else 1
                m = 0 if ep == 0 else (1 if r >= run_length else -1)
            if adaptive:
                if integer:
                    s = min(max(shift[j] + self._row_moves[m + 1], self._shift_min), self._shift_max)
                    shift[j], delta[j] = s, 1 << s
                else:
                    delta[j] = min(max(delta[j] * self._row_k_pow[m + 1], self.delta_min), self.delta_max)
            e_prev[j] = ej
            move = ej * delta[j] * mults[0 if magnitude is None else magnitude[j]]  # as _step: (e·Δ)·mult
            level[j] = x = min(max(level[j] + move, lo), hi)
            if self.skew is None:
                if integer:
                    x = x - centre
                unit = self._row_unit[j]
                A[j] = (x + centre) * unit + self._row_low[j] if x <= 0 else self._row_high[j] - (centre - x) * unit
        if self.skew is not None:
            x = np.array([level], dtype=np.float64)
            A[:] = self._skewed(x - self._centre if integer else x)[0].tolist()
        self._row = row = self._new_row(level, delta, shift, e_prev, run, A)
        if memo is not None:
            previous, self.row_number = self.row_number, self._intern(row)
            if code is not None and previous is not None and self.row_number is not None:
                memo[previous << 16 | code] = self.row_number
        self._row_ahead = True
        return A

    def row_state(self) -> tuple[list[float], list[float], list[int]]:
        """A, Δ (as floats) and e_prev of a one-row controller, as lists (the caller must not change them);
        :attr:`row_number` then numbers the state."""
        row = self._row if self._row is not None else self._load_row()
        return row[5], row[6], row[3]

    def _new_row(self, level: list, delta: list, shift: list | None, e_prev: list, run: list, A: list) -> tuple:
        """The one row's state: level, Δ, shift, e_prev, run, A and Δ as floats (what the front end shows)."""
        return (level, delta, shift, e_prev, run, A, [float(d) for d in delta] if self.integer_path else delta)

    def _intern(self, row: tuple) -> int | None:
        """The number of the row's state among those remembered: a new number for a new state while fewer
        than ``ROW_STATES`` are remembered, None for a new one after that (the memory only grows, so the
        copies fresh() makes may share it)."""
        # CVSD's run counter matters only up to run_length (r >= run_length gives the same steps after)
        run = row[4] if self.run_length == 2 else [min(r, self.run_length) for r in row[4]]
        key = (*row[0], *row[2], *row[3], *run)
        sid = self._row_index.get(key)
        if sid is None and len(self._row_states) < ROW_STATES:
            sid = self._row_index[key] = len(self._row_states)
            self._row_states.append(row)
        return sid

    def _load_row(self) -> tuple:
        """The one row's state from the arrays, as Python numbers, and the constants step_row uses."""
        if self.n_rows != 1:
            raise ValueError(f"step_row needs a controller of one row, this one has {self.n_rows}; use step")
        self._sync_arrays()
        self._row = row = self._new_row(
            self._level[0].tolist(), self._delta[0].tolist(), self._shift[0].tolist() if self.integer_path else None,
            self._e_prev[0].tolist(), self._run[0].tolist(), self._A[0].tolist())
        self._row_ahead = False
        self._row_constants = (self.integer_path, self.mode != "constant", self.run_length,
                               self._multipliers.tolist(), *self._level_bounds, self._centre)
        self._row_unit, self._row_low, self._row_high = self._unit.tolist(), self.low.tolist(), self.high.tolist()
        if self.integer_path:
            self._row_moves = self._shift_moves.tolist()
            self.row_number = self._intern(row)
        else:
            self._row_k_pow = self._k_pow.tolist()
            self.row_number = None
        return row

    def _sync_arrays(self) -> None:
        """Bring the state arrays up to date (the array views read them): the one row's steps, and with a
        transition table the arrays of the entries."""
        self._sync_state()
        if self._entries is not None and self._stale:
            table = self._table
            level, shift, e_prev, run = table.parts(table.states_of(self._entries))
            self._level, self._shift, self._e_prev, self._run = level, shift, e_prev, run
            self._delta = np.left_shift(1, shift)
            # before the first batched step (reset) there is no table yet: A from the levels, as reset gives it
            self._A = self._level_to_A(level) if table.A is None else table.A.take(self._entries)
            self._stale = False

    def _sync_state(self) -> None:
        """Write the one row's state back to the batched state, as :meth:`_step` leaves the arrays (A and
        e_prev new arrays, level and Δ in place), so the array views behave the same on either path; with a
        transition table the row's entries follow from the arrays."""
        if not self._row_ahead:
            return
        level, delta, shift, e_prev, run, A, _ = self._row
        self._level[0] = level
        self._delta[0] = delta
        if self.integer_path:
            self._shift[0] = shift
        self._e_prev = np.array([e_prev], dtype=np.int64)
        if self.run_length != 2:
            self._run = np.array([run], dtype=np.int64)
        self._A = np.array([A], dtype=np.float64)
        if self._entries is not None:
            table = self._table
            self._entries = table.entries_of(table.state_of(self._level, self._shift, self._e_prev, self._run))
            self._stale = False
        self._row_ahead = False

    def _drop_row(self) -> None:
        """Bring the batched state up to date and forget the row: it is about to change."""
        self._sync_state()
        self._row = None
        self.row_number = None

    def __repr__(self) -> str:
        return (
            f"AdaptiveDelta(n_vars={self.n_vars}, resolution={self.resolution}, K={self.K}, "
            f"delta=[{self.delta_min}, {self.delta_max}], mode={self.mode!r}, "
            f"integer_path={self.integer_path})"
        )


def _check_range(low: ArrayLike, high: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Amin and Amax as 1-D float64 arrays, checked: same shape, finite, low < high."""
    low_arr = np.asarray(low, dtype=np.float64)
    high_arr = np.asarray(high, dtype=np.float64)
    if low_arr.shape != high_arr.shape or low_arr.ndim > 1:
        raise ValueError(
            f"low and high must be scalars or 1-D arrays of the same shape, got shapes "
            f"{low_arr.shape} and {high_arr.shape}"
        )
    if low_arr.size == 0:
        raise ValueError("low and high must describe at least one action variable, got empty arrays")
    with np.errstate(over="ignore", invalid="ignore"):
        span = high_arr - low_arr
    if not (np.all(np.isfinite(low_arr)) and np.all(np.isfinite(high_arr)) and np.all(np.isfinite(span))):
        raise ValueError(f"low, high and high − low must be finite, got low={low_arr}, high={high_arr}")
    if not np.all(low_arr < high_arr):
        raise ValueError(f"low must be < high for every variable, got low={low_arr}, high={high_arr}")
    return low_arr.reshape(-1), high_arr.reshape(-1)


def _clip(a: np.ndarray, lo: float, hi: float) -> None:
    """In-place clip by the ufunc behind ``np.clip``: one pass, without the wrapper's overhead (which
    costs more than the pass at a few thousand rows); min(max(a, lo), hi), as np.clip gives."""
    _clip_ufunc(a, lo, hi, out=a)


def _read_only(a: np.ndarray) -> np.ndarray:
    view = a.view()
    view.flags.writeable = False
    return view
