"""Skewed action grids: a monotone map of the normalised level onto the action range (thesis §6.2).

The controller's levels stay uniform (so the integer path of §4.3 holds them exactly); a *skew* only
changes which physical action a level means. With x = (level − (R − 1)/2) / ((R − 1)/2) ∈ [−1, 1],
A = mid + f(x) · half, where mid and half are the centre and half-width of [Amin, Amax] and f maps
[−1, 1] onto itself, increasing, with f(±1) = ±1. A map with f(x) < x for x > 0 puts finer steps near
the centre of the range, where a balancing controller spends its time.

- ``("mu-law", μ)``: μ-law expansion, f(x) = sign(x) ((1 + μ)^|x| − 1) / μ (μ > 0; the codec's
  decoder, so the levels are μ-law codes of A).
- ``("power", p)``: f(x) = sign(x) |x|^p (p > 0; p > 1 is finer near the centre).
- a callable f on numpy arrays. Only an odd f (f(−x) = −f(x) to the bit) has a mirror image.

Every skew is checked at exactly the levels the controller uses, x_k = (k − c)/c with c = (R − 1)/2,
k = 0 … R − 1: f must be finite there, strictly increasing with distinct values (a map whose levels
collapse, like ``("power", 1e300)``, would make "increase" leave A where it is), and f(∓1) = ∓1 exactly.
Up to ``MAX_CHECKED_LEVELS`` levels all of them are checked. Beyond, a callable is refused (its values
cannot all be checked); a named map is checked on the ``2**16`` levels at each end and around the centre,
which is where its adjacent values come closest relative to their size (μ-law and power are convex or
concave on [0, 1], so the relative gap between neighbours is monotone in between). On the float path
with a non-integer Δ, A also takes values between levels; there f is trusted to be increasing as well.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sb3_adelta.envs.checks import is_int, is_real

SKEWS = ("mu-law", "power")
MAX_CHECKED_LEVELS = 2**20  # beyond this R, only a named skew is accepted (checked on windows of levels)
_WINDOW = 2**16


class Skew:
    """A checked skew map f: [−1, 1] → [−1, 1] with its inverse; ``odd`` tells whether f(−x) = −f(x)."""

    def __init__(self, forward: Callable[[NDArray], NDArray], inverse: Callable[[NDArray], NDArray] | None,
                 spec: Any, odd: bool) -> None:
        self._forward, self._inverse, self.spec, self.odd = forward, inverse, spec, odd

    def __call__(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return self._forward(x)

    def inverse(self, y: NDArray[np.float64]) -> NDArray[np.float64]:
        """x with f(x) = y (analytic for the named maps, bisection to the last bit for a callable)."""
        y = np.asarray(y, dtype=np.float64)
        if self._inverse is not None:
            return self._inverse(y)
        lo, hi = np.full(y.shape, -1.0), np.full(y.shape, 1.0)
        for _ in range(64):
            mid = (lo + hi) / 2
            below = self._forward(mid) < y
            lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
        return hi

    def __repr__(self) -> str:
        return f"Skew({self.spec!r})"


def _odd(f: Callable[[NDArray], NDArray]) -> Callable[[NDArray], NDArray]:
    """f on |x| with x's sign: exactly odd, so a mirrored level gives exactly the negated action."""
    return lambda x: np.copysign(f(np.abs(x)), x)


def make_skew(skew: Any, resolution: int) -> Skew | None:
    """The skew of a ``skew=`` argument, checked at the ``resolution`` levels of the grid: None,
    ``"mu-law"``/``"power"`` with their defaults, ``(name, parameter)``, or a callable (module docstring)."""
    if skew is None:
        return None
    if not is_int(resolution) or resolution < 2:
        raise ValueError(f"skew: resolution must be an integer >= 2, got {resolution!r}")
    made = skew if isinstance(skew, Skew) else _make(skew, resolution)
    _check_levels(made, resolution)
    return made


def _make(skew: Any, resolution: int) -> Skew:
    if callable(skew):
        if resolution > MAX_CHECKED_LEVELS:
            raise ValueError(f"skew: a skew function is checked at every level of the grid, so it needs "
                             f"resolution <= 2**20, got {resolution}; use a named skew for a finer grid")
        return _checked_callable(skew, resolution)
    name, param = (skew, None) if isinstance(skew, str) else _pair(skew)
    if name not in SKEWS:
        raise ValueError(f"skew must be None, a callable or one of {SKEWS} (with its parameter), got {skew!r}")
    default = {"mu-law": 255.0, "power": 2.0}[name]
    param = default if param is None else param
    if not (is_real(param) and np.isfinite(param) and param > 0):
        raise ValueError(f"skew {name!r} needs a finite parameter > 0, got {param!r}")
    p = float(param)
    if name == "mu-law":
        # written with D = expm1(log1p(μ)) (μ to rounding), so that f(1) and its inverse at 1 are
        # D / D and log1p(D) / log1p(D): exactly 1, the grid's ends
        log1p_mu = np.log1p(p)
        d = np.expm1(log1p_mu)
        log1p_d = np.log1p(d)
        return Skew(_odd(lambda a: np.expm1(a * log1p_d) / d), _odd(lambda b: np.log1p(b * d) / log1p_d),
                    [name, p], odd=True)
    return Skew(_odd(lambda a: a**p), _odd(lambda b: b ** (1.0 / p)), [name, p], odd=True)


def _pair(skew: Any) -> tuple[Any, Any]:
    if isinstance(skew, Sequence) and not isinstance(skew, (str, bytes)) and len(skew) == 2:
        return skew[0], skew[1]
    raise ValueError(f"skew must be None, a callable, a name in {SKEWS} or (name, parameter), got {skew!r}")


def levels(resolution: int) -> NDArray[np.float64]:
    """The normalised levels x_k = (k − c)/c, c = (R − 1)/2, as the controller computes them."""
    centre = (resolution - 1) / 2
    return (np.arange(resolution, dtype=np.float64) - centre) / centre


def _checked_levels(resolution: int) -> NDArray[np.float64]:
    """The levels a skew is checked on: all of them, or windows at the ends and the centre."""
    if resolution <= MAX_CHECKED_LEVELS:
        return levels(resolution)
    centre = (resolution - 1) / 2
    half = resolution // 2
    k = np.concatenate([np.arange(_WINDOW), np.arange(half - _WINDOW, half + _WINDOW),
                        np.arange(resolution - _WINDOW, resolution)]).astype(np.float64)
    return (k - centre) / centre


def _check_levels(skew: Skew, resolution: int) -> None:
    """f finite, strictly increasing and exactly ±1 at the ends on the grid's levels (module docstring)."""
    x = _checked_levels(resolution)
    try:
        with np.errstate(all="ignore"):  # overflow is reported below as a non-finite value
            y = np.asarray(skew(x), dtype=np.float64)
    except Exception as err:  # a user's function: say which argument failed, keep the cause
        raise ValueError(f"skew: calling the skew function on an array of levels in [-1, 1] failed: {err}") from err
    if y.shape != x.shape or not np.all(np.isfinite(y)):
        raise ValueError(f"skew: the function must map an array of shape {x.shape} to finite values of the "
                         f"same shape, got shape {y.shape}")
    flat = np.flatnonzero(np.diff(y) <= 0)
    if flat.size:
        distinct = np.unique(y).size
        raise ValueError(f"skew {_describe(skew)}: the map must be strictly increasing with distinct values at "
                         f"the {resolution} levels of the grid, but level x = {float(x[flat[0] + 1])!r} maps to "
                         f"{float(y[flat[0] + 1])!r}, not above the level before it ({distinct} distinct values "
                         f"among the {x.size} levels checked)")
    if y[0] != -1.0 or y[-1] != 1.0:
        raise ValueError(f"skew: the function must map -1 to -1 and 1 to 1 exactly, got {float(y[0])!r} and "
                         f"{float(y[-1])!r}")


def _describe(skew: Skew) -> str:
    return repr(skew.spec) if isinstance(skew.spec, list) else "function"


def _checked_callable(f: Callable[[NDArray], Any], resolution: int) -> Skew:
    def forward(a: NDArray) -> NDArray[np.float64]:
        return np.asarray(f(a), dtype=np.float64)

    x = levels(resolution)  # symmetric to the bit: x[R − 1 − k] = −x[k]
    try:
        with np.errstate(all="ignore"):
            y = forward(x)
        odd = bool(y.shape == x.shape and np.array_equal(y[::-1], -y))
    except Exception as err:  # a user's function: say which argument failed, keep the cause
        raise ValueError(f"skew: calling the skew function on an array of levels in [-1, 1] failed: {err}") from err
    return Skew(forward, None, f, odd=odd)
