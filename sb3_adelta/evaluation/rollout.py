"""Many policies × many episodes in one vectorised rollout (the scale of thesis §5.1.5).

:func:`evaluate_linear_policies` stacks the weight vectors of P greedy linear-Q policies
(:func:`evaluate_q_policies`: P greedy policies of any Q function, such as tree-based FQI's) and runs E
first episodes of each, P·E rows stepped together on the same batched physics as our native vector
envs (``envs.pendulum.PendulumPlant``, ``envs.bicycle.BicyclePlant``) behind the same front ends
(the adaptive-delta controller or the k-action table). One step is: features of every live row,
Q(s, ·) from each row's own policy, the greedy decisions, one physics step. Rows whose episode
ends drop out (every array is compacted), so the cost follows the live rows.

Randomness is counter-based: every row owns a stream, ``u = mix(key(seed_p, e), draw, column)``
(SplitMix64's finaliser), so an episode's starts and noise depend only on its policy's seed and
its episode index, never on which other rows share the batch or when they finish. Evaluating each
policy alone with the same seed gives exactly the same per-episode results; with one seed for all
policies, they meet the same noise (common random numbers, which sharpens comparisons).

The per-episode metrics are those of :func:`sb3_adelta.evaluation.episodes.evaluate_episodes`, accumulated by
the same :class:`~sb3_adelta.evaluation.episodes.EpisodeMetrics` (histograms aside), and the results are an
:class:`~sb3_adelta.evaluation.episodes.EpisodeResults` with a leading policy axis.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from sb3_adelta.envs.bicycle import BicyclePlant, BicycleVectorEnv
from sb3_adelta.envs.checks import is_int, require_int
from sb3_adelta.envs.pendulum import PendulumPlant, PendulumVectorEnv
from sb3_adelta.evaluation.episodes import ActionVariables, EpisodeMetrics, EpisodeResults, action_range
from sb3_adelta.evaluation.memory import retain_freed_memory
from sb3_adelta.frontends.batched import ActionTableFrontEnd, AdaptiveDeltaFrontEnd
from sb3_adelta.linear.basis import Basis

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1, _M2 = np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11 = (np.uint64(s) for s in (30, 27, 31, 11))
_MIN_BLOCK = 8  # episodes per policy from which Q is taken per policy block


def _mix(z: NDArray[np.uint64]) -> NDArray[np.uint64]:
    """SplitMix64's finaliser (Steele, Lea & Flood 2014): a bijective, well-mixed hash of uint64."""
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


def episode_keys(seeds: ArrayLike, n_episodes: int) -> NDArray[np.uint64]:
    """Stream keys of shape (P, E): one per (policy seed, episode index)."""
    s = np.asarray(seeds, dtype=np.uint64).reshape(-1, 1)
    with np.errstate(over="ignore"):
        return _mix(_mix(s * _GOLDEN + np.uint64(1)) + np.arange(n_episodes, dtype=np.uint64) * _GOLDEN)


class RowStreams:
    """A stand-in for ``np.random.Generator.uniform`` with one counter-based stream per row.

    Each call is one draw for every current row (the envs' ``draw_start``/``draw_noise`` call it
    exactly so), so a row's k-th draw depends only on its key and k.
    """

    def __init__(self, keys: NDArray[np.uint64]) -> None:
        self.keys = np.asarray(keys, dtype=np.uint64).reshape(-1)
        self.draws = 0

    def keep_rows(self, rows: NDArray) -> None:
        self.keys = self.keys[rows]

    def uniform(self, low: float = 0.0, high: float = 1.0, size: int | tuple[int, ...] | None = None) -> NDArray:
        shape = (size,) if isinstance(size, (int, np.integer)) else tuple(size or (len(self.keys),))
        if shape[0] != len(self.keys):
            raise ValueError(f"RowStreams draws one value per row ({len(self.keys)} rows), asked for {shape}")
        columns = int(np.prod(shape[1:], dtype=np.int64))
        if columns > 64:
            raise ValueError(f"RowStreams draws at most 64 values per row at a time, asked for {columns}")
        counter = np.uint64(self.draws * 64) + np.arange(columns, dtype=np.uint64) + np.uint64(1)
        self.draws += 1
        with np.errstate(over="ignore"):
            z = _mix(self.keys[:, None] + counter * _M2)
        u = (z >> _S11).astype(np.float64) * (1.0 / 9007199254740992.0)  # 53 bits → [0, 1)
        return (low + (high - low) * u).reshape(shape)


def _plant(native: PendulumVectorEnv | BicycleVectorEnv, n: int, streams: RowStreams,
           options: dict | None) -> PendulumPlant | BicyclePlant:
    """n rows of the native env's plant (its settings), each started as ``native.reset(options=options)``
    starts a row, drawing from its own stream: ``observation()``, ``angle()``, ``step(actions, streams)``,
    ``keep_rows(rows)``, and for the bicycle ``success_step`` and ``closest``."""
    plant = type(native.plant)(native.config, n)
    plant.start(streams, np.arange(n), plant.parse_options(options))
    return plant


def _front_end(venv: gym.vector.VectorEnv, n: int) -> AdaptiveDeltaFrontEnd | ActionTableFrontEnd:
    """A fresh n-row copy of the front end of one of our discrete ids (the adaptive-delta
    controller or the k-action table): ``step(actions)``, ``observation(obs)``, ``keep_rows(rows)``,
    ``initial`` (the action before the first step, or None) and ``n_actions``."""
    front = getattr(venv, "front_end", None)
    if not isinstance(front, (AdaptiveDeltaFrontEnd, ActionTableFrontEnd)):
        raise ValueError(f"env_id must have a Discrete front end (an adaptive-delta or k-action id) for greedy "
                         f"linear policies, got {venv.spec.id if venv.spec else venv}")
    return front.fresh(n)


def linear_weights(model: Any) -> tuple[Basis, NDArray[np.float64], NDArray[np.float64]]:
    """(basis, weights (n_actions, k), bias (n_actions,)) of LSPI/FQI (linear), a LinearQPolicy, or
    SB3 DQN with :class:`~sb3_adelta.learners.dqn_linear.LinearDQNPolicy`. A decoupled Q gives the joint
    weights of the same Q (:meth:`~sb3_adelta.linear.qfunctions.DecoupledLinearQ.joint_weights`), whose
    argmax is the heads' (but where two joint Q-values are within rounding)."""
    policy = getattr(model, "policy", model)
    if hasattr(policy, "weights") and hasattr(policy, "basis"):
        if getattr(model, "regressor", "linear") != "linear":
            raise ValueError(f"model must be linear in its features, got regressor={model.regressor!r}")
        q = getattr(policy, "q", None)
        if hasattr(q, "joint_weights"):
            return policy.basis, q.joint_weights(), np.zeros(policy.n_actions)
        w = np.asarray(policy.weights, dtype=np.float64).reshape(policy.n_actions, -1)
        return policy.basis, w, np.zeros(policy.n_actions)
    q_net = getattr(policy, "q_net", None)
    extractor = getattr(q_net, "features_extractor", None)
    if extractor is not None and hasattr(extractor, "basis"):
        layers = [m for m in q_net.q_net.modules() if hasattr(m, "weight")]
        if len(layers) == 1:  # Q = W φ + b: the thesis's linear Q-learning
            return (extractor.basis, layers[0].weight.detach().cpu().double().numpy(),
                    layers[0].bias.detach().cpu().double().numpy())
    raise ValueError(f"model must be a linear-Q model (LSPI, linear FQI, LinearQPolicy or DQN with "
                     f"LinearDQNPolicy and net_arch=[]), got {type(model).__name__}")


def evaluate_linear_policies(
    env_id: str,
    weights: ArrayLike,
    basis: Basis,
    n_episodes: int,
    seed: int | Sequence[int] = 0,
    horizon: int | None = None,
    gamma: float = 0.95,
    bias: ArrayLike | None = None,
    env_kwargs: dict[str, Any] | None = None,
    options: dict[str, Any] | None = None,
) -> EpisodeResults:
    """Run ``n_episodes`` first episodes of each of P greedy policies a = argmax_a φ(s)·w_a (+ b_a).

    :param env_id: one of our adaptive-delta or k-action ids (its physics and front end are used).
    :param weights: shape (P, n_actions · k) (LSPI/FQI's layout) or (P, n_actions, k).
    :param basis: the features φ, k per action.
    :param seed: one seed for every policy (common random numbers) or one per policy.
    :param horizon: steps per episode (default: the env's time limit).
    :param bias: optional per-action offsets, shape (P, n_actions) (a DQN linear layer's bias).
    :param options: reset options, e.g. ``{"state": ...}`` or the bicycle's ``{"start": "random"}``.
    """
    venv, native, n_actions = _batched_env(env_id, env_kwargs)
    k = basis.n_features
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim == 2 and w.shape[1] % k == 0:
        w = w.reshape(len(w), -1, k)
    n_policies = len(w)
    if w.ndim != 3 or w.shape[1:] != (n_actions, k) or n_policies == 0:
        raise ValueError(f"weights must have shape (P, {n_actions * k}) or (P, {n_actions}, {k}) "
                         f"for {env_id} with this basis, got {np.shape(weights)}")
    if not np.all(np.isfinite(w)):
        raise ValueError("weights must be finite")
    b = np.zeros((n_policies, n_actions)) if bias is None else np.asarray(bias, dtype=np.float64)
    if b.shape != (n_policies, n_actions):
        raise ValueError(f"bias must have shape ({n_policies}, {n_actions}), got {np.shape(bias)}")
    episodes = _check_run(native, n_policies, n_episodes, seed, horizon, gamma, options)
    return _rollout(venv, native, _LinearQ(w, b, basis, episodes.n_episodes), episodes)


def evaluate_q_policies(
    env_id: str,
    q_functions: Sequence[Any],
    n_episodes: int,
    seed: int | Sequence[int] = 0,
    horizon: int | None = None,
    gamma: float = 0.95,
    env_kwargs: dict[str, Any] | None = None,
    options: dict[str, Any] | None = None,
) -> EpisodeResults:
    """:func:`evaluate_linear_policies` for P greedy policies of any Q: ``q_functions[p](obs)`` maps
    a batch of observations (m, obs_dim) to Q-values (m, n_actions), e.g. the ``q_values`` of a
    tree-based FQI policy. Each policy is called once per step on its live rows.
    """
    venv, native, n_actions = _batched_env(env_id, env_kwargs)
    if len(q_functions) == 0 or not all(callable(f) for f in q_functions):
        raise ValueError("q_functions must be a non-empty sequence of callables obs -> Q-values")
    episodes = _check_run(native, len(q_functions), n_episodes, seed, horizon, gamma, options)

    def checked(f: Any) -> Any:
        def q_values(obs: NDArray) -> NDArray[np.float64]:
            q = np.asarray(f(obs), dtype=np.float64)
            if q.shape != (len(obs), n_actions):
                raise ValueError(f"a Q function returned shape {q.shape} for {len(obs)} observations; "
                                 f"expected ({len(obs)}, {n_actions})")
            return q
        return q_values

    return _rollout(venv, native, _PolicyQ([checked(f) for f in q_functions], n_actions), episodes)


def _batched_env(env_id: str, env_kwargs: dict[str, Any] | None) -> tuple[gym.vector.VectorEnv, Any, int]:
    """The native vector env of one of our ids and its number of actions."""
    retain_freed_memory()  # a step's temporaries are reused, not page-faulted in again (see evaluation/memory.py)
    venv = gym.make_vec(env_id, num_envs=1, vectorization_mode="vector_entry_point", **(env_kwargs or {}))
    native = venv.unwrapped
    if not isinstance(native, (PendulumVectorEnv, BicycleVectorEnv)):
        raise ValueError(f"env_id must be one of our pendulum or bicycle ids, got {env_id!r} (the pendulum array's "
                         f"ids are evaluated with evaluate_episodes)")
    return venv, native, _front_end(venv, 1).n_actions


@dataclass(frozen=True)
class _Episodes:
    """The episodes a rollout runs: the first ``n_episodes`` of each of ``n_policies`` policies, from
    each policy's seed, of at most ``limit`` steps, returns discounted by ``gamma``, reset with ``options``."""

    n_policies: int
    n_episodes: int
    seeds: NDArray
    limit: int
    gamma: float
    options: dict[str, Any] | None


def _check_run(native: Any, n_policies: int, n_episodes: Any, seed: Any, horizon: Any,
               gamma: float, options: dict[str, Any] | None) -> _Episodes:
    """The validated episodes: per-policy seeds and the steps per episode."""
    require_int("n_episodes", n_episodes)
    seeds = np.broadcast_to(np.asarray(seed), (n_policies,)) if np.ndim(seed) == 0 else np.asarray(seed)
    if seeds.shape != (n_policies,) or seeds.dtype.kind not in "iu" or np.any(seeds < 0):
        raise ValueError(f"seed must be an integer >= 0 or {n_policies} of them (one per policy), got {seed!r}")
    limit = native.max_episode_steps if horizon is None else horizon
    if not is_int(limit) or limit < 1:
        raise ValueError(f"horizon must be an integer >= 1, got {horizon!r}")
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must be a number in [0, 1], got {gamma!r}")
    return _Episodes(n_policies, int(n_episodes), seeds, int(limit), float(gamma), options)


class _LinearQ:
    """Q(s, a) = φ(s)·w_a + b_a of P linear policies, each over its own block of rows.

    The rows of a policy stay one contiguous block (compaction keeps their order), so Q is one
    BLAS product per policy block with that policy's weights; with few episodes per policy the
    blocks are too small for that and each row is contracted with its own copy of the weights.
    """

    def __init__(self, w: NDArray, b: NDArray, basis: Basis, n_episodes: int) -> None:
        self.basis, self.b, self.n_actions = basis, b, w.shape[1]
        self.blocks = n_episodes >= _MIN_BLOCK
        self.has_bias = bool(np.any(b))
        if self.blocks:
            self.w_t = np.ascontiguousarray(w.transpose(0, 2, 1))  # (P, k, A)
        else:
            self.w_rows, self.b_rows = np.repeat(w, n_episodes, axis=0), np.repeat(b, n_episodes, axis=0)

    def __call__(self, obs: NDArray, starts: NDArray, live: NDArray) -> NDArray[np.float64]:
        phi = self.basis.features(obs)
        if not self.blocks:
            return np.einsum("rf,raf->ra", phi, self.w_rows) + self.b_rows
        q = np.empty((len(obs), self.n_actions))
        for p in live:  # per policy with live rows
            lo, hi = starts[p], starts[p + 1]
            np.matmul(phi[lo:hi], self.w_t[p], out=q[lo:hi])
            if self.has_bias:
                q[lo:hi] += self.b[p]
        return q

    def keep_rows(self, keep: NDArray) -> None:
        if not self.blocks:
            self.w_rows, self.b_rows = self.w_rows[keep], self.b_rows[keep]


class _PolicyQ:
    """Q(s, ·) of P policies given as functions of a batch of observations, one call per policy block."""

    def __init__(self, q_functions: Sequence[Any], n_actions: int) -> None:
        self.q_functions, self.n_actions = q_functions, n_actions

    def __call__(self, obs: NDArray, starts: NDArray, live: NDArray) -> NDArray[np.float64]:
        q = np.empty((len(obs), self.n_actions))
        for p in live:  # per policy with live rows
            lo, hi = starts[p], starts[p + 1]
            q[lo:hi] = self.q_functions[p](obs[lo:hi])
        return q

    def keep_rows(self, keep: NDArray) -> None:
        pass


def _rollout(venv: gym.vector.VectorEnv, native: Any, q_of: _LinearQ | _PolicyQ, episodes: _Episodes) -> EpisodeResults:
    """P·E first episodes: greedy actions of each row's own policy, stepped on the plant; finished
    rows are written out by the metrics and dropped from every per-row array."""
    n_policies, n_episodes, limit, options = episodes.n_policies, episodes.n_episodes, episodes.limit, episodes.options
    n = n_policies * n_episodes
    if options and "state" in options and np.ndim(options["state"]) == 2:
        # one start per episode index, the same for every policy
        state = np.asarray(options["state"], dtype=np.float64)
        if len(state) != n_episodes:
            raise ValueError(f"options['state'] must give one start per episode ({n_episodes}), got {state.shape}")
        options = {**options, "state": np.tile(state, (n_policies, 1))}
    streams = RowStreams(episode_keys(episodes.seeds, n_episodes))
    bicycle = isinstance(native, BicycleVectorEnv)
    plant = _plant(native, n, streams, options)
    front = _front_end(venv, n)
    # the discrete ids' plants act in physical units: the front end's actions are the applied action
    metrics = EpisodeMetrics(n, *action_range(venv), float(native.dt), episodes.gamma, initial=front.initial,
                             variables=ActionVariables.of(venv))
    # a policy's rows are the block starts[p]:starts[p + 1] (compaction keeps their order)
    starts = np.arange(n_policies + 1) * n_episodes
    live = np.arange(n_policies)  # the policies with running rows
    obs = front.observation(plant.observation())
    for t in range(limit):
        q = q_of(obs, starts, live)  # each row against its own policy, independent of the other policies' rows
        applied = front.step(q.argmax(axis=1))  # the method: np.argmax's wrapper is a measurable part of a step
        reward, terminated, crashed = plant.step(applied, streams)
        metrics.update(t, np.asarray(applied, dtype=np.float64).reshape(len(metrics.ids), -1), reward,
                       angle=plant.angle())
        done = terminated if t + 1 < limit else np.ones(len(metrics.ids), dtype=np.bool_)
        if done.any():
            keep = metrics.end(t, done, crashed, *((plant.success_step, plant.closest) if bicycle else ()))
            if len(keep) == 0:
                break
            starts = np.searchsorted(metrics.ids, np.arange(n_policies + 1) * n_episodes)
            live = np.flatnonzero(starts[1:] > starts[:-1])
            for per_row in (q_of, plant, front, streams):
                per_row.keep_rows(keep)
        obs = front.observation(plant.observation())
    return metrics.results(limit, n_policies)
