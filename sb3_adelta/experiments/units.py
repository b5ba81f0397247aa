"""The thesis's statistical experiments (§5.1.5–5.1.9, §5.2.1–5.2.2) as sweeps: what one unit trains.

A sweep trains one policy per unit (training-set size × independent sample set) and evaluates it on
many episodes. :func:`sweep_work` is the unit of work :func:`sb3_adelta.experiments.sweep.run_sweep` schedules:
it trains every unit of a chunk — LSPI or FQI one sample set at a time, linear Q-learning with
experience replay for all the chunk's sample sets at once (:func:`sb3_adelta.learners.qlearning.linear_q_learning`)
— on the same random episodes, and evaluates all their policies together in one batched rollout
(:func:`sb3_adelta.evaluation.rollout.evaluate_linear_policies`; tree-based FQI through
:func:`~sb3_adelta.evaluation.rollout.evaluate_q_policies`). The named reproductions built on these sweeps
are in :mod:`sb3_adelta.experiments.reproduce`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from sb3_adelta.envs.checks import is_int, require_int
from sb3_adelta.experiments.store import Unit
from sb3_adelta.registration import env_ids

SWEEP_ALGOS = ("lspi", "fqi", "dqn")

# Q-learning/ER (thesis §5.1.6) on a fixed set of random episodes: SB3 DQN's gradient steps
# (Huber loss, Adam, gradient clipping, a target copy every interval) on a replay buffer holding
# exactly those samples — and, with symmetry, their mirror images — with the linear Q of
# LinearDQNPolicy on the thesis basis. The learning rate, target interval and minibatch size are those
# that balanced best at 1000 episodes with symmetry on, at ±100 and ±50 N (README gives the search).
QER_DEFAULTS: dict[str, Any] = {
    "learning_rate": 0.01, "batch_size": 64, "n_updates": 10000, "target_update_interval": 1000, "gamma": 0.95,
    "symmetry": "mirror",
}


_COLLECTION = ("collection_envs", "collection_max_episode_steps", "collection_options")
# What the shipped YAML entries tune for the mirrored fit (a ridge; Δ0, an env kwarg), left out for the
# thesis's protocol of the samples alone, under which the id's record and the learners' defaults hold.
MIRROR_TUNING = ("ridge", "initial_delta")


def sweep_config(algo: str, env_id: str, eval_episodes: int, horizon: int | None = None,
                 hyperparams: dict[str, Any] | None = None, env_kwargs: dict[str, Any] | None = None,
                 eval_env_kwargs: dict[str, Any] | None = None, eval_options: dict[str, Any] | None = None,
                 gamma_eval: float | None = None, untuned: bool = False) -> dict[str, Any]:
    """The JSON-able description of a sweep (stored with its results; a resume must match it).

    Training hyperparameters and env kwargs start from the shipped ``hyperparams/<algo>.yml``
    entry (``dqn``: the Q-learning/ER defaults, with the LSPI entry's env kwargs) and
    ``hyperparams``/``env_kwargs`` override them; ``eval_env_kwargs`` and ``eval_options`` change the
    test env and its starts only (the noise and transfer experiments). ``untuned`` leaves out of the
    entry what it tunes for the mirrored fit (:data:`MIRROR_TUNING`); ``hyperparams`` and ``env_kwargs``
    still apply. The discounted return of the tests uses the learner's γ unless ``gamma_eval`` is given.
    """
    from sb3_adelta import zoo

    if algo not in SWEEP_ALGOS:
        raise ValueError(f"unknown sweep algorithm {algo!r}; valid: {', '.join(SWEEP_ALGOS)}")
    valid = env_ids(discrete=True)
    if env_id not in valid:
        raise ValueError(f"env must be one of {', '.join(valid)} (a Discrete front end), got {env_id!r}")
    require_int("eval_episodes", eval_episodes)
    if horizon is not None and (not is_int(horizon) or horizon < 1):
        raise ValueError(f"horizon must be an integer >= 1, got {horizon!r}")
    if algo == "dqn":
        unknown = set(hyperparams or {}) - set(QER_DEFAULTS) - set(_COLLECTION)
        if unknown:
            raise ValueError(f"unknown dqn sweep hyperparameters {sorted(unknown)}; "
                             f"valid: {', '.join((*QER_DEFAULTS, *_COLLECTION))}")
        lspi = zoo.resolve("lspi", env_id)  # the samples are those LSPI collects: its env and collection
        hp = {**QER_DEFAULTS, **{k: lspi[k] for k in _COLLECTION if k in lspi}, **(hyperparams or {})}
        base_kwargs = lspi["env_kwargs"]
    else:
        hp = zoo.resolve(algo, env_id, params=hyperparams)
        if untuned:
            hp = {k: v for k, v in hp.items() if k not in MIRROR_TUNING or k in (hyperparams or {})}
        base_kwargs = hp.pop("env_kwargs")
        for key in ("n_timesteps", "policy", "n_episodes"):
            hp.pop(key, None)
    if untuned:
        base_kwargs = {k: v for k, v in base_kwargs.items() if k not in MIRROR_TUNING}
    train_kwargs = {**base_kwargs, **(env_kwargs or {})}
    config = {
        "algo": algo, "env_id": env_id, "hyperparams": hp, "env_kwargs": train_kwargs,
        "eval_env_kwargs": {**train_kwargs, **(eval_env_kwargs or {})}, "eval_options": eval_options or {},
        "eval_episodes": int(eval_episodes), "horizon": horizon, "gamma": gamma_eval,
    }
    gamma = _check_sweep(config)
    config["gamma"] = gamma if gamma_eval is None else float(gamma_eval)
    return config


def _check_sweep(config: dict[str, Any]) -> float:
    """Build once what every unit builds (the envs, the learner), so a bad hyperparameter or env
    kwarg is reported before any worker starts, naming it, instead of by every worker; return the
    learner's γ."""
    from sb3_adelta import zoo
    from sb3_adelta.learners.fqi import FQI
    from sb3_adelta.learners.lspi import LSPI
    from sb3_adelta.learners.qlearning import check_q_learning

    env_id, hp = config["env_id"], config["hyperparams"]
    env = zoo.make_checked_env(env_id, config["eval_env_kwargs"])
    try:
        env.reset(seed=0, options=config["eval_options"] or None)
    except (TypeError, ValueError) as err:
        raise ValueError(f"eval_options {config['eval_options']}: {err}") from err
    finally:
        env.close()
    gamma = config["gamma"]
    if gamma is not None and not (isinstance(gamma, (int, float)) and 0.0 <= gamma <= 1.0):
        raise ValueError(f"gamma_eval must be a number in [0, 1], got {gamma!r}")
    env = zoo.make_checked_env(env_id, config["env_kwargs"])
    try:
        if config["algo"] == "dqn":
            check_q_learning(**{k: hp[k] for k in ("gamma", "learning_rate", "batch_size", "n_updates",
                                                   "target_update_interval")},
                             mirror_pairs=hp.get("symmetry") not in (None, False))
            LSPI("LinearQPolicy", env, symmetry=hp.get("symmetry"), **{k: hp[k] for k in _COLLECTION if k in hp})
            return float(hp["gamma"])
        return (LSPI if config["algo"] == "lspi" else FQI)("LinearQPolicy", env, **hp).gamma
    finally:
        env.close()


def train_units(config: dict[str, Any], units: list[Any]) -> list[Any]:
    """One policy per unit, each from ``unit.size`` random episodes drawn with ``unit.seed``:
    (basis, weights (A, k), bias (A,)) per unit, as a unit trained alone would give — or, for
    FQI with Extra-Trees, the fitted :class:`~sb3_adelta.learners.fqi.TreeQPolicy`."""
    from sb3_adelta.evaluation.rollout import linear_weights

    algo, env_id, hp = config["algo"], config["env_id"], dict(config["hyperparams"])
    env = gym.make(env_id, **config["env_kwargs"])
    if algo == "dqn":
        return _q_learning_er(env, config, units, hp)
    from sb3_adelta.learners.fqi import FQI
    from sb3_adelta.learners.lspi import LSPI

    trained = []
    for u in units:  # a fit is whole-matrix work already; one sample set at a time
        model = (LSPI if algo == "lspi" else FQI)("LinearQPolicy", env, seed=u.seed, **hp)
        model.learn(0, n_episodes=u.size)
        trained.append(model.policy if getattr(model, "regressor", "linear") != "linear" else linear_weights(model))
    return trained


def train_unit(config: dict[str, Any], size: int, seed: int) -> Any:
    """One policy from ``size`` random episodes, as :func:`train_units` gives it."""
    return train_units(config, [Unit(size, 0, seed)])[0]


def _q_learning_er(env: gym.Env, config: dict[str, Any], units: list[Any],
                   hp: dict[str, Any]) -> list[tuple[Any, NDArray, NDArray]]:
    """Linear Q-learning/ER (thesis §5.1.6) on each unit's random episodes, all units at once.

    The samples are those LSPI collects for the same unit (its collection env and settings, the
    unit's seed): on the bicycle, 15-step episodes from random starts. Q starts
    from zero, as LSPI does. With ``symmetry`` each set is augmented with its mirror image and every
    minibatch pairs its transitions with their images, as :class:`~sb3_adelta.learners.buffers.MirroredReplayBuffer`
    samples for SB3's DQN: the learned Q is then exactly mirror-symmetric.
    """
    from sb3_adelta.frontends.symmetry import requested_mirror
    from sb3_adelta.learners.lspi import LSPI
    from sb3_adelta.learners.qlearning import linear_q_learning
    from sb3_adelta.linear.basis import make_basis

    mirror = requested_mirror(hp.get("symmetry"), env)
    if mirror is not None:
        mirror.check(env.observation_space, env.action_space)
    collection = {k: hp[k] for k in _COLLECTION if k in hp}
    samples = []
    for u in units:
        t = LSPI("LinearQPolicy", env, seed=u.seed, **collection).collect(n_episodes=u.size)
        samples.append(t if mirror is None else t.augmented(mirror))
    basis = make_basis(None, env)
    n_actions, k = int(env.action_space.n), basis.n_features
    weights, bias = linear_q_learning(
        samples, basis, n_actions, gamma=float(hp["gamma"]), learning_rate=float(hp["learning_rate"]),
        batch_size=int(hp["batch_size"]), n_updates=int(hp["n_updates"]),
        target_update_interval=int(hp["target_update_interval"]), seeds=[u.seed for u in units],
        initial_weights=np.zeros((len(units), n_actions, k)), initial_bias=np.zeros((len(units), n_actions)),
        mirror_pairs=mirror is not None,
    )
    return [(basis, w, b) for w, b in zip(weights, bias, strict=True)]


def sweep_work(config: dict[str, Any], units: list[Any]) -> list[dict[str, Any]]:
    """Train every unit of a chunk, then evaluate all their policies in one batched rollout."""
    from sb3_adelta.evaluation.rollout import evaluate_linear_policies, evaluate_q_policies

    trained = train_units(config, units)
    run = {"seed": [u.seed for u in units], "horizon": config["horizon"], "gamma": config["gamma"],
           "env_kwargs": config["eval_env_kwargs"], "options": config["eval_options"] or None}
    if isinstance(trained[0], tuple):
        results = evaluate_linear_policies(config["env_id"], np.stack([w for _, w, _ in trained]), trained[0][0],
                                           config["eval_episodes"], bias=np.stack([b for _, _, b in trained]), **run)
    else:  # tree-based FQI: each policy's ensemble gives its Q-values
        results = evaluate_q_policies(config["env_id"], [p.q_values for p in trained], config["eval_episodes"], **run)
    records = []
    for i, u in enumerate(units):
        per_episode = results.policy(i)
        records.append({"size": u.size, "repeat": u.repeat, "seed": u.seed,
                        **{k: v.tolist() for k, v in per_episode.items()}})
    return records
