"""sb3-adelta: continuous-action control from binary increase/decrease decisions.

Importing the package registers the env ids (``AdaptiveDeltaPendulum-v0``, ...) with gymnasium.
Nothing here imports torch: the envs, the controller and the wrappers start fast.
"""

from .controller import AdaptiveDelta
from .registration import ENV_IDS, register_envs
from .wrappers import (
    AdaptiveDeltaVectorWrapper,
    AdaptiveDeltaWrapper,
    DiscreteActionSetVectorWrapper,
    DiscreteActionSetWrapper,
)

__version__ = "0.1.0"

register_envs()

__all__ = [
    "AdaptiveDelta",
    "AdaptiveDeltaWrapper",
    "AdaptiveDeltaVectorWrapper",
    "DiscreteActionSetWrapper",
    "DiscreteActionSetVectorWrapper",
    "ENV_IDS",
    "register_envs",
    "__version__",
]
