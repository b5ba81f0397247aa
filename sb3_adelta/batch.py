"""Deprecated: the old home of the linear solvers; every name still works for one release, with a
DeprecationWarning that says where it lives now.

The prepared features are in :mod:`sb3_adelta.features`, LSTDQ and the policy-iteration loop in
:mod:`sb3_adelta.lspi`, linear FQI in :mod:`sb3_adelta.fqi` and ``IterationLog`` in
:mod:`sb3_adelta.qfunctions`.
"""

from __future__ import annotations

import importlib
import warnings
from typing import Any

_MOVED = {
    "Prepared": "features", "prepare": "features", "greedy": "features",
    "LSTDQ": "lspi", "lspi": "lspi",
    "fqi_linear": "fqi",
    "IterationLog": "qfunctions",
}

__all__ = sorted(_MOVED)


def __getattr__(name: str) -> Any:
    if name not in _MOVED:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    home = f"sb3_adelta.{_MOVED[name]}"
    warnings.warn(f"sb3_adelta.batch.{name} is deprecated; use {home}.{name}", DeprecationWarning, stacklevel=2)
    return getattr(importlib.import_module(home), name)
