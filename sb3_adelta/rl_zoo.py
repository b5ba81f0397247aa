"""rl-baselines3-zoo's side of a run, read without running anything it wrote, and its train with LSPI, FQI and DecQN.

A YAML entry names a class (``replay_buffer_class``, DQN's ``policy``) in a spelling both readers resolve:
rl_zoo3 evaluates a ``replay_buffer_class`` text in its own module and imports a dotted ``policy``;
sb3-adelta looks the text up among :func:`named_class_spellings` of the few classes an entry may name.

A run that rl_zoo3 trained holds YAML that ``yaml.dump`` wrote (``config.yml`` and ``args.yml``: each an
``OrderedDict`` under the tag ``!!python/object/apply:collections.OrderedDict``) and, with
``normalize``, the pickled ``VecNormalize`` statistics (``vecnormalize.pkl``). :func:`load_run_yaml`
constructs those two tags and the tuple tag and nothing else (no import, no call); :func:`load_vec_normalize`
unpickles with stand-ins for every class a VecNormalize pickle names, so no code of the file's choosing
runs, and keeps only the observation statistics, checked.

``python -m sb3_adelta.rl_zoo ARGS`` is ``python -m rl_zoo3.train ARGS`` with ``lspi``, ``fqi`` and ``decqn``
among its ``--algo`` choices and the shipped ``hyperparams/<algo>.yml`` as the default ``-conf``. rl_zoo3 is
imported only there: importing it patches gymnasium's ``TimeLimit`` for the whole process.
"""

from __future__ import annotations

import argparse
import io
import math
import os
import pickle
import sys
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from sb3_adelta.files import read_regular

__all__ = ["MAX_VECNORMALIZE_BYTES", "ObservationNormalizer", "load_run_yaml",
           "load_vec_normalize", "main", "named_class", "named_class_spellings", "named_classes", "rl_zoo_spelling"]

# ------------------------------------------------------------------ the YAML of a run

_ORDERED_DICT = "tag:yaml.org,2002:python/object/apply:collections.OrderedDict"
_TUPLE = "tag:yaml.org,2002:python/tuple"


class _RunLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` and the tags ``yaml.dump`` writes for rl_zoo3's records: an OrderedDict (a one-argument
    apply of a list of [key, value] pairs, built as a dict), a tuple, and a class by name (read as the name)."""


def _undefined(loader: _RunLoader, node: yaml.Node) -> Any:
    raise yaml.constructor.ConstructorError(
        None, None, f"the tag {node.tag} is not read (a run's YAML may hold plain YAML and the OrderedDict, tuple "
        "and class names that rl_zoo3 writes, nothing that imports or calls Python)", node.start_mark)


def _ordered_dict(loader: _RunLoader, node: yaml.Node) -> dict[str, Any]:
    problem = None
    if not (isinstance(node, yaml.SequenceNode) and len(node.value) == 1
            and isinstance(node.value[0], yaml.SequenceNode)):
        problem = "an OrderedDict must be written as rl_zoo3 writes it: one argument, a list of [key, value] pairs"
    out: dict[str, Any] = {}
    for pair in [] if problem else node.value[0].value:
        if not (isinstance(pair, yaml.SequenceNode) and len(pair.value) == 2):
            problem = "each item of an OrderedDict must be a [key, value] pair"
            break
        key = loader.construct_object(pair.value[0], deep=True)
        if not isinstance(key, str) or key in out:
            problem = f"an OrderedDict key must be a text without repeats, got {key!r}"
            break
        out[key] = loader.construct_object(pair.value[1], deep=True)
    if problem:
        raise yaml.constructor.ConstructorError(None, None, problem, node.start_mark)
    return out


def _tuple(loader: _RunLoader, node: yaml.Node) -> tuple[Any, ...]:
    if not isinstance(node, yaml.SequenceNode):
        raise yaml.constructor.ConstructorError(None, None, "a !!python/tuple must be a sequence", node.start_mark)
    return tuple(loader.construct_sequence(node, deep=True))


def _python_name(loader: _RunLoader, suffix: str, node: yaml.Node) -> str:
    # rl_zoo3 saves the policy_kwargs SB3 wrote into (A2C adds its optimizer class): kept as the dotted name,
    # never imported
    dotted = suffix.replace(".", "").replace("_", "")
    if not (isinstance(node, yaml.ScalarNode) and node.value == "" and dotted.isalnum()):
        raise yaml.constructor.ConstructorError(None, None, "a !!python/name must name a class and hold nothing else",
                                                node.start_mark)
    return suffix


_RunLoader.add_constructor(_ORDERED_DICT, _ordered_dict)
_RunLoader.add_multi_constructor("tag:yaml.org,2002:python/name:", _python_name)
_RunLoader.add_constructor(_TUPLE, _tuple)
_RunLoader.add_constructor(None, _undefined)  # every other tag


def load_run_yaml(text: str, where: str) -> Any:
    """``text`` (a run's ``config.yml`` or ``args.yml``, ours or rl_zoo3's) as plain values; any failure is one
    ValueError naming ``where`` and the line."""
    try:
        return yaml.load(text, Loader=_RunLoader)  # a SafeLoader with data-only tags
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        line = f", line {mark.line + 1}" if mark is not None else ""
        raise ValueError(f"{where}{line}: {' '.join(str(err.problem or err.context or err).split())}") from None
    except yaml.YAMLError as err:
        raise ValueError(f"{where} is not valid YAML: {' '.join(str(err).split())}") from None


# ------------------------------------------------------------------ the classes a YAML entry names

def named_classes(key: str) -> tuple[type, ...]:
    """The classes a YAML ``replay_buffer_class``, ``policy`` or ``env_wrapper`` may name, besides SB3's policy
    aliases."""
    if key == "env_wrapper":
        from gymnasium.wrappers import DiscretizeAction

        from sb3_adelta.frontends.wrappers import AdaptiveDeltaWrapper, DiscreteActionSetWrapper

        return AdaptiveDeltaWrapper, DiscreteActionSetWrapper, DiscretizeAction
    if key == "replay_buffer_class":
        from stable_baselines3.common.buffers import ReplayBuffer

        from sb3_adelta.learners.buffers import MirroredReplayBuffer

        return ReplayBuffer, MirroredReplayBuffer
    from sb3_adelta.learners.decqn import LinearDecQNPolicy
    from sb3_adelta.learners.dqn_linear import LinearDQNPolicy

    return LinearDQNPolicy, LinearDecQNPolicy


def rl_zoo_spelling(cls: type) -> str:
    """``importlib.import_module('<module>').<name>``: how rl_zoo3, which evaluates a ``replay_buffer_class``
    text in its own module, finds ``cls``."""
    return f"importlib.import_module('{cls.__module__}').{cls.__name__}"


def named_class_spellings(cls: type) -> tuple[str, ...]:
    """How a YAML entry may name ``cls``: its name; its dotted path (what rl_zoo3 imports for ``policy`` and
    ``env_wrapper``), also through each package above that exports it (``sb3_adelta.<name>``); and
    :func:`rl_zoo_spelling` of each."""
    # the module that defines it, and every package above it that exports it (gymnasium.wrappers.DiscretizeAction)
    parents = [cls.__module__.rsplit(".", k)[0] for k in range(1, cls.__module__.count(".") + 1)]
    modules = [cls.__module__, *(m for m in parents if getattr(sys.modules.get(m), cls.__name__, None) is cls)]
    return (cls.__name__, *(f"{module}.{cls.__name__}" for module in modules),
            *(f"importlib.import_module({q}{module}{q}).{cls.__name__}" for module in modules for q in "'\""))


def named_class(key: str, value: Any) -> type | None:
    """The class of :func:`named_classes` that ``value`` spells (None if none): looked up, never imported
    from the text nor evaluated."""
    if not isinstance(value, str):
        return None
    return next((cls for cls in named_classes(key) if value in named_class_spellings(cls)), None)


# ------------------------------------------------------------------ a saved VecNormalize

MAX_VECNORMALIZE_BYTES = 1 << 20  # a VecNormalize of a flat observation: a few KB


class _PickleRefused(ValueError):
    """The pickle asks for something a VecNormalize file does not hold."""


class _Stub:
    """What a class named in the pickle becomes: it keeps what the pickle gives it and runs nothing."""

    def __init__(self, *args: Any) -> None:
        self.args = args
        self.state: Any = None

    def __setstate__(self, state: Any) -> None:
        self.state = state


class _VecNormalizeStub(_Stub):
    pass


class _RunningMeanStdStub(_Stub):
    pass


_NDARRAY = object()  # numpy.ndarray as _reconstruct's argument; never called
_NUMERIC_DTYPES = frozenset({"b1", "i1", "i2", "i4", "i8", "u1", "u2", "u4", "u8", "f2", "f4", "f8"})


def _dtype(spec: Any, align: Any = False, copy: Any = False) -> np.dtype:
    if not (isinstance(spec, str) and spec in _NUMERIC_DTYPES and isinstance(align, bool) and isinstance(copy, bool)):
        raise _PickleRefused(f"numpy.dtype{(spec, align, copy)!r} is not a numeric dtype")
    return np.dtype(spec, copy=True)  # the pickle then sets its byte order: on this copy, not numpy's own


def _reconstruct(subtype: Any, shape: Any, typecode: Any) -> NDArray:
    # numpy pickles an array as an empty one of this exact shape, then sets its dtype, shape and bytes
    if subtype is not _NDARRAY or shape != (0,) or typecode != b"b":
        raise _PickleRefused(f"an array must be reconstructed as numpy writes it, got {(shape, typecode)!r}")
    return np.empty(0, np.int8)


def _scalar(dtype: Any, data: Any) -> Any:
    if not (isinstance(dtype, np.dtype) and dtype.str[1:] in _NUMERIC_DTYPES and isinstance(data, bytes)
            and len(data) == dtype.itemsize):
        raise _PickleRefused("a numpy scalar must be a numeric dtype and its bytes")
    return np.frombuffer(data, dtype)[0]


def _frombuffer(buffer: Any, dtype: Any, shape: Any, order: Any) -> NDArray:
    # numpy's protocol-5 pickle of an array: its bytes in the pickle, no copy of anything else
    if not (isinstance(buffer, (bytes, bytearray)) and isinstance(dtype, np.dtype) and dtype.str[1:] in _NUMERIC_DTYPES
            and isinstance(shape, tuple) and all(isinstance(n, int) and n >= 0 for n in shape) and order in ("C", "F")
            and math.prod(shape) * dtype.itemsize == len(buffer)):
        raise _PickleRefused("an array buffer must hold exactly its numeric dtype and shape")
    return np.frombuffer(bytes(buffer), dtype).reshape(shape, order=order).copy()


_NUMPY_CORE = ("numpy._core.multiarray", "numpy.core.multiarray")  # numpy 2 and numpy 1 spellings
# Every global a VecNormalize pickle of an sb3-adelta id names, and what it becomes here.
_GLOBALS: dict[tuple[str, str], Any] = {
    ("stable_baselines3.common.vec_env.vec_normalize", "VecNormalize"): _VecNormalizeStub,
    ("stable_baselines3.common.running_mean_std", "RunningMeanStd"): _RunningMeanStdStub,
    ("numpy", "dtype"): _dtype,
    ("numpy", "ndarray"): _NDARRAY,
    **{(core, "_reconstruct"): _reconstruct for core in _NUMPY_CORE},
    **{(core, "scalar"): _scalar for core in _NUMPY_CORE},
    **{(numeric, "_frombuffer"): _frombuffer for numeric in ("numpy._core.numeric", "numpy.core.numeric")},
    # the spaces and the random generator the wrapper holds: not needed (the run's env has them)
    **dict.fromkeys([("gymnasium.spaces.box", "Box"), ("gymnasium.spaces.discrete", "Discrete"),
                     ("gymnasium.spaces.multi_binary", "MultiBinary"),
                     ("gymnasium.spaces.multi_discrete", "MultiDiscrete"),
                     ("numpy.random._pickle", "__generator_ctor"), ("numpy.random._pickle", "__bit_generator_ctor"),
                     ("numpy.random._pcg64", "PCG64"), ("numpy.random.bit_generator", "SeedSequence"),
                     ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence")], _Stub),
}


class _VecNormalizeUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        try:
            return _GLOBALS[(module, name)]
        except KeyError:
            raise _PickleRefused(f"it names {module}.{name}, which a VecNormalize file does not hold (it may "
                                 "name VecNormalize, RunningMeanStd, numpy arrays and gymnasium spaces only)") from None


@dataclass(frozen=True)
class ObservationNormalizer:
    """VecNormalize's observation normalization: clip((obs − mean) / sqrt(var + epsilon), ±clip_obs), float32."""

    mean: NDArray[np.float64]
    var: NDArray[np.float64]
    epsilon: float
    clip_obs: float

    def __call__(self, obs: NDArray) -> NDArray[np.float32]:
        return np.clip((obs - self.mean) / np.sqrt(self.var + self.epsilon), -self.clip_obs,
                       self.clip_obs).astype(np.float32)


def load_vec_normalize(path: str | os.PathLike, observation_shape: tuple[int, ...]) -> ObservationNormalizer | None:
    """The observation statistics of a saved ``VecNormalize`` (``vecnormalize.pkl``), checked against
    ``observation_shape``; None when it does not normalize observations. A file that names any other class,
    or holds statistics that are not finite arrays of that shape, is one ValueError naming it."""
    data = read_regular(path, MAX_VECNORMALIZE_BYTES, "VecNormalize file")
    try:
        root = _VecNormalizeUnpickler(io.BytesIO(data)).load()
    except _PickleRefused as err:
        raise ValueError(f"{path} is not loaded: {err}") from None
    except (pickle.UnpicklingError, EOFError, ValueError, TypeError, AttributeError, IndexError, KeyError,
            OverflowError, MemoryError) as err:
        raise ValueError(f"{path} is not a VecNormalize file that SB3 wrote ({type(err).__name__}: {err})") from None
    state = root.state if isinstance(root, _VecNormalizeStub) else None
    if not isinstance(state, dict):
        raise ValueError(f"{path} does not hold a VecNormalize (it holds {type(root).__name__})")
    norm_obs = state.get("norm_obs")
    if not isinstance(norm_obs, bool):
        raise ValueError(f"{path}: norm_obs must be True or False, got {norm_obs!r}")
    if not norm_obs:
        return None
    rms = state.get("obs_rms")
    stats = rms.state if isinstance(rms, _RunningMeanStdStub) else None
    if not isinstance(stats, dict):
        raise ValueError(f"{path}: obs_rms must be one RunningMeanStd (the ids observe a flat Box), got "
                         f"{type(rms).__name__}")
    arrays = {}
    for field in ("mean", "var"):
        value = stats.get(field)
        if not (isinstance(value, np.ndarray) and value.dtype.kind == "f" and value.shape == tuple(observation_shape)
                and np.isfinite(value).all() and (field == "mean" or (value >= 0).all())):
            shown = f"{value.dtype} array of shape {value.shape}" if isinstance(value, np.ndarray) else repr(value)
            raise ValueError(f"{path}: obs_rms.{field} must be a finite float array of the observation's shape "
                             f"{tuple(observation_shape)}{' and >= 0' if field == 'var' else ''}, got {shown}")
        arrays[field] = value.astype(np.float64)
    numbers = {}
    for field in ("epsilon", "clip_obs"):
        value = state.get(field)
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) or not 0 < value < math.inf:
            raise ValueError(f"{path}: {field} must be a finite number > 0, got {value!r}")
        numbers[field] = float(value)
    return ObservationNormalizer(arrays["mean"], arrays["var"], numbers["epsilon"], numbers["clip_obs"])


# ------------------------------------------------------------------ python -m sb3_adelta.rl_zoo

# the --algo values with a shipped hyperparams/<algo>.yml
SHIPPED = ("lspi", "fqi", "dqn", "sac", "ppo", "a2c", "decqn")


def zoo_algorithm(cls: type) -> type:
    """``cls`` (LSPI or FQI) taking the ``device`` keyword rl_zoo3 builds every algorithm with. It keeps the
    class's name, so the model file it saves loads with ``cls`` itself."""

    def __init__(self: Any, *args: Any, device: Any = "auto", **kwargs: Any) -> None:
        if device not in ("auto", "cpu"):  # LSPI and FQI fit with numpy
            raise ValueError(f"{cls.__name__} fits on the CPU: device must be 'auto' or 'cpu', got {device!r}")
        cls.__init__(self, *args, **kwargs)

    return type(cls.__name__, (cls,), {"__init__": __init__, "__module__": __name__, "__qualname__": cls.__name__,
                                       "__doc__": cls.__doc__})


def main(argv: list[str] | None = None) -> None:
    """Run rl_zoo3's train on ``argv`` (default: the command line), with lspi, fqi and decqn among its algorithms and
    the shipped ``hyperparams/<algo>.yml`` unless ``-conf`` names a file."""
    import rl_zoo3.train
    from rl_zoo3.utils import ALGOS

    from sb3_adelta.learners.decqn import DecQN
    from sb3_adelta.learners.fqi import FQI
    from sb3_adelta.learners.lspi import LSPI

    ALGOS.update({"lspi": zoo_algorithm(LSPI), "fqi": zoo_algorithm(FQI), "decqn": DecQN})
    args = list(sys.argv[1:] if argv is None else argv)
    known = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    known.add_argument("--algo", default=None)
    known.add_argument("-conf", "--conf-file", default=None)
    seen, _ = known.parse_known_args(args)
    if seen.conf_file is None and seen.algo in SHIPPED:
        args += ["-conf", str(resources.files("sb3_adelta.hyperparams").joinpath(f"{seen.algo}.yml"))]
    previous = sys.argv
    sys.argv = [f"{Path(sys.executable).name} -m sb3_adelta.rl_zoo", *args]  # rl_zoo3's train parses sys.argv
    try:
        rl_zoo3.train.train()
    finally:
        sys.argv = previous


if __name__ == "__main__":
    main()
