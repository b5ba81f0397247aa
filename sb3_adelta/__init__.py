"""sb3-adelta: continuous-action control from binary increase/decrease decisions.

Importing the package registers the env ids (``AdaptiveDeltaPendulum-v0``, ...) with gymnasium.
Nothing here imports torch: the envs, the controller and the wrappers start fast.
"""

from sb3_adelta.control.config import AdaptiveDeltaConfig
from sb3_adelta.control.controller import AdaptiveDelta
from sb3_adelta.frontends.symmetry import Mirror, mirror_of
from sb3_adelta.frontends.wrappers import (
    AdaptiveDeltaVectorWrapper,
    AdaptiveDeltaWrapper,
    DiscreteActionSetVectorWrapper,
    DiscreteActionSetWrapper,
)
from sb3_adelta.registration import ENV_IDS, register_envs

__version__ = "0.1.0"

# The learners build on SB3 (and so torch): imported on first use, so that importing the
# package, the envs and the controller stays fast and torch-free.
_LAZY = {"LSPI": "learners.lspi", "FQI": "learners.fqi", "LinearQPolicy": "learners.policies",
         "LinearQ": "linear.qfunctions", "TreeQ": "linear.qfunctions", "DeltaPDPolicy": "learners.pd_rule",
         "Transitions": "linear.transitions", "MirroredReplayBuffer": "learners.buffers"}


def __getattr__(name: str) -> object:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


register_envs()

__all__ = [
    "LSPI",
    "FQI",
    "LinearQPolicy",
    "LinearQ",
    "TreeQ",
    "DeltaPDPolicy",
    "Transitions",
    "MirroredReplayBuffer",
    "Mirror",
    "mirror_of",
    "AdaptiveDelta",
    "AdaptiveDeltaConfig",
    "AdaptiveDeltaWrapper",
    "AdaptiveDeltaVectorWrapper",
    "DiscreteActionSetWrapper",
    "DiscreteActionSetVectorWrapper",
    "ENV_IDS",
    "register_envs",
    "__version__",
]
