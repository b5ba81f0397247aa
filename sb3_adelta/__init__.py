"""sb3-adelta: continuous-action control from binary increase/decrease decisions.

Importing the package registers the env ids (``AdaptiveDeltaPendulum-v0``, ...) with gymnasium.
Nothing here imports torch: the envs, the controller and the wrappers start fast.
"""

from pathlib import Path as _Path

# envs/ and hyperparams/ sit beside this folder in a source checkout and install inside the
# package. When Python imports this folder straight from a checkout (cwd = repo root), let the
# subpackages resolve to their top-level folders, as an installed wheel would have them.
_root = _Path(__file__).resolve().parent.parent
if not (_Path(__file__).parent / "envs").is_dir() and (_root / "envs" / "__init__.py").is_file():
    __path__.append(str(_root))  # noqa: F821  (a package's __path__ is defined at import)

from .controller import AdaptiveDelta  # noqa: E402
from .registration import ENV_IDS, register_envs  # noqa: E402
from .symmetry import Mirror, mirror_of  # noqa: E402
from .wrappers import (  # noqa: E402
    AdaptiveDeltaVectorWrapper,
    AdaptiveDeltaWrapper,
    DiscreteActionSetVectorWrapper,
    DiscreteActionSetWrapper,
)

__version__ = "0.1.0"

# The learners build on SB3 (and so torch): imported on first use, so that importing the
# package, the envs and the controller stays fast and torch-free.
_LAZY = {"LSPI": "lspi", "FQI": "fqi", "LinearQPolicy": "policies", "LinearQ": "qfunctions", "TreeQ": "qfunctions",
         "DeltaPDPolicy": "pd_rule", "Transitions": "transitions", "MirroredReplayBuffer": "buffers"}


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
    "AdaptiveDeltaWrapper",
    "AdaptiveDeltaVectorWrapper",
    "DiscreteActionSetWrapper",
    "DiscreteActionSetVectorWrapper",
    "ENV_IDS",
    "register_envs",
    "__version__",
]
