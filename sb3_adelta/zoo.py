"""Train and evaluate from rl-zoo-style YAML, saving runs the way rl-baselines3-zoo does.

A run of ``--algo A --env ID`` lives in ``LOGDIR/A/ID_<n>/``: the model ``ID.zip``, and in
``ID/`` the resolved ``config.yml``, the CLI ``args.yml`` and the ``command`` that made it.
Hyperparameter files are read with ``yaml.safe_load``, a run's YAML with a safe loader that also reads
the OrderedDict rl_zoo3 writes (:mod:`sb3_adelta.rl_zoo`, as its ``vecnormalize.pkl``); nothing is
evaluated as code, and a class an entry names is looked up among the spellings of
:func:`sb3_adelta.rl_zoo.named_class_spellings`. Every file of a run is written atomically
(:func:`sb3_adelta.files.write_atomic`: a symlink at its name is replaced, never followed), the JSON
ones strictly (:func:`sb3_adelta.files.write_json`).
"""

from __future__ import annotations

import ast
import copy
import functools
import inspect
import io
import math
import os
import pickle
import shlex
import sys
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any

import gymnasium as gym
import yaml

from sb3_adelta.envs.checks import is_int
from sb3_adelta.evaluation.episodes import NormalizedPredictor
from sb3_adelta.files import make_folder, read_regular, refuse_symlink, write_atomic, write_json
from sb3_adelta.registration import (  # noqa: F401  (ENV_IDS: read as zoo.ENV_IDS)
    ENV_IDS,
    check_env_id,
    extra_of,
    find_env_spec,
)
from sb3_adelta.rl_zoo import (
    load_run_yaml,
    load_vec_normalize,
    named_class,
    named_classes,
    rl_zoo_spelling,
)

ALGOS = ("lspi", "fqi", "dqn", "sac", "ppo", "a2c", "decqn")
# SB3 algorithms (SB3's own classes, and DecQN, a DQN): torch networks, policy aliases
SB3_ALGOS = ("dqn", "sac", "ppo", "a2c", "decqn")


def algo_class(algo: str) -> type:
    """The algorithm class for a CLI name (imports SB3/torch only now)."""
    if algo == "lspi":
        from sb3_adelta.learners.lspi import LSPI

        return LSPI
    if algo == "fqi":
        from sb3_adelta.learners.fqi import FQI

        return FQI
    if algo == "decqn":
        from sb3_adelta.learners.decqn import DecQN

        return DecQN
    if algo in SB3_ALGOS:
        import stable_baselines3

        return getattr(stable_baselines3, algo.upper())
    raise ValueError(f"unknown algorithm {algo!r}; valid: {', '.join(ALGOS)}")


def load_table(algo: str, conf: str | os.PathLike | None = None) -> dict[str, Any]:
    """The YAML table of ``algo``: ``conf`` if given, else the shipped ``hyperparams/<algo>.yml``."""
    try:
        if conf is not None and not Path(conf).exists() and Path(conf).parent.name == "hyperparams":
            # rl-zoo's spelling `-conf hyperparams/<name>.yml` finds our shipped files from anywhere
            text = resources.files("sb3_adelta.hyperparams").joinpath(Path(conf).name).read_text()
            where = f"hyperparams/{Path(conf).name}"
        elif conf is not None:
            text = _read_yaml_text(conf, "hyperparameter file")
            where = str(conf)
        else:
            text = resources.files("sb3_adelta.hyperparams").joinpath(f"{algo}.yml").read_text()
            where = f"hyperparams/{algo}.yml"
    except FileNotFoundError as err:
        shipped = sorted(f.name for f in resources.files("sb3_adelta.hyperparams").iterdir() if f.name.endswith(".yml"))
        raise ValueError(f"no hyperparameter file for {algo!r}: {err.filename or conf}; shipped: "
                         f"{', '.join('hyperparams/' + name for name in shipped)}") from err
    try:
        table = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ValueError(f"{where} is not valid YAML: {err}") from err
    if not isinstance(table, dict) or not all(isinstance(v, dict) for v in table.values()):
        raise ValueError(f"{where} must map env ids to dicts of hyperparameters")
    return table


def resolve(algo: str, env_id: str, conf: Any = None, params: dict[str, Any] | None = None,
            env_kwargs: dict[str, Any] | None = None, n_timesteps: int | None = None) -> dict[str, Any]:
    """The entry for ``env_id`` with the overrides applied, every key checked against the algorithm."""
    if algo not in ALGOS:
        raise ValueError(f"unknown algorithm {algo!r}; valid: {', '.join(ALGOS)}")
    check_env_id(env_id)  # a clear error for an id gymnasium does not know
    table = load_table(algo, conf)
    if env_id not in table:
        raise ValueError(f"the {algo} hyperparameters have no entry for {env_id!r}; they have: {', '.join(table)}")
    hp = dict(table[env_id])
    hp.update(params or {})
    for key in ("env_kwargs", "policy_kwargs", "replay_buffer_kwargs"):
        if not isinstance(hp.get(key) or {}, dict):
            raise ValueError(f"{key} must be a mapping of names to values, got {hp[key]!r}")
    hp["env_kwargs"] = {**(hp.get("env_kwargs") or {}), **(env_kwargs or {})}
    if n_timesteps is not None:
        hp["n_timesteps"] = n_timesteps
    hp.setdefault("n_timesteps", 0)
    valid = hyperparameter_names(algo)
    unknown = set(hp) - valid - {"n_timesteps", "env_kwargs", "policy"}
    if unknown:
        raise ValueError(f"unknown {algo} hyperparameters {sorted(unknown)}; valid: {', '.join(sorted(valid))}")
    hp["n_timesteps"] = _check_n_timesteps(hp["n_timesteps"])
    if "n_envs" in hp:
        hp["n_envs"] = _n_envs(hp["n_envs"])
    normalize_kwargs(hp.get("normalize", False), hp.get("gamma"))
    _check_values(algo, hp)
    check_env_kwargs(env_id, hp["env_kwargs"], hp.get("env_wrapper"))
    return hp


def _check_n_timesteps(value: Any) -> int:
    """An entry's ``n_timesteps`` as an int: an integer >= 0 or a float of one (rl-zoo writes ``!!float 1e5``)."""
    if isinstance(value, float) and math.isfinite(value) and value.is_integer():
        value = int(value)
    if not is_int(value) or value < 0 or value > MAX_TIMESTEPS:
        raise ValueError(f"n_timesteps must be an integer in [0, {MAX_TIMESTEPS:.0e}] (YAML reads 1e5 without a dot "
                         f"as text: write 1.0e5 or !!float 1e5), got {value!r}")
    return int(value)


MAX_TIMESTEPS = 10**12  # a run of a million steps per second would take twelve days


def _check_values(algo: str, hp: dict[str, Any]) -> None:
    """The values SB3 would take without looking: a number where the constructor's default is one, and
    ``policy_kwargs`` the policy class accepts; each error names the hyperparameter."""
    defaults = {name: p.default for name, p in inspect.signature(algo_class(algo).__init__).parameters.items()}
    for name, value in hp.items():
        default = defaults.get(name)
        numeric = isinstance(default, (int, float)) and not isinstance(default, bool)
        if numeric and (isinstance(value, (str, bytes, bool, type(None))) or
                        (isinstance(value, float) and not math.isfinite(value))):
            raise ValueError(f"{algo} hyperparameter {name} must be a finite number (like its default {default!r}), "
                             f"got {value!r} (YAML reads 1e5 without a dot as text: write 1.0e5)")
    if "replay_buffer_class" in hp:
        replay_buffer_class(hp["replay_buffer_class"])
    if algo in SB3_ALGOS:
        policy = hp.get("policy", "MlpPolicy")
        cls = policy_class(algo, policy)
        valid = _policy_parameters(cls)
        unknown = sorted(set(hp.get("policy_kwargs") or {}) - valid)
        if unknown:
            alias = policy if isinstance(policy, str) and policy in algo_class(algo).policy_aliases else cls.__name__
            raise ValueError(f"unknown policy_kwargs {unknown} for {alias}; valid: {', '.join(sorted(valid))}")


def replay_buffer_class(value: Any) -> type:
    """The class a YAML ``replay_buffer_class`` names (a class passed in from Python is taken as it is)."""
    cls = value if isinstance(value, type) else named_class("replay_buffer_class", value)
    if cls is None:
        valid = [f"{c.__name__} (for rl_zoo3 too: {rl_zoo_spelling(c)})" for c in named_classes("replay_buffer_class")]
        raise ValueError(f"unknown replay_buffer_class {value!r}; valid: {', '.join(valid)}")
    return cls


def policy_class(algo: str, value: Any) -> type:
    """The policy class an SB3 algorithm's entry's ``policy`` names: an alias of the algorithm (``MlpPolicy``, ...)
    or one of ours: for DQN LinearDQNPolicy (for rl_zoo3 too: ``sb3_adelta.learners.dqn_linear.LinearDQNPolicy``),
    for DecQN LinearDecQNPolicy."""
    aliases = algo_class(algo).policy_aliases
    if isinstance(value, type):
        return value
    if isinstance(value, str) and value in aliases:
        return aliases[value]
    cls = named_class("policy", value)
    if cls is None or cls not in _our_policies(algo):
        ours = [f"{c.__module__}.{c.__name__}" for c in _our_policies(algo)]
        raise ValueError(f"unknown {algo} policy {value!r}; valid: {', '.join([*aliases, *ours])}")
    return cls


def _our_policies(algo: str) -> list[type]:
    """Our policy classes an entry of ``algo`` may name: DQN's have one output per joint action, DecQN's one head
    per action variable."""
    if algo not in ("dqn", "decqn"):
        return []
    from sb3_adelta.learners.decqn import DecQNPolicy

    return [c for c in named_classes("policy") if issubclass(c, DecQNPolicy) == (algo == "decqn")]


def _policy_parameters(cls: type) -> set[str]:
    """The keyword parameters of a policy class's constructor, through the ``**kwargs`` it passes on."""
    names: set[str] = set()
    for klass in cls.__mro__:  # each __init__ that takes **kwargs hands them on to the next
        if "__init__" not in vars(klass):
            continue
        params = inspect.signature(klass.__init__).parameters
        names |= {n for n, p in params.items() if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
        if not any(p.kind is p.VAR_KEYWORD for p in params.values()):
            break
    return names - {"self", "observation_space", "action_space", "lr_schedule"}


def hyperparameter_names(algo: str) -> set[str]:
    """What a YAML entry of ``algo`` may set: the constructor's keyword parameters, without those
    the CLI sets itself (env, seed, tensorboard_log) and Python's own (self, args, kwargs)."""
    cls = algo_class(algo)
    names = set(inspect.signature(cls.__init__).parameters)
    if algo in ("lspi", "fqi"):
        names |= _learner_parameters(algo)
    names -= {"self", "env", "args", "kwargs", "_init_setup_model", "seed", "tensorboard_log", "policy"}
    # rl-zoo's keys: the envs stepped side by side, the wrappers around each and SB3's VecNormalize around them
    return names | {"n_envs", "normalize", "env_wrapper"} if algo in SB3_ALGOS else names


def env_wrappers(value: Any) -> list[tuple[type, dict[str, Any]]]:
    """An entry's ``env_wrapper`` in rl-zoo's forms (a class, ``{class: kwargs}``, or a list of them, applied in
    order) as (class, kwargs) pairs; a class is one of :func:`~sb3_adelta.rl_zoo.named_classes` ``("env_wrapper")``,
    looked up by its spellings, never imported from the text."""
    if value is None:
        return []
    pairs = []
    for item in value if isinstance(value, list) else [value]:
        if isinstance(item, str):
            name, kwargs = item, {}
        elif isinstance(item, dict) and len(item) == 1:
            (name, kwargs), = item.items()
            kwargs = {} if kwargs is None else kwargs  # rl-zoo's `- Name:` with nothing after it
        else:
            name, kwargs = None, None
        cls = named_class("env_wrapper", name)
        if cls is None or not isinstance(kwargs, dict) or not all(isinstance(k, str) for k in kwargs):
            valid = [f"{c.__name__} ({c.__module__.split('.')[0]})" for c in named_classes("env_wrapper")]
            raise ValueError(f"env_wrapper must be a class name, {{name: kwargs}} or a list of them, with a name from "
                             f"{', '.join(valid)}; got {item!r}")
        pairs.append((cls, dict(kwargs)))
    return pairs


def _wrap(env: gym.Env, wrappers: list[tuple[type, dict[str, Any]]]) -> gym.Env:
    for cls, kwargs in wrappers:
        env = cls(env, **kwargs)
    return env


def make_checked_env(env_id: str, env_kwargs: dict[str, Any], env_wrapper: Any = None) -> gym.Env:
    """``gym.make(env_id, **env_kwargs)`` inside the entry's ``env_wrapper`` (:func:`env_wrappers`), with a
    misspelt or bad env kwarg or wrapper argument reported now, naming it, and not by a traceback from deep
    inside training (or from every worker of a sweep)."""
    wrappers = env_wrappers(env_wrapper)
    try:
        env = gym.make(env_id, **env_kwargs)
    except gym.error.DependencyNotInstalled as err:  # MuJoCo or Box2D missing: say which extra brings it
        extra = extra_of(env_id)
        hint = f"; install it with pip install \"sb3-adelta[{extra}]\"" if extra else ""
        raise ValueError(f"{env_id} needs a simulator that is not installed{hint} ({_one_line(err)})") from err
    except (TypeError, ValueError) as err:
        raise ValueError(f"env_kwargs {env_kwargs} for {env_id}: {_one_line(err)}") from err
    try:
        return _wrap(env, wrappers)
    except (TypeError, ValueError, AssertionError) as err:  # gymnasium's wrappers check by assert
        raise ValueError(f"env_wrapper {env_wrapper!r} on {env_id}: {_one_line(err) or type(err).__name__}") from err


def make_vec(env_id: str, num_envs: int, env_kwargs: dict[str, Any], env_wrapper: Any = None) -> gym.vector.VectorEnv:
    """``num_envs`` copies of an entry's env side by side (for evaluation): the id's native vector env, or
    gymnasium's ``SyncVectorEnv`` of the wrapped env where the entry has an ``env_wrapper``. On an id that is not
    ours, each base env reports the Box action it is given (:class:`~sb3_adelta.frontends.wrappers.AppliedActionInfo`),
    so the action is measured under any front end."""
    from sb3_adelta.frontends.wrappers import AppliedActionInfo

    wrappers = env_wrappers(env_wrapper)
    if find_env_spec(env_id) is None:
        wrappers = [(AppliedActionInfo, {}), *wrappers]
    if not wrappers:
        return gym.make_vec(env_id, num_envs=num_envs, **env_kwargs)
    make = [functools.partial(cls, **kwargs) for cls, kwargs in wrappers]
    return gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="sync", wrappers=make, **env_kwargs)


def check_env_kwargs(env_id: str, env_kwargs: dict[str, Any], env_wrapper: Any = None) -> None:
    """:func:`make_checked_env`, for the check alone."""
    make_checked_env(env_id, env_kwargs, env_wrapper).close()


def _learner_parameters(algo: str) -> set[str]:
    from sb3_adelta.learners.linear_q import LinearQAlgorithm

    cls = algo_class(algo)
    names = set(inspect.signature(LinearQAlgorithm.__init__).parameters) | set(cls._hyperparameters)
    return names | set(inspect.signature(cls.__init__).parameters)


def _split(algo: str, hyperparams: dict[str, Any]) -> tuple[int, dict[str, Any], str, dict[str, Any]]:
    """An entry as (n_timesteps, env_kwargs, policy name, the algorithm's own kwargs and ``n_envs``)."""
    hp = dict(hyperparams)
    n_timesteps = _check_n_timesteps(hp.pop("n_timesteps", 0))
    env_kwargs = hp.pop("env_kwargs", {}) or {}
    policy = hp.pop("policy", "LinearQPolicy" if algo in ("lspi", "fqi") else "MlpPolicy")
    return n_timesteps, env_kwargs, policy, hp


def _n_envs(value: Any) -> int:
    """An entry's ``n_envs``: an integer >= 1."""
    if not is_int(value) or not 1 <= value <= MAX_ENVS:
        raise ValueError(f"n_envs must be an integer in [1, {MAX_ENVS}], got {value!r}")
    return int(value)


MAX_ENVS = 4096
NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "epsilon")


def normalize_kwargs(value: Any, gamma: Any = None) -> dict[str, Any] | None:
    """What an entry's ``normalize`` asks of SB3's ``VecNormalize``: None for ``false``; for ``true`` or a mapping
    of its keyword arguments (or that mapping as the text rl-zoo's files hold, ``"{'norm_obs': True}"``), the
    keyword arguments, with the entry's ``gamma`` for the reward's discounting as rl-zoo gives it."""
    if value is False or value is None:
        return None
    kwargs: Any = {} if value is True else value
    if isinstance(value, str):
        try:
            kwargs = ast.literal_eval(value.strip())
        except (ValueError, SyntaxError):
            kwargs = None
    if not isinstance(kwargs, dict) or not set(kwargs) <= set(NORMALIZE_KEYS):
        raise ValueError(f"normalize must be true, false or a mapping of VecNormalize's {', '.join(NORMALIZE_KEYS)}, "
                         f"got {value!r}")
    for key, v in kwargs.items():
        flag = key.startswith("norm_")
        if (not isinstance(v, bool)) if flag else (isinstance(v, bool) or not isinstance(v, (int, float))
                                                    or not 0 < v < math.inf):
            raise ValueError(f"normalize: {key} must be {'true or false' if flag else 'a finite number > 0'}, "
                             f"got {v!r}")
    return {**kwargs, "gamma": gamma} if gamma is not None else dict(kwargs)


def limit_torch_threads() -> int:
    """One torch thread (or ``OMP_NUM_THREADS``) for the small networks DQN and SAC train here: a
    batch of 256 through 256×256 layers is too little work to share, and all cores each spinning on
    it made SAC 3000 steps take 128 s instead of 14 s on two cores. Returns the count set."""
    import torch

    try:
        n = max(1, int(os.environ.get("OMP_NUM_THREADS", "1")))
    except ValueError:
        n = 1
    if torch.get_num_threads() != n:
        torch.set_num_threads(n)
    return n


def make_model(algo: str, env_id: str, hyperparams: dict[str, Any], seed: int | None = None,
               tensorboard_log: str | None = None) -> tuple[Any, int, dict[str, Any]]:
    """The algorithm built from a resolved entry: (model, n_timesteps, env_kwargs). The entry is not changed
    (SB3 writes into the ``policy_kwargs`` it is given: A2C adds its optimizer class)."""
    n_timesteps, env_kwargs, policy, hp = _split(algo, copy.deepcopy(hyperparams))
    if algo in SB3_ALGOS:
        limit_torch_threads()
        policy = policy_class(algo, policy)
    n_envs = _n_envs(hp.pop("n_envs", 1))
    normalize = normalize_kwargs(hp.pop("normalize", False), hp.get("gamma"))
    wrappers = env_wrappers(hp.pop("env_wrapper", None))
    if n_envs == 1 and normalize is None:
        env = _wrap(gym.make(env_id, **env_kwargs), wrappers)
    else:  # as rl-zoo builds them: SB3's DummyVecEnv of Monitor-wrapped envs, seeded seed, seed + 1, ...
        from stable_baselines3.common.env_util import make_vec_env
        from stable_baselines3.common.vec_env import VecNormalize

        env = make_vec_env(env_id, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs,
                           wrapper_class=functools.partial(_wrap, wrappers=wrappers) if wrappers else None)
        if normalize is not None:
            env = VecNormalize(env, **normalize)
    if "replay_buffer_class" in hp:
        hp["replay_buffer_class"], hp["replay_buffer_kwargs"] = _replay_buffer(
            hp["replay_buffer_class"], hp.get("replay_buffer_kwargs"), env
        )
    model = algo_class(algo)(policy, env, seed=seed, tensorboard_log=tensorboard_log, **hp)
    return model, n_timesteps, env_kwargs


def _replay_buffer(name: Any, kwargs: dict[str, Any] | None, env: gym.Env) -> tuple[type, dict[str, Any]]:
    """A YAML ``replay_buffer_class`` as the class, and its kwargs; the mirrored buffer gets the training
    env's mirror unless the YAML states one (rl_zoo3 does not fill it in: the shipped YAML states it)."""
    from sb3_adelta.frontends.symmetry import mirror_of
    from sb3_adelta.learners.buffers import MirroredReplayBuffer

    cls = replay_buffer_class(name)
    kwargs = dict(kwargs or {})
    if issubclass(cls, MirroredReplayBuffer):
        kwargs.setdefault("mirror", mirror_of(env).config())
    return cls, kwargs


def train(algo: str, env_id: str, log_folder: str | os.PathLike = "logs", seed: int | None = None,
          tensorboard_log: str | None = None, eval_freq: int = 0, progress: bool = False,
          hyperparams: dict[str, Any] | None = None, argv: list[str] | None = None,
          eval_at_end: bool = False, on_evaluation: Callable[[int, dict[str, float], bool], Any] | None = None,
          ) -> Path:
    """Train one run and save it; returns the run folder.

    With ``eval_freq`` (callback steps: env steps for DQN/SAC, fitting iterations for LSPI/FQI)
    or ``eval_at_end``, :class:`~sb3_adelta.evaluation.callbacks.EpisodeMetricsCallback` evaluates 10 episodes
    then (and at the end), logs ``eval/*`` and the run keeps them in ``evaluations.json``;
    ``on_evaluation(step, summary, at_end)`` is told of each as it is made and of the last at the end.
    ``progress`` shows every phase (:mod:`sb3_adelta.learners.progress`): the training steps, or the
    collection and each fitting iteration, and each evaluation."""
    from sb3_adelta.evaluation.callbacks import EpisodeMetricsCallback
    from sb3_adelta.learners.progress import AnnounceEvaluations, EvaluationProgress, StepProgress

    hp = dict(hyperparams if hyperparams is not None else resolve(algo, env_id))
    model, n_timesteps, env_kwargs = make_model(algo, env_id, hp, seed, tensorboard_log)
    _, _, policy, hp = _split(algo, hp)
    callbacks: list[Any] = []
    metrics = None
    if eval_freq or eval_at_end:
        # a callback step of n_envs envs is n_envs env steps: every eval_freq env steps, as rl-zoo counts them
        calls = max(eval_freq // model.n_envs, 1) if eval_freq and algo in SB3_ALGOS else eval_freq
        metrics = EpisodeMetricsCallback(make_vec(env_id, 10, env_kwargs, hp.get("env_wrapper")),
                                         eval_freq=calls or None,
                                         progress=EvaluationProgress() if progress else None)
        callbacks.append(metrics)
        if on_evaluation is not None:
            callbacks.append(AnnounceEvaluations(metrics, on_evaluation))
    linear_q = algo in ("lspi", "fqi")  # they show their own phases; SB3's bar is one cut line off a terminal
    if progress and not linear_q:
        callbacks.append(StepProgress())
    model.learn(n_timesteps, callback=callbacks or None, progress_bar=progress and linear_q,
                tb_log_name=f"{env_id}_{algo}")
    run = _next_run(Path(log_folder) / algo, env_id)
    model_file = io.BytesIO()  # SB3's and our save write into a file object; the run gets it atomically
    model.save(model_file)
    write_atomic(run / f"{env_id}.zip", model_file.getvalue())
    normalize = model.get_vec_normalize_env()
    if metrics is not None:
        write_json(run / "evaluations.json", [{"step": step, **summary} for step, summary in metrics.evaluations])
    meta = run / env_id
    refuse_symlink(meta).mkdir(exist_ok=True)  # a folder linked elsewhere would take the files there
    if normalize is not None:  # the statistics, where and as rl_zoo3 saves them (VecNormalize.save pickles the same)
        write_atomic(meta / "vecnormalize.pkl", pickle.dumps(normalize))
    config = {"n_timesteps": n_timesteps, "policy": policy,
              "env_kwargs": env_kwargs, **hp}
    write_atomic(meta / "config.yml", yaml.safe_dump(_plain(config), sort_keys=True))
    write_atomic(meta / "args.yml", yaml.safe_dump(_plain({"algo": algo, "env": env_id, "seed": seed,
                                                           "log_folder": str(log_folder), "eval_freq": eval_freq})))
    write_atomic(meta / "command", shlex.join(argv if argv is not None else sys.argv) + "\n")
    return run


def _next_run(folder: Path, env_id: str) -> Path:
    """A new folder ``env_id_<n>`` with n above every run's, made here (so nothing can be in it yet)."""
    make_folder(folder)
    taken = [int(p.name.rsplit("_", 1)[1]) for p in folder.glob(f"{env_id}_*") if p.name.rsplit("_", 1)[1].isdigit()]
    n = max(taken, default=0) + 1
    while True:
        try:
            (folder / f"{env_id}_{n}").mkdir()
            return folder / f"{env_id}_{n}"
        except FileExistsError:  # another run took the number meanwhile
            n += 1


def find_run(log_folder: str | os.PathLike, algo: str, env_id: str, exp_id: int = 0) -> Path:
    """``LOGDIR/algo/env_<exp_id>``; exp_id 0 means the latest run."""
    folder = Path(log_folder) / algo
    runs = sorted((int(p.name.rsplit("_", 1)[1]), p) for p in folder.glob(f"{env_id}_*")
                  if p.name.rsplit("_", 1)[1].isdigit())
    if not runs:
        raise ValueError(f"no {algo} run of {env_id} under {folder}")
    if exp_id == 0:
        return runs[-1][1]
    for n, path in runs:
        if n == exp_id:
            return path
    raise ValueError(f"no run {env_id}_{exp_id} under {folder}; there are: {', '.join(str(n) for n, _ in runs)}")


def run_config(run: Path, env_id: str) -> dict[str, Any]:
    """The resolved hyperparameters a run was trained with (its ``config.yml``, ours or rl_zoo3's), with
    ``env_kwargs`` those its env was made with: ``args.yml``'s (rl_zoo3's ``--env-kwargs``) where it has
    them, else ``config.yml``'s, as rl_zoo3's enjoy reads them."""
    meta = run / env_id
    config = _run_yaml(meta / "config.yml", run)
    args = _run_yaml(meta / "args.yml", run) if (meta / "args.yml").exists() else {}
    env_kwargs = args.get("env_kwargs")
    where = meta / "args.yml"
    if env_kwargs is None:
        env_kwargs, where = config.get("env_kwargs") or {}, meta / "config.yml"
    if not isinstance(env_kwargs, dict):
        raise ValueError(f"{where}: env_kwargs must be a mapping, got {env_kwargs!r}")
    for key in ("vec_env_wrapper", "frame_stack"):  # rl_zoo3's: the env would not be the id's own
        if config.get(key):
            raise ValueError(f"{meta / 'config.yml'}: the run was trained with {key} {config[key]!r}; sb3-adelta "
                             "rebuilds a run's env_wrapper only, not vector-env wrappers")
    try:
        env_wrappers(config.get("env_wrapper"))
    except ValueError as err:
        raise ValueError(f"{meta / 'config.yml'}: {err}") from None
    return {**config, "env_kwargs": env_kwargs}


def _run_yaml(path: Path, run: Path) -> dict[str, Any]:
    """One of a run's YAML files (:func:`sb3_adelta.rl_zoo.load_run_yaml`), a mapping."""
    try:
        value = load_run_yaml(_read_yaml_text(path, f"run's {path.name}"), str(path))
    except FileNotFoundError:
        raise ValueError(f"{run} is not a complete run: it has no {path.relative_to(run)}") from None
    if not isinstance(value, dict):
        raise ValueError(f"{path} must be a mapping of names to values, got {type(value).__name__}")
    return value


MAX_YAML_BYTES = 1 << 22  # a hyperparameter table or a run's config: a few KB each


def _read_yaml_text(path: str | os.PathLike, what: str) -> str:
    """The text of a YAML input: a regular file of at most MAX_YAML_BYTES (a FIFO would hang), UTF-8."""
    data = read_regular(path, MAX_YAML_BYTES, what)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ValueError(f"{path} is not UTF-8 text: {err}") from None


def _one_line(err: Exception) -> str:
    return " ".join(str(err).split())


def load_model(algo: str, run: Path, env_id: str, config: dict[str, Any], raw_observations: bool = False) -> Any:
    """The model of a run folder, loaded with the run's env (``config``: :func:`run_config`): its spaces are
    checked against the model's, and a linear Q's finiteness on the env's own observation box. A run trained
    behind rl_zoo3's ``normalize`` predicts through its saved statistics (``vecnormalize.pkl``, read by
    :func:`sb3_adelta.rl_zoo.load_vec_normalize`); with ``raw_observations`` (the C export) it is refused."""
    env = make_checked_env(env_id, config["env_kwargs"], config.get("env_wrapper"))
    model = algo_class(algo).load(run / f"{env_id}.zip", env=env)
    if not config.get("normalize"):
        return model
    stats = run / env_id / "vecnormalize.pkl"
    if raw_observations:
        raise ValueError(f"{run} was trained on normalized observations (normalize: {config['normalize']!r}); "
                         "only a model of the env's raw observations can be exported to C")
    if not stats.exists():
        raise ValueError(f"{run} was trained with normalize: {config['normalize']!r} but has no "
                         f"{stats.relative_to(run)} with the statistics")
    normalizer = load_vec_normalize(stats, env.observation_space.shape)
    return model if normalizer is None else NormalizedPredictor(model, normalizer)


def evaluate(algo: str, env_id: str, log_folder: str | os.PathLike = "logs", exp_id: int = 0,
             n_episodes: int = 20, horizon: int | None = None, seed: int = 0, progress: bool = False,
             ) -> tuple[Path, dict[str, float]]:
    """Evaluate a saved run on ``n_episodes`` side by side; writes ``metrics.json`` into the run.
    ``progress``: show the steps and episodes done (a bar on a terminal, plain lines elsewhere)."""
    from sb3_adelta.evaluation.episodes import evaluate_episodes
    from sb3_adelta.learners.progress import EvaluationProgress

    run = find_run(log_folder, algo, env_id, exp_id)
    config = run_config(run, env_id)
    model = load_model(algo, run, env_id, config)
    venv = make_vec(env_id, n_episodes, config["env_kwargs"], config.get("env_wrapper"))
    results = evaluate_episodes(model, venv, seed=seed, horizon=horizon,
                                progress=EvaluationProgress(f"evaluating {env_id}") if progress else None)
    summary = results.summary()
    write_json(run / "metrics.json", dict(summary), indent=2)
    return run, summary


def _plain(x: Any) -> Any:
    """Config values as plain YAML types (tuples → lists)."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    return x
