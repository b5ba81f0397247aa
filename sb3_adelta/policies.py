"""The old home of the hand-written PD rule, now :class:`sb3_adelta.pd_rule.DeltaPDPolicy`: its old
name here, ``sb3_adelta.policies.DeltaPDPolicy``, still works for one release with a DeprecationWarning."""

from __future__ import annotations

import warnings
from typing import Any


def __getattr__(name: str) -> Any:
    if name == "DeltaPDPolicy":  # moved to pd_rule.py: the PD rule is not a learner's policy
        warnings.warn("sb3_adelta.policies.DeltaPDPolicy is deprecated; use sb3_adelta.pd_rule.DeltaPDPolicy",
                      DeprecationWarning, stacklevel=2)
        from .pd_rule import DeltaPDPolicy

        return DeltaPDPolicy
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
