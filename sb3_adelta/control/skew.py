"""Skewed action grids: a monotone map of the normalised level onto the action range (thesis §6.2).

The controller's levels stay uniform (so the integer path of §4.3 holds them exactly); a *skew* only
changes which physical action a level means. With x = (level − (R − 1)/2) / ((R − 1)/2) ∈ [−1, 1],
A = mid + f(x) · half, where mid and half are the centre and half-width of [Amin, Amax] and f maps
[−1, 1] onto itself, increasing, with f(±1) = ±1. A map with f(x) < x for x > 0 puts finer steps near
the centre of the range, where a balancing controller spends its time.

- ``("mu-law", μ)``: μ-law expansion, f(x) = sign(x) ((1 + μ)^|x| − 1) / μ (μ > 0; the codec's
  decoder, so the levels are μ-law codes of A).
- ``("power", p)``: f(x) = sign(x) |x|^p (p > 0; p > 1 is finer near the centre).
- a callable f on numpy arrays, checked numerically on 4097 points: finite, strictly increasing, and
  f(−1) = −1, f(1) = 1 exactly. Only an odd f (f(−x) = −f(x) to the bit) has a mirror image.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sb3_adelta.envs.checks import is_real

SKEWS = ("mu-law", "power")
_CHECK_POINTS = 4097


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


def make_skew(skew: Any) -> Skew | None:
    """The checked skew of a ``skew=`` argument: None, ``"mu-law"``/``"power"`` with their defaults,
    ``(name, parameter)``, or a callable (module docstring)."""
    if skew is None or isinstance(skew, Skew):
        return skew
    if callable(skew):
        return _checked_callable(skew)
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


def _checked_callable(f: Callable[[NDArray], Any]) -> Skew:
    x = np.linspace(-1.0, 1.0, _CHECK_POINTS)
    try:
        y = np.asarray(f(x), dtype=np.float64)
    except Exception as err:  # a user's function: say which argument failed, keep the cause
        raise ValueError(f"skew: calling the skew function on an array of [-1, 1] failed: {err}") from err
    if y.shape != x.shape or not np.all(np.isfinite(y)):
        raise ValueError(f"skew: the function must map an array of shape {x.shape} to finite values of the "
                         f"same shape, got shape {y.shape}")
    if not np.all(np.diff(y) > 0):
        raise ValueError("skew: the function must be strictly increasing on [-1, 1]")
    if y[0] != -1.0 or y[-1] != 1.0:
        raise ValueError(f"skew: the function must map -1 to -1 and 1 to 1 exactly, got {y[0]!r} and {y[-1]!r}")

    def forward(a: NDArray) -> NDArray[np.float64]:
        return np.asarray(f(a), dtype=np.float64)

    odd = bool(np.array_equal(np.asarray(f(-x), dtype=np.float64), -y))
    return Skew(forward, None, f, odd=odd)
