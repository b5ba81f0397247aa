"""Argument checks shared by the envs: a clear ValueError naming the parameter, never a coercion."""

from __future__ import annotations

from typing import Any

import numpy as np


def is_real(x: Any) -> bool:
    """A real number (bool excluded)."""
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)


def require_int(name: str, value: Any, minimum: int = 1) -> int:
    """``value`` as an int, if it is an integer >= ``minimum``; else a ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)
