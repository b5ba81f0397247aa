"""The Gymnasium wrappers that put an action front end (:mod:`sb3_adelta.frontends.batched`) in front
of a ``Box``-action env: :class:`AdaptiveDeltaWrapper`, :class:`DiscreteActionSetWrapper` and their
vector versions, each holding its front end as ``front_end``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv, VectorWrapper
from gymnasium.vector.utils import batch_space
from numpy.typing import ArrayLike, NDArray

from sb3_adelta.control.config import AdaptiveDeltaConfig
from sb3_adelta.control.controller import AdaptiveDelta
from sb3_adelta.frontends.batched import ActionTableFrontEnd, AdaptiveDeltaFrontEnd
from sb3_adelta.frontends.symmetry import AffineMap, Mirror, observation_map, table_mirror

__all__ = [
    "AppliedActionInfo",
    "AdaptiveDeltaWrapper",
    "AdaptiveDeltaVectorWrapper",
    "DiscreteActionSetWrapper",
    "DiscreteActionSetVectorWrapper",
]

def _recorded(mirror_observation: Any) -> Any:
    """A mirror map as plain data for the env spec (JSON-able and comparable)."""
    if mirror_observation is None:
        return None
    return AffineMap.from_config(mirror_observation, "mirror_observation").config()


class _AdaptiveDeltaWrapper:
    """What the single and the vector adaptive-delta wrapper share: the controller and the mirror of an env
    (a sub-env)."""

    env: Any
    front_end: AdaptiveDeltaFrontEnd

    @property
    def controller(self) -> AdaptiveDelta:
        """The adaptive-delta controller (one row, or one per sub-env)."""
        return self.front_end.controller

    @property
    def mirror(self) -> Mirror:
        """The mirror of this env (of each sub-env; :mod:`sb3_adelta.frontends.symmetry`): the base env's, with
        A ↦ Amin + Amax − A."""
        return self.front_end.mirror(self.env)


class AdaptiveDeltaWrapper(_AdaptiveDeltaWrapper, gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Control any ``Box``-action env with binary increase/decrease decisions per variable.

    The action space becomes ``Discrete(2**n)`` (joint decision index, bits most significant
    first, bit 1 = increase) or ``MultiBinary(n)``. The observation is the base observation
    followed by the current A (and Δ, e_prev when ``observe`` names them). ``info["action"]``
    holds the continuous action passed to the base env, ``info["delta"]`` the Δ per variable.

    >>> import gymnasium as gym
    >>> from sb3_adelta import AdaptiveDeltaWrapper
    >>> env = AdaptiveDeltaWrapper(gym.make("Pendulum-v1"), resolution=256)
    >>> env.action_space, env.observation_space.shape
    (Discrete(2), (4,))

    :param env: env with a ``Box`` action space and a flat ``Box`` observation space.
    :param config: the controller's settings (:class:`~sb3_adelta.control.config.AdaptiveDeltaConfig`:
        resolution, K, Δ bounds, what to observe, the decision space, the variants of Fig. 4.4); None:
        Fig. 4.4's defaults.
    :param mirror_observation: the mirror map of the base env's observations, for an env that
        declares none (a list of ±1 signs, or ``{"sign", "index", "offset"}``, see
        :class:`~sb3_adelta.frontends.symmetry.AffineMap`); every action variable then reflects. Our envs
        declare theirs, and :attr:`mirror` derives the wrapped env's.
    :param settings: settings by name, overriding ``config`` (``AdaptiveDeltaWrapper(env, K=1.5)``).
    """

    def __init__(
        self,
        env: gym.Env,
        config: AdaptiveDeltaConfig | None = None,
        mirror_observation: Any = None,
        **settings: Any,
    ) -> None:
        config = AdaptiveDeltaConfig.make(config, **settings)
        # the env spec records plain data (JSON-able and comparable), from which the wrapper is made again
        gym.utils.RecordConstructorArgs.__init__(self, **config.kwargs(),
                                                 mirror_observation=_recorded(mirror_observation))
        gym.Wrapper.__init__(self, env)
        self.front_end = AdaptiveDeltaFrontEnd(env.action_space, env.observation_space, config, mirror_observation)
        self.action_space = self.front_end.action_space
        self.observation_space = self.front_end.observation_space

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[NDArray, dict]:
        obs, info = self.env.reset(seed=seed, options=options)
        self.controller.reset(1)
        return self._observe(obs), {**info, **self._info(self.front_end.base_action())}

    def step(self, action: Any) -> tuple[NDArray, Any, bool, bool, dict]:
        # the one-row path in Python numbers: numpy's per-call cost would dominate a single env's step
        front_end = self.front_end
        base_action = front_end.step_row(action)
        obs, reward, terminated, truncated, info = self.env.step(base_action)
        observation, info["delta"] = front_end.observe_row(obs)
        info["action"] = base_action  # in place, as gymnasium's own wrappers add their keys
        return observation, reward, terminated, truncated, info

    def _observe(self, obs: NDArray) -> NDArray:
        return self.front_end.observation_row(obs)

    def _info(self, base_action: NDArray) -> dict[str, NDArray]:
        return {k: v[0] for k, v in self.front_end.info(base_action).items()}


class AdaptiveDeltaVectorWrapper(_AdaptiveDeltaWrapper, VectorWrapper):
    """:class:`AdaptiveDeltaWrapper` for a vector env: one controller row per sub-env.

    Supports next-step autoreset (a row's controller restarts on the step its env resets) and
    disabled autoreset (``reset(options={"reset_mask": mask})`` restarts the masked rows).
    ``info["action"]`` and ``info["delta"]`` hold the batch of applied actions and Δ.
    Takes the same parameters as :class:`AdaptiveDeltaWrapper`.
    """

    def __init__(
        self,
        env: VectorEnv,
        config: AdaptiveDeltaConfig | None = None,
        mirror_observation: Any = None,
        **settings: Any,
    ) -> None:
        super().__init__(env)
        self._autoreset = env.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP)
        if self._autoreset not in (AutoresetMode.NEXT_STEP, AutoresetMode.DISABLED):
            raise ValueError(
                f"AdaptiveDeltaVectorWrapper supports autoreset_mode NEXT_STEP or DISABLED, got {self._autoreset}"
            )
        self.front_end = AdaptiveDeltaFrontEnd(env.single_action_space, env.single_observation_space,
                                               AdaptiveDeltaConfig.make(config, **settings), mirror_observation)
        self.controller.reset(self.num_envs)
        self.single_action_space = self.front_end.action_space
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.single_observation_space = self.front_end.observation_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._prev_done = np.zeros(self.num_envs, dtype=np.bool_)
        self._all = np.ones(self.num_envs, dtype=np.bool_)

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray, dict]:
        mask = None if options is None else options.get("reset_mask")  # read first: envs may pop it
        obs, info = self.env.reset(seed=seed, options=options)
        if mask is None:
            self.controller.reset(self.num_envs)
            self._prev_done[:] = False
        else:
            mask = np.asarray(mask, dtype=np.bool_)
            self.controller.reset_rows(mask)
            self._prev_done[mask] = False
        return self.front_end.observation(obs), self._info(self.front_end.base_action(), info)

    def step(self, actions: Any) -> tuple[NDArray, NDArray, NDArray, NDArray, dict]:
        front_end = self.front_end
        base_actions = front_end.step(actions)
        obs, rewards, terminations, truncations, info = self.env.step(base_actions)
        if self._autoreset == AutoresetMode.NEXT_STEP:
            resetting = self._prev_done.nonzero()[0]  # few per step: indices, not a mask
            if len(resetting):  # these rows were reset by the env this step (their action was ignored)
                front_end.reset_rows(resetting, validate=False)
        self._prev_done = np.logical_or(terminations, truncations)
        return front_end.observation(obs), rewards, terminations, truncations, self._info(base_actions, info)

    def _info(self, base_actions: NDArray, info: dict | None = None) -> dict[str, NDArray]:
        """The env's ``info`` (None: none) with the front end's entries and their ``_`` masks (all set)."""
        ours = self.front_end.info(base_actions)
        merged = {**info, **ours} if info else ours  # ours is a new dict: it may take the masks
        for key in tuple(ours):
            merged["_" + key] = self._all.copy()
        return merged


class _ActionTableWrapper:
    """What the single and the vector k-action wrapper share: the table and the mirror of an env (a sub-env)."""

    env: Any
    front_end: ActionTableFrontEnd
    _mirror_observation: AffineMap | None

    @property
    def table(self) -> NDArray:
        """The k actions, shape ``(k, *action shape of the base env)``."""
        return self.front_end.table

    @property
    def mirror(self) -> Mirror:
        """The mirror of this env (of each sub-env): the base env's observation map and the table's
        action permutation."""
        vector = isinstance(self, VectorWrapper)
        observation_space = self.single_observation_space if vector else self.observation_space  # type: ignore[attr-defined]
        return table_mirror(self.env, self._mirror_observation, self.table, observation_space,
                             self.front_end.action_space)


class DiscreteActionSetWrapper(_ActionTableWrapper, gym.ActionWrapper, gym.utils.RecordConstructorArgs):
    """A ``Discrete(k)`` front end choosing among k fixed continuous actions (a lookup table).

    The k-action baselines (the pendulum's −F, 0, +F; LSPI's 5 bicycle actions) are sets of
    given actions, often not a uniform grid, so this is a table rather than gymnasium's
    ``DiscretizeAction`` (which uses bin centres of a uniform grid).

    ``info["action"]`` holds the continuous action the base env was given.

    :param env: env with a ``Box`` action space.
    :param actions: array of shape ``(k, *env.action_space.shape)``, every row inside the box.
    :param mirror_observation: as for :class:`AdaptiveDeltaWrapper`, for a base env that declares no mirror.
    """

    def __init__(self, env: gym.Env, actions: ArrayLike, mirror_observation: Any = None) -> None:
        # recorded as nested lists so the env spec stays comparable and JSON-serialisable
        gym.utils.RecordConstructorArgs.__init__(
            self, actions=np.asarray(actions).tolist(), mirror_observation=_recorded(mirror_observation)
        )
        gym.ActionWrapper.__init__(self, env)
        self.front_end = ActionTableFrontEnd(env.action_space, actions)
        self.action_space = self.front_end.action_space
        self._mirror_observation = observation_map(mirror_observation, env.observation_space)

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict]:
        applied = self.front_end.step(action)[0]  # a new array, not a view of the table
        obs, reward, terminated, truncated, info = self.env.step(applied)
        return obs, reward, terminated, truncated, {**info, "action": applied}

    def action(self, action: Any) -> NDArray:
        return self.front_end.step(action)[0]


class DiscreteActionSetVectorWrapper(_ActionTableWrapper, VectorWrapper):
    """:class:`DiscreteActionSetWrapper` for a vector env (one table lookup per step)."""

    def __init__(self, env: VectorEnv, actions: ArrayLike, mirror_observation: Any = None) -> None:
        super().__init__(env)
        self.front_end = ActionTableFrontEnd(env.single_action_space, actions, self.num_envs)
        self.single_action_space = self.front_end.action_space
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._all = np.ones(self.num_envs, dtype=np.bool_)
        self._mirror_observation = observation_map(mirror_observation, env.single_observation_space)

    def step(self, actions: Any) -> tuple[NDArray, NDArray, NDArray, NDArray, dict]:
        applied = self.front_end.step(actions)
        obs, rewards, terminations, truncations, info = self.env.step(applied)
        return obs, rewards, terminations, truncations, {**info, "action": applied, "_action": self._all.copy()}


class AppliedActionInfo(gym.Wrapper):
    """Reports the Box action a base env is given as ``info["action"]`` (a float64 copy), so that an evaluation
    measures the applied action under any discrete front end wrapped around it (gymnasium's ``DiscretizeAction``
    included, which reports none). Wrap the base env itself, inside the front end."""

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, {**info, "action": np.array(action, dtype=np.float64)}
