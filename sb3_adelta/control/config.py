"""Every setting of the adaptive-delta controller and its front end, in one frozen dataclass.

:class:`AdaptiveDeltaConfig` is validated once, when it is made; the controller
(:class:`~sb3_adelta.control.controller.AdaptiveDelta`), the front end, the single and vector
wrappers and the registered ids all take one, and each keeps accepting the settings as keyword
arguments (``gym.make("AdaptiveDeltaPendulum-v0", K=1.5)``), which become a config. A registered id's
record holds its own config (its Δ0); the defaults here are Fig. 4.4's.

Only numpy is imported here: the controller must start fast and run without torch.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from sb3_adelta.control.skew import Skew, make_skew
from sb3_adelta.envs.checks import is_int, is_real, require_choice, require_int

__all__ = ["AdaptiveDeltaConfig", "MAX_MOVE", "MAX_RESOLUTION", "MIN_MOVE", "OBSERVABLE", "DECISIONS",
           "ACTION_SPACES", "MODES"]

# R up to 2^32: level indices stay exact in float64 (< 2^53) and the integer path's shifts in int64
MAX_RESOLUTION = 2**32
# The largest move of A in levels, magnitude × Δ: a level (< 2^32) plus a move stays exact in float64
# (< 2^53) and far from int64's overflow, in Python and in the exported C alike.
MAX_MOVE = 2**52
# The smallest move, magnitude × Δmin: the float path counts levels from the grid's centre, up to 2^31
# away, where float64's spacing is 2^-21; a smaller move would round away and leave A stuck.
MIN_MOVE = 2.0**-20
OBSERVABLE = ("action", "delta", "e_prev")  # what the policy may see of the controller, in this order
DECISIONS = ("joint", "one-at-a-time")
ACTION_SPACES = ("discrete", "multibinary")
MODES = ("adaptive", "constant")


@dataclass(frozen=True)
class AdaptiveDeltaConfig:
    """The settings of the adaptive-delta controller (thesis Fig. 4.4) and of its front end.

    :param resolution: number of levels R of each action variable (>= 2), e.g. 256 = 2^8.
    :param K: Δ growth and decay factor (> 1). K = 2 enables the integer path of §4.3.
    :param K_up: Δ·K_up when the decision repeats (None: K); > 1.
    :param K_down: Δ / K_down when it flips (None: K); > 1. Powers of two keep the integer path exact.
    :param run_length: Δ grows only after this many equal decisions in a row and decays otherwise, as
        continuously variable slope delta modulation (CVSD) does; 2 is Fig. 4.4.
    :param delta_min: Δmin in levels (> 0).
    :param delta_max: Δmax in levels (None: R, as in the thesis).
    :param initial_delta: Δ after reset, in levels (None: Δmin); the fixed Δ when ``mode="constant"``.
    :param initial_action: A after reset, physical units, one number or one per variable (None: grid
        level R // 2); checked against the action bounds when the controller is built.
    :param mode: ``"adaptive"`` (Fig. 4.4) or ``"constant"`` (Δ never changes: the thesis's non-adaptive
        scheme).
    :param magnitudes: the step multipliers a decision picks from, e.g. ``(1, 4, 16)`` (thesis §6.2):
        A moves by e · multiplier · Δ and Δ adapts on the sign alone; ``(1,)`` is Fig. 4.4.
    :param skew: a skewed grid (:mod:`sb3_adelta.control.skew`): ``("mu-law", μ)``, ``("power", p)`` or a
        function f, so that level x (normalised to [−1, 1]) means A = mid + f(x) · half; None: uniform.
    :param observe: what the policy sees of the controller, appended to the plant's observation in the
        order A, Δ, e_prev: any of ``"action"``, ``"delta"``, ``"e_prev"``.
    :param action_space: ``"discrete"`` (``Discrete((2M)^n)`` joint decisions, or ``Discrete(2Mn)``) or
        ``"multibinary"`` (``MultiBinary(n)``, 1 = increase).
    :param decisions: ``"joint"`` (every variable decides every step) or ``"one-at-a-time"`` (one
        variable per step, thesis §4.4).
    """

    resolution: int = 256
    K: float = 2.0
    K_up: float | None = None
    K_down: float | None = None
    run_length: int = 2
    delta_min: float = 1.0
    delta_max: float | None = None
    initial_delta: float | None = None
    initial_action: float | tuple[float, ...] | None = None
    mode: Literal["adaptive", "constant"] = "adaptive"
    magnitudes: tuple[float, ...] = (1,)
    skew: Any = None
    observe: tuple[str, ...] = ("action",)
    action_space: Literal["discrete", "multibinary"] = "discrete"
    decisions: Literal["joint", "one-at-a-time"] = "joint"

    def __post_init__(self) -> None:
        set_ = object.__setattr__  # a frozen dataclass normalises its own fields once, here
        set_(self, "resolution", _check_resolution(self.resolution))
        set_(self, "K", _check_factor("K", self.K))
        for name in ("K_up", "K_down"):
            value = getattr(self, name)
            set_(self, name, None if value is None else _check_factor(name, value))
        set_(self, "run_length", require_int("run_length", self.run_length, minimum=2))
        require_choice("mode", self.mode, MODES)
        set_(self, "magnitudes", _check_magnitudes(self.magnitudes))
        # checked now, at the grid's levels; the spec is what is kept (JSON-able for the built-in ones)
        skew = make_skew(self.skew, self.resolution)
        set_(self, "skew", None if skew is None else skew.spec)
        set_(self, "initial_action", _check_initial_action(self.initial_action))
        set_(self, "observe", _check_observe(self.observe))
        require_choice("action_space", self.action_space, ACTION_SPACES)
        require_choice("decisions", self.decisions, DECISIONS)
        if self.decisions == "one-at-a-time" and self.action_space != "discrete":
            raise ValueError("decisions='one-at-a-time' is Discrete(2n): it needs action_space='discrete'")
        if len(self.magnitudes) > 1 and self.action_space != "discrete":
            raise ValueError("several magnitudes make 2M choices per variable: they need action_space='discrete'")
        delta_min, delta_max, initial_delta = _check_deltas(self.delta_min, self.delta_max, self.initial_delta,
                                                            self.resolution)
        set_(self, "delta_min", delta_min)
        set_(self, "delta_max", None if self.delta_max is None else delta_max)
        set_(self, "initial_delta", None if self.initial_delta is None else initial_delta)
        _check_moves(self.magnitudes, delta_min, delta_max)

    # ------------------------------------------------------------------ making one
    @classmethod
    def make(cls, config: AdaptiveDeltaConfig | Mapping[str, Any] | None = None,
             **settings: Any) -> AdaptiveDeltaConfig:
        """A config from a config (or a mapping of settings) and keyword settings that override it."""
        if config is None:
            config = cls()
        elif isinstance(config, Mapping):
            settings = {**config, **settings}
            config = cls()
        elif not isinstance(config, cls):
            raise TypeError(f"config must be an AdaptiveDeltaConfig, a mapping of its settings or None, "
                            f"got {type(config).__name__}")
        return config.replace(**settings) if settings else config

    def replace(self, **settings: Any) -> AdaptiveDeltaConfig:
        """This config with some settings changed (validated again); an unknown name is an error."""
        unknown = sorted(set(settings) - set(SETTINGS))
        if unknown:
            raise TypeError(f"unknown adaptive-delta setting(s) {unknown}; valid: {', '.join(SETTINGS)}")
        return dataclasses.replace(self, **settings)

    # ------------------------------------------------------------------ resolved values
    @property
    def factors(self) -> tuple[float, float]:
        """(K_up, K_down), each K where not given."""
        return (self.K if self.K_up is None else self.K_up, self.K if self.K_down is None else self.K_down)

    @property
    def deltas(self) -> tuple[float, float, float]:
        """(Δmin, Δmax, Δ0) in levels, with the defaults filled in (Δmax = R, Δ0 = Δmin)."""
        delta_max = float(self.resolution) if self.delta_max is None else self.delta_max
        return self.delta_min, delta_max, self.delta_min if self.initial_delta is None else self.initial_delta

    def make_skew(self) -> Skew | None:
        """The skew map of the grid (None: uniform)."""
        return make_skew(self.skew, self.resolution)

    def kwargs(self) -> dict[str, Any]:
        """Every setting as plain data (lists, not tuples): the keyword arguments that make this config
        again, as an env spec records them and JSON gives them back."""
        out = {}
        for name in SETTINGS:
            value = getattr(self, name)
            out[name] = list(value) if isinstance(value, tuple) else value
        return out


SETTINGS = tuple(f.name for f in dataclasses.fields(AdaptiveDeltaConfig))


def _check_resolution(resolution: Any) -> int:
    """R, an integer in [2, MAX_RESOLUTION]."""
    if not is_int(resolution) or not 2 <= resolution <= MAX_RESOLUTION:
        why = " (beyond 2**32 levels neither the integer nor the float path stays exact)" if isinstance(
            resolution, (int, np.integer)) and resolution > MAX_RESOLUTION else ""
        raise ValueError(f"resolution must be an integer in [2, 2**32], got {resolution!r}{why}")
    return int(resolution)


def _check_factor(name: str, value: Any) -> float:
    """A growth or decay factor of Δ: a finite number > 1."""
    if not is_real(value) or not math.isfinite(value) or value <= 1:
        raise ValueError(f"{name} must be a finite number > 1, got {value!r}")
    return float(value)


def _check_magnitudes(magnitudes: Any) -> tuple[float, ...]:
    """The step multipliers: a non-empty sequence of distinct finite numbers > 0."""
    try:
        m = np.asarray(magnitudes, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as err:
        raise ValueError(f"magnitudes must be a sequence of numbers > 0, got {magnitudes!r}") from err
    if isinstance(magnitudes, (str, bytes)) or np.ndim(magnitudes) != 1 or m.size == 0 or not np.all(
            np.isfinite(m)) or np.any(m <= 0) or len(set(m.tolist())) != m.size:
        raise ValueError(f"magnitudes must be a non-empty sequence of distinct finite numbers > 0, got {magnitudes!r}")
    return tuple(int(v) if v.is_integer() else v for v in m.tolist())


def _check_moves(magnitudes: tuple[float, ...], delta_min: float, delta_max: float) -> None:
    """Every move magnitude × Δ in levels lies in [MIN_MOVE, MAX_MOVE]."""
    largest, smallest = max(magnitudes) * delta_max, min(magnitudes) * delta_min
    if largest > MAX_MOVE:
        raise ValueError(f"max(magnitudes) * delta_max must be <= 2**52 levels (so that level arithmetic stays "
                         f"exact and cannot overflow int64), got {max(magnitudes)!r} * {delta_max!r} = {largest!r}")
    if smallest < MIN_MOVE:
        raise ValueError(f"min(magnitudes) * delta_min must be >= 2**-20 levels (a smaller move rounds away and "
                         f"leaves A stuck), got {min(magnitudes)!r} * {delta_min!r} = {smallest!r}")


def _check_initial_action(initial_action: Any) -> float | tuple[float, ...] | None:
    """None, a finite number, or a sequence of finite numbers (one per action variable)."""
    if initial_action is None:
        return None
    try:
        a = np.asarray(initial_action, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(f"initial_action must be a number or one number per action variable, "
                         f"got {initial_action!r}") from err
    if isinstance(initial_action, (str, bytes)) or a.ndim > 1 or a.size == 0 or not np.all(np.isfinite(a)):
        raise ValueError(f"initial_action must be a finite number or one per action variable, got {initial_action!r}")
    return float(a) if a.ndim == 0 else tuple(a.tolist())


def _check_observe(observe: Any) -> tuple[str, ...]:
    """Distinct names from :data:`OBSERVABLE`, in its order."""
    if isinstance(observe, str) or not isinstance(observe, (list, tuple)) or not all(
            isinstance(o, str) and o in OBSERVABLE for o in observe) or len(set(observe)) != len(observe):
        raise ValueError(f"observe must be a sequence of distinct names from {OBSERVABLE}, got {observe!r}")
    return tuple(o for o in OBSERVABLE if o in observe)


def _check_deltas(delta_min: Any, delta_max: Any, initial_delta: Any, resolution: int) -> tuple[float, float, float]:
    """Δmin, Δmax (default R) and the initial Δ (default Δmin), checked: 0 < Δmin <= Δ0 <= Δmax."""
    delta_max = float(resolution) if delta_max is None else delta_max
    for name, value in (("delta_min", delta_min), ("delta_max", delta_max)):
        if not is_real(value) or not math.isfinite(value) or value <= 0:
            raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    if delta_min > delta_max:
        raise ValueError(f"delta_min must be <= delta_max, got {delta_min} > {delta_max}")
    initial_delta = float(delta_min) if initial_delta is None else initial_delta
    if not is_real(initial_delta) or not delta_min <= initial_delta <= delta_max:
        raise ValueError(f"initial_delta must lie in [delta_min, delta_max] = [{delta_min}, {delta_max}], "
                         f"got {initial_delta!r}")
    return float(delta_min), float(delta_max), float(initial_delta)
