"""Action front ends, batched over rows: the action interface between a policy's discrete decisions
and the plant's Box action.

:class:`AdaptiveDeltaFrontEnd` turns binary increase/decrease decisions per action variable into the
continuous action by :class:`~sb3_adelta.control.controller.AdaptiveDelta` (thesis Ch. 4);
:class:`ActionTableFrontEnd` takes a ``Discrete(k)`` index into a table of k fixed actions. The same
object serves the single wrapper, the vector wrapper (one row per sub-env) and the batched rollout of
:mod:`sb3_adelta.evaluation.rollout` (``front_end.fresh(n)``).
"""

from __future__ import annotations

import copy
import functools
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike, NDArray

from sb3_adelta.control.config import AdaptiveDeltaConfig
from sb3_adelta.control.controller import AdaptiveDelta
from sb3_adelta.frontends.symmetry import AffineMap, Mirror, base_mirror, concatenate, observation_map

__all__ = [
    "AdaptiveDeltaFrontEnd",
    "ActionTableFrontEnd",
    "decode_decisions",
    "decode_magnitudes",
    "decode_one_at_a_time",
]

def decode_decisions(actions: NDArray, n_vars: int, action_space: str) -> NDArray[np.int64]:
    """Map a batch of actions to decisions e ∈ {−1, +1}, shape ``(batch, n_vars)``.

    ``"discrete"``: index of ``Discrete(2**n)``, bits most-significant first, bit 1 = increase
    (n = 2: 0 = (−1, −1), 1 = (−1, +1), 2 = (+1, −1), 3 = (+1, +1)). ``"multibinary"``: 1 = increase.
    """
    if action_space == "multibinary":
        return _SIGNS.take(_bits(actions, n_vars))  # a fresh array: the controller keeps it as e_prev
    a = _indices(actions, 1 << n_vars, action_space)
    if n_vars <= DECISION_TABLE_VARIABLES:  # row j of the table is the decisions of index j
        return _decision_table(n_vars).take(a, axis=0)
    # as (n_vars, batch), so the shifts broadcast along the batch (numpy's inner loop), then
    # rows × variables in C order like the controller's own arrays (mixed orders iterate slowly)
    bits = np.ascontiguousarray(((a.reshape(1, -1) >> np.arange(n_vars - 1, -1, -1)[:, None]) & 1).T)
    e = bits * 2
    e -= 1
    return e


_SIGNS = np.array([-1, 1], dtype=np.int64)  # bit → decision
DECISION_TABLE_VARIABLES = 8  # up to 2**8 joint decisions are decoded by one lookup in a table


@functools.cache
def _decision_table(n_vars: int) -> NDArray[np.int64]:
    """The decisions of every joint index of ``Discrete(2**n_vars)``, shape (2**n_vars, n_vars) (read-only)."""
    bits = (np.arange(1 << n_vars)[:, None] >> np.arange(n_vars - 1, -1, -1)) & 1
    table = _SIGNS.take(bits)
    table.flags.writeable = False
    return table


def _indices(actions: Any, limit: int, what: str) -> NDArray[np.int64]:
    """A batch of action indices as int64, each checked to lie in [0, limit)."""
    a = actions
    if type(a) is not np.ndarray or a.dtype != np.int64 or a.ndim != 1:  # a policy's batch usually is
        a = np.asarray(a)
        if a.dtype.kind not in "iub":
            raise ValueError(f"action must hold integers, got {a!r} of dtype {a.dtype}")
        a = a.astype(np.int64, copy=False).reshape(-1)
    if a.size and (
        # below a power of two, the OR of the indices is in range iff each is (a negative one sets the
        # sign bit): one integer reduction numpy vectorises, where uint64's max is a scalar loop
        not 0 <= np.bitwise_or.reduce(a) < limit if limit & (limit - 1) == 0
        else a.view(np.uint64).max() >= limit  # a negative index viewed as unsigned is huge
    ):
        raise ValueError(f"action must be an integer in [0, {limit}) per {what} action, got {a}")
    return a


def _bits(actions: Any, n_vars: int) -> NDArray[np.int64]:
    """A batch of ``MultiBinary(n_vars)`` actions as int64 rows of 0/1. Floats count when they are exactly
    0 or 1: SB3's Bernoulli policies (PPO, A2C) sample MultiBinary actions as float32, and gymnasium's
    ``MultiBinary.contains`` accepts them."""
    a = np.asarray(actions)
    if a.dtype.kind not in "iubf":
        raise ValueError(f"action must hold 0s and 1s, got {a!r} of dtype {a.dtype}")
    if a.size % n_vars or not np.all((a == 0) | (a == 1)):
        raise ValueError(f"action must be {n_vars} bits (0 or 1) per multibinary action, got {a}")
    return a.reshape(-1, n_vars).astype(np.int64)


def decode_one_at_a_time(actions: NDArray, n_vars: int, n_magnitudes: int = 1
                         ) -> tuple[NDArray[np.int64], NDArray[np.bool_], NDArray[np.int64] | None]:
    """Map a batch of ``Discrete(2Mn)`` actions to decisions, the variable that makes them and its
    magnitude index: action 2M·j + 2m + 1 increases variable j by magnitude m, 2M·j + 2m decreases
    it. Returns e, the active mask and the magnitude indices, each (batch, n_vars) (None for M = 1)."""
    base = 2 * n_magnitudes
    variable, digit = np.divmod(_indices(actions, base * n_vars, "one-at-a-time"), base)
    active = variable[:, None] == np.arange(n_vars)
    magnitude, up = np.divmod(digit, 2)
    e = np.where(active, 2 * up[:, None] - 1, 1)
    return e, active, None if n_magnitudes == 1 else np.broadcast_to(magnitude[:, None], e.shape).copy()


def decode_magnitudes(actions: NDArray, n_vars: int, n_magnitudes: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Map a batch of ``Discrete((2M)^n)`` joint actions to decisions and magnitude indices: one digit
    of base 2M per variable, most significant first, digit 2m + 1 = increase by magnitude m."""
    base = 2 * n_magnitudes
    a = _indices(actions, base**n_vars, "discrete")
    digits = (a[:, None] // base ** np.arange(n_vars - 1, -1, -1)) % base
    magnitude, up = np.divmod(digits, 2)
    return 2 * up - 1, magnitude


_STATE = {"action": "A", "delta": "delta", "e_prev": "e_prev"}  # observed name -> controller attribute
MAX_JOINT_VARIABLES = 16  # Discrete(2**16) joint decisions; beyond, MultiBinary(n)
ROW_TABLE_SIZE = 4096  # a Discrete action space up to this size is decoded once, into a table, for step_row
CODE_TABLE_SIZE = 1 << 20  # a Discrete space's codes (actions × variables) are looked up up to this many


# the types of an integer action the one-row path looks up (a float or a bool goes through the checks)
_ROW_INTEGERS = frozenset({int, np.int8, np.int16, np.int32, np.int64, np.uint8, np.uint16, np.uint32, np.uint64})


def _row_of(decoded: tuple, action: Any) -> tuple[list[int], list[bool] | None, list[int] | None]:
    """Row 0 of decoded decisions, active mask and magnitudes as lists; one action must have been given."""
    if len(decoded[0]) != 1:
        raise ValueError(f"expected 1 action, got {np.shape(action)}")
    return tuple(None if x is None else x[0].tolist() for x in decoded)  # type: ignore[return-value]




class AdaptiveDeltaFrontEnd:
    """The adaptive-delta front end on a batch of rows: decisions → controller → Box actions.

    It checks the base env's spaces, builds the decision space (``Discrete(2**n)`` or
    ``MultiBinary(n)``) and the observation space (base observation + the observed controller
    state), decodes a batch of decisions, steps the controller and appends its state to a batch of
    observations. The wrappers and the batched rollout use it as it is.

    :param action_space: the base env's (single) ``Box`` action space.
    :param observation_space: the base env's (single) flat ``Box`` observation space.
    :param config: the controller's and this front end's settings
        (:class:`~sb3_adelta.control.config.AdaptiveDeltaConfig`: what to observe, the decision space,
        joint or one-at-a-time decisions, ...).
    :param mirror_observation: the base env's observation mirror map, if it declares none.
    """

    def __init__(
        self,
        action_space: gym.Space,
        observation_space: gym.Space,
        config: AdaptiveDeltaConfig,
        mirror_observation: Any = None,
    ) -> None:
        if not isinstance(action_space, spaces.Box):
            raise TypeError(
                f"AdaptiveDeltaWrapper needs an env with a Box action space, got {action_space}; "
                "it controls continuous actions"
            )
        if not isinstance(observation_space, spaces.Box) or len(observation_space.shape) != 1:
            raise TypeError(
                f"AdaptiveDeltaWrapper appends A to a flat Box observation, got {observation_space}; "
                "wrap the env in gymnasium.wrappers.FlattenObservation first"
            )
        if action_space.dtype.kind != "f":
            raise TypeError(f"AdaptiveDeltaWrapper needs a float Box action space, got dtype {action_space.dtype}: "
                            "the grid's levels between low and high are not integers")
        self.base_shape = action_space.shape
        self._flat_base = len(self.base_shape) == 1  # a batch of A is a batch of base actions as it is
        self.base_dtype = action_space.dtype
        self.config = config
        self.controller = AdaptiveDelta(action_space.low.reshape(-1), action_space.high.reshape(-1), config)
        n = self.n_vars = self.controller.n_vars
        M = self.n_magnitudes = len(self.controller.magnitudes)
        decision_space, decisions = config.action_space, config.decisions
        if decision_space == "discrete" and decisions == "joint" and (2 * M) ** n > 1 << MAX_JOINT_VARIABLES:
            instead = ("decisions='one-at-a-time' or fewer magnitudes" if M > 1
                       else "action_space='multibinary'")
            raise ValueError(f"action_space='discrete' enumerates all (2M)**n joint decisions; the base env has "
                             f"n = {n} action variables and M = {M} magnitudes (at most 2**{MAX_JOINT_VARIABLES} "
                             f"joint decisions allowed): use {instead}")
        self.observe = config.observe  # in the order A, Δ, e_prev
        self.decision_space, self.decisions = decision_space, decisions
        self.action_space: gym.Space = (
            spaces.Discrete(2 * M * n) if decisions == "one-at-a-time"
            else spaces.Discrete((2 * M) ** n) if decision_space == "discrete" else spaces.MultiBinary(n)
        )
        c = self.controller
        bounds = {
            "action": (c.low, c.high),
            "delta": (np.full(n, c.delta_min), np.full(n, c.delta_max)),
            "e_prev": (np.full(n, -1.0), np.full(n, 1.0)),
        }
        # A, Δ and e_prev are real numbers: an integer (or float16) observation is widened to hold them
        dtype = np.result_type(observation_space.dtype, np.float32)
        low = np.concatenate([observation_space.low] + [bounds[o][0] for o in self.observe]).astype(dtype)
        high = np.concatenate([observation_space.high] + [bounds[o][1] for o in self.observe]).astype(dtype)
        self.observation_space = spaces.Box(low, high, dtype=dtype)
        self.base_mirror_observation = observation_map(mirror_observation, observation_space)
        # what step_row and observation_row need, fixed for the front end's life
        k = int(self.action_space.n) if decision_space == "discrete" else 0
        # per action its decisions, active mask and magnitudes as lists, and the action as the controller's code
        self._row_table: dict[int, tuple] = {}
        if 0 < k <= ROW_TABLE_SIZE:
            columns = [[None] * k if x is None else x.tolist() for x in self._decode(np.arange(k))]
            self._row_table = dict(enumerate(zip(*columns, range(k), strict=True)))
        self._row_obs_shape = observation_space.shape
        self._row_obs_size = observation_space.shape[0]
        self._row_outputs: dict[int, tuple] = {}  # per state the controller numbers, see _row_output
        self._row_outputs_of: AdaptiveDelta | None = None
        self._code_table: NDArray[np.int64] | bool | None = None  # see _codes (None: not made yet)
        self._outputs_of: tuple | None = None  # the controller's table and _entry_outputs of it

    def mirror(self, base_env: Any) -> Mirror:
        """The mirror of the wrapped env, derived from the base env's.

        A reflects to Amin + Amax − A (level k to R − 1 − k), so each decision flips; Δ is unchanged
        and e_prev flips with its decision. Action variables the base mirror permutes are permuted.
        """
        skew = self.controller.skew
        if skew is not None and not skew.odd:
            raise ValueError(f"the skew {skew.spec!r} is not odd (f(-x) != -f(x)), so the grid has no mirror image")
        base = base_mirror(base_env, self.base_mirror_observation)
        act, n = base.action_map, self.n_vars
        if act is None or act.size != n:
            raise ValueError(f"the base env's mirror must map its Box action of {n} variable(s), got {base}")
        maps = [base.observation]
        blocks = {"action": act, "delta": AffineMap(np.ones(n), act.index), "e_prev": AffineMap(act.sign, act.index)}
        maps += [blocks[name] for name in self.observe]
        observation = concatenate(maps)
        base, flips = 2 * self.n_magnitudes, (act.sign < 0).astype(np.int64)
        if self.decisions == "one-at-a-time":  # action base·j + digit: the image variable, direction flipped
            j, digit = np.divmod(np.arange(base * n), base)
            i = np.argsort(act.index)[j]  # the variable whose image is variable j
            mirror = Mirror(observation, action_permutation=base * i + (digit ^ flips[i]))
        elif self.decision_space == "multibinary":  # bit 1 = increase: a reflected variable's bit flips
            mirror = Mirror(observation, AffineMap(act.sign, act.index, np.where(act.sign < 0, 1.0, 0.0)))
        elif self.n_magnitudes > 1:  # per variable a digit 2m + up: the direction bit flips, m stays
            e, m = decode_magnitudes(np.arange(base**n), n, self.n_magnitudes)
            digits = 2 * m + (e > 0)
            image = digits[:, act.index] ^ flips
            mirror = Mirror(observation, action_permutation=image @ base ** np.arange(n - 1, -1, -1))
        else:
            e = decode_decisions(np.arange(1 << n), n, "discrete")  # (2^n, n), row j = decisions of index j
            bits = (act.sign * e[:, act.index] > 0).astype(np.int64)
            mirror = Mirror(observation, action_permutation=bits @ (1 << np.arange(n - 1, -1, -1)))
        return mirror.check(self.observation_space, self.action_space)

    def step(self, actions: Any) -> NDArray:
        """Decode a batch of actions, step the controller; the base env's actions (batch, *shape)."""
        c = self.controller
        outputs = self._entry_outputs()
        if outputs is not None:  # by the controller's transition table: the actions' codes, one lookup
            codes = self._codes(actions)
            if len(codes) != c.n_rows:
                raise ValueError(f"expected {c.n_rows} action(s), got {np.shape(actions)}")
            base_actions = outputs[0].take(c.step_codes(codes))  # (batch, n_vars)
            return base_actions if self._flat_base else base_actions.reshape((-1, *self.base_shape))
        e, active, magnitude = self._decode(actions)
        if len(e) != c.n_rows:
            raise ValueError(f"expected {c.n_rows} action(s), got {np.shape(actions)}")
        # the decoders made e for this step: ±1 int64, one row per action, handed over as e_prev
        c.step(e, validate=False, active=active, magnitude=magnitude, copy=False)
        return self.base_action()

    def _codes(self, actions: Any) -> NDArray[np.int64]:
        """A batch of actions as the controller's decision codes, shape (batch, n_vars): a ``Discrete``
        index is looked up in the codes of every index (made once by the decoders), else decoded."""
        if self._code_table is None:
            self._code_table = self._make_code_table()
        table = self._code_table
        if table is False:
            return self.controller.decision_codes(*self._decode(actions))
        a = _indices(actions, self.n_actions, "one-at-a-time" if self.decisions == "one-at-a-time" else "discrete")
        return a[:, None] if table is True else table.take(a, axis=0)

    def _make_code_table(self) -> NDArray[np.int64] | bool:
        """The codes of each ``Discrete`` index, rows by index; True when code = index (one variable),
        False without a table (``MultiBinary``, or too many indices)."""
        if self.decision_space != "discrete" or self.n_actions * self.n_vars > CODE_TABLE_SIZE:
            return False
        table = self.controller.decision_codes(*self._decode(np.arange(self.n_actions)))
        if table.shape[1] == 1 and np.array_equal(table[:, 0], np.arange(self.n_actions)):
            return True
        table.flags.writeable = False
        return table

    def _entry_outputs(self, build: bool = True) -> tuple[NDArray, list[NDArray], NDArray[np.float64]] | None:
        """Per entry of the controller's transition table: the base action (its dtype), each observed
        quantity (the observation's dtype) and Δ (float64); None when the controller has no table (or,
        with ``build=False``, has not built it: a single env never needs it). Made once per table, by the
        casts :meth:`base_action`, :meth:`observation` and :meth:`info` make."""
        table = self.controller.state_table(build)
        if table is None:
            return None
        made = self._outputs_of
        if made is not None and made[0] is table:
            return made[1]
        per_entry = {"action": table.A, "delta": table.delta, "e_prev": table.e_prev}
        dtype = self.observation_space.dtype
        outputs = (table.A.astype(self.base_dtype), [per_entry[name].astype(dtype) for name in self.observe],
                   table.delta)
        self._outputs_of = (table, outputs)
        return outputs

    def _decode(self, actions: Any) -> tuple[NDArray[np.int64], NDArray[np.bool_] | None, NDArray[np.int64] | None]:
        """A batch of actions as decisions e, the active mask and the magnitude indices (None: all, 0)."""
        if self.decisions == "one-at-a-time":
            return decode_one_at_a_time(actions, self.n_vars, self.n_magnitudes)
        if self.n_magnitudes > 1:
            e, magnitude = decode_magnitudes(actions, self.n_vars, self.n_magnitudes)
            return e, None, magnitude
        return decode_decisions(actions, self.n_vars, self.decision_space), None, None

    def step_row(self, action: Any) -> NDArray:
        """:meth:`step` for one row (a single env) in Python numbers: the base env's action, shape ``shape``.

        An integer action of a ``Discrete`` space of at most ``ROW_TABLE_SIZE`` actions is looked up in a
        table the batched decoders made, and a ``MultiBinary`` array of 0s and 1s is read as Python numbers;
        anything else goes through the batched decoders (and their checks). Bit for bit what :meth:`step`
        gives, at a fraction of its cost."""
        entry = self._row_table.get(action) if type(action) in _ROW_INTEGERS else None
        if entry is None:
            entry = self._row_bits(action) if self.decision_space == "multibinary" else None
            if entry is None:  # arrays, large spaces, bad input: the batched decoders check and decode
                entry = (*_row_of(self._decode(action), action), None)
        e, active, magnitude, code = entry
        self.controller.step_row(e, active, magnitude, False, code)
        return self._row_output()[0].copy()

    def _row_output(self) -> tuple[NDArray, NDArray, NDArray[np.float64]]:
        """The one row's base action, observation template (the base observation's place left 0, then the
        observed controller state) and Δ, as read-only arrays: made once per controller state the
        controller remembers (copying an array costs a fraction of making one from Python numbers)."""
        controller = self.controller
        if controller is self._row_outputs_of:  # a remembered state: one lookup (row_number is None otherwise)
            out = self._row_outputs.get(controller.row_number)
            if out is not None:
                return out
        A, delta, e_prev = controller.row_state()  # loads the row (and its number) if it is not loaded
        number = controller.row_number
        if number is not None:
            if controller is not self._row_outputs_of:  # another controller numbers its states anew
                self._row_outputs, self._row_outputs_of = {}, controller
            out = self._row_outputs.get(number)
            if out is not None:
                return out
        state = {"action": A, "delta": delta, "e_prev": e_prev}
        tail = [v for name in self.observe for v in state[name]]
        out = (np.array(A, dtype=self.base_dtype).reshape(self.base_shape),
               # float16/32/64 values are exact as Python floats, so one cast gives what observation() gives
               np.array([0.0] * self._row_obs_size + tail, dtype=self.observation_space.dtype),
               np.array(delta, dtype=np.float64))
        for array in out:
            array.flags.writeable = False
        if number is not None:
            self._row_outputs[number] = out
        return out

    def _row_bits(self, action: Any) -> tuple | None:
        """A ``MultiBinary`` action of one row as (e, None, None, code), or None when it is not n bits."""
        if type(action) is not np.ndarray or action.shape != (self.n_vars,) or action.dtype.kind not in "iubf":
            return None
        bits = action.tolist()
        code = 0
        for b in bits:
            if b != 0 and b != 1:
                return None
            code = code << 1 | (b == 1)
        return [1 if b else -1 for b in bits], None, None, code if self.n_vars <= 16 else None

    def observation_row(self, obs: NDArray) -> NDArray:
        """:meth:`observation` of one row: a base observation (d,) followed by the observed controller state."""
        return self.observe_row(obs)[0]

    def observe_row(self, obs: NDArray) -> tuple[NDArray, NDArray[np.float64]]:
        """:meth:`observation_row` and Δ per variable (a new float64 array, as :meth:`info` gives), in one go:
        a single env's step needs both."""
        _, template, delta = self._row_output()
        if type(obs) is not np.ndarray or obs.shape != self._row_obs_shape or obs.dtype.char not in "efd":
            return self.observation(np.asarray(obs).reshape(1, -1))[0], delta.copy()
        observation = template.copy()
        observation[: self._row_obs_size] = obs  # float16/32/64 to the observation's dtype: observation()'s cast
        return observation, delta.copy()

    def base_action(self) -> NDArray:
        """The controller's A as a batch of base-env actions."""
        return self.controller.A.reshape((-1, *self.base_shape)).astype(self.base_dtype)

    @property
    def n_actions(self) -> int:
        """Number of joint decisions (``Discrete``) or of decision bits (``MultiBinary``)."""
        return int(self.action_space.n)

    @property
    def n_rows(self) -> int:
        """Number of rows (sub-envs, or rollout episodes) the controller steps."""
        return self.controller.n_rows

    @property
    def initial(self) -> NDArray[np.float64]:
        """The current A of every row as float64 ``(n_rows, n_vars)``: the action before the first step."""
        return self.base_action().reshape(self.n_rows, -1).astype(np.float64)

    def fresh(self, n_rows: int) -> AdaptiveDeltaFrontEnd:
        """This front end with a controller of ``n_rows`` rows just reset; this one is unchanged."""
        new = copy.copy(self)  # spaces and settings are shared: neither is written after __init__
        new.controller = self.controller.fresh(n_rows)
        return new

    def reset_rows(self, rows: ArrayLike, validate: bool = True) -> None:
        """Restart the controller of ``rows`` (a mask or indices): their envs were reset.
        ``validate=False``: the caller made the indices (see :meth:`AdaptiveDelta.reset_rows`)."""
        self.controller.reset_rows(rows, validate)

    def keep_rows(self, rows: NDArray) -> None:
        """Keep only ``rows`` (indices): the batched rollout drops the rows whose episode ended."""
        self.controller.keep_rows(rows)

    def observation(self, obs: NDArray) -> NDArray:
        """Base observations (batch, d) followed by the observed controller state."""
        c, d, k = self.controller, obs.shape[1], self.n_vars
        out = np.empty((obs.shape[0], d + k * len(self.observe)), dtype=self.observation_space.dtype)
        for j in range(d):  # per feature column: numpy copies a narrow 2-D block row by row, slowly
            out[:, j] = obs[:, j]
        outputs = self._entry_outputs(build=False)
        if outputs is not None:  # each observed quantity by one lookup of the entries
            entries = c.entries
            for i, observed in enumerate(outputs[1]):
                out[:, d + i * k : d + (i + 1) * k] = observed.take(entries)
            return out
        for i, name in enumerate(self.observe):  # only the observed state is read: Δ's getter copies
            out[:, d + i * k : d + (i + 1) * k] = getattr(c, _STATE[name])
        return out

    def info(self, base_action: NDArray) -> dict[str, NDArray]:
        """``action``: what the base env was given; ``delta``: Δ per variable, in levels."""
        outputs = self._entry_outputs(build=False)
        delta = self.controller.delta if outputs is None else outputs[2].take(self.controller.entries)
        return {"action": base_action, "delta": delta}


class ActionTableFrontEnd:
    """The k-action front end on a batch of rows: ``Discrete(k)`` indices → rows of a table of actions.

    :param action_space: the base env's (single) ``Box`` action space.
    :param actions: array of shape ``(k, *action_space.shape)``, every row inside the box.
    :param n_rows: how many indices each :meth:`step` takes (sub-envs, or rollout episodes).
    """

    initial = None  # no action before the first step: a table has no state

    def __init__(self, action_space: gym.Space, actions: ArrayLike, n_rows: int = 1) -> None:
        self.table = _action_table(action_space, actions)
        self.action_space = spaces.Discrete(len(self.table))
        self.n_rows = n_rows

    @property
    def n_actions(self) -> int:
        """k, the number of actions in the table."""
        return len(self.table)

    def fresh(self, n_rows: int) -> ActionTableFrontEnd:
        """This table for ``n_rows`` rows (the table is shared: it is never written)."""
        new = copy.copy(self)
        new.n_rows = n_rows
        return new

    def step(self, actions: Any) -> NDArray:
        """The table's rows for a batch of ``n_rows`` indices, shape ``(n_rows, *shape)`` (a new array)."""
        return self.table[_table_index(actions, len(self.table), self.n_rows)]

    def observation(self, obs: NDArray) -> NDArray:
        """The base observations, unchanged: a table has no state to show."""
        return obs

    def keep_rows(self, rows: NDArray) -> None:
        """Keep only ``rows`` (indices): the batched rollout drops the rows whose episode ended."""
        self.n_rows = len(rows)


def _action_table(space: gym.Space, actions: ArrayLike) -> NDArray:
    if not isinstance(space, spaces.Box):
        raise TypeError(f"DiscreteActionSetWrapper needs an env with a Box action space, got {space}")
    table = np.asarray(actions, dtype=space.dtype)
    if table.ndim == 1 and space.shape == (1,):
        table = table[:, None]
    if table.ndim < 1 or table.shape[1:] != space.shape or len(table) < 2:
        raise ValueError(f"actions must have shape (k >= 2, *{space.shape}), got {np.shape(actions)}")
    if not np.all((table >= space.low) & (table <= space.high)):
        raise ValueError(f"every action must lie in the env's action space {space}, got {table.tolist()}")
    return table


def _table_index(action: Any, k: int, n: int) -> NDArray[np.int64]:
    a = np.asarray(action).reshape(-1)
    if a.shape != (n,) or not np.issubdtype(a.dtype, np.integer) or np.any((a < 0) | (a >= k)):
        raise ValueError(f"action must be {n} integer(s) in [0, {k}), got {action!r}")
    return a
