"""Mirror symmetry of a control problem: an involution of observations and actions that maps every
transition to a transition.

The cart-pole and the bicycle are mirror-symmetric: if (s, a) leads to (s', r, terminated), then
(m(s), m(a)) leads to (m(s'), r, terminated). A learner that fits on each sample set *plus its mirror
image* sees both sides of the plant equally often and cannot learn a lean that the plant does not
have; on a symmetric basis its greedy policy is then exactly antisymmetric, π(m(s)) = m(π(s)).

A :class:`Mirror` is two maps:

- on observations, a signed permutation with an offset, ``x ↦ offset + sign · x[index]``
  (:class:`AffineMap`); the pendulum's is (θ, θ̇) ↦ (−θ, −θ̇);
- on actions, a permutation of the indices of a ``Discrete`` space (``a ↦ permutation[a]``), an
  :class:`AffineMap` for ``Box`` and ``MultiBinary`` actions (the pendulum's force: F ↦ −F; a reflected
  variable's bit b ↦ 1 − b), or for ``MultiDiscrete`` actions a permutation of each variable's choices
  (``a_j ↦ permutations[j][a_j]``: a reflected variable's k bins i ↦ k − 1 − i).

Both must be involutions (m(m(x)) = x) that map the spaces onto themselves; a map that is not is
refused with a ``ValueError``. Mirrors are plain data (:meth:`Mirror.config`), so learners save them in
their model files and YAML files can spell them out.

Where a mirror comes from (:func:`mirror_of`): the base environments declare theirs in
``metadata["mirror"]`` (in :meth:`Mirror.config`'s format), and the action front ends derive their
own from it: the adaptive-delta wrapper reflects each action level A to Amin + Amax − A (and flips
the decisions), the k-action wrapper permutes its table, and gymnasium's ``DiscretizeAction`` reverses a
reflected variable's bins. Only numpy and gymnasium are imported here.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike, NDArray

__all__ = ["AffineMap", "Mirror", "base_mirror", "concatenate", "discretized_mirror", "mirror_of", "observation_map",
           "reflection", "requested_mirror", "table_mirror"]


def _vector(name: str, values: Any, size: int | None = None) -> NDArray[np.float64]:
    try:
        x = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a list of numbers, got {values!r}") from None
    if x.ndim != 1 or len(x) == 0 or (size is not None and len(x) != size):
        expected = f"{size} numbers" if size is not None else "a non-empty list of numbers"
        raise ValueError(f"{name} must be {expected}, got {values!r}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} must be finite, got {values!r}")
    return x


def _permutation(name: str, values: Any, size: int | None = None) -> NDArray[np.int64]:
    x = np.asarray(values)
    if x.ndim != 1 or len(x) == 0 or x.dtype.kind not in "iu" or (size is not None and len(x) != size):
        expected = f"{size} integers" if size is not None else "a non-empty list of integers"
        raise ValueError(f"{name} must be a permutation: {expected}, got {values!r}")
    x = x.astype(np.int64)
    if not np.array_equal(np.sort(x), np.arange(len(x))):
        raise ValueError(f"{name} must be a permutation of 0..{len(x) - 1} (each index once), got {values!r}")
    if not np.array_equal(x[x], np.arange(len(x))):
        raise ValueError(f"{name} must be an involution (applying it twice gives the identity), got {x.tolist()}")
    return x


def _permutations(values: Any) -> tuple[NDArray[np.int64], ...]:
    if isinstance(values, (str, bytes)) or not hasattr(values, "__len__") or len(values) == 0:
        raise ValueError(f"action_permutations must be a non-empty list of permutations, one per variable, got "
                         f"{values!r}")
    return tuple(_permutation(f"action_permutations[{j}]", p) for j, p in enumerate(values))


class AffineMap:
    """``x ↦ offset + sign · x[index]`` on the last axis: a signed permutation with an offset.

    :param sign: +1 (keep) or −1 (reflect) per entry.
    :param index: which entry each output entry takes (default: the identity).
    :param offset: added after the sign (default 0); a reflection of [lo, hi] has offset lo + hi.
    :raises ValueError: if the entries have different lengths, a sign is not ±1, ``index`` is not a
        permutation, or the map is not an involution (m(m(x)) ≠ x).
    """

    def __init__(self, sign: ArrayLike, index: ArrayLike | None = None, offset: ArrayLike | None = None) -> None:
        self.sign = _vector("sign", sign)
        n = len(self.sign)
        if not np.all(np.abs(self.sign) == 1.0):
            raise ValueError(f"sign must hold only +1 or -1, got {self.sign.tolist()}")
        self.index = np.arange(n) if index is None else _permutation("index", index, n)
        self.offset = np.zeros(n) if offset is None else _vector("offset", offset, n)
        # m(m(x))_i = offset_i + sign_i·offset_j + sign_i·sign_j·x_i with j = index_i
        j = self.index
        if not (np.all(self.sign * self.sign[j] == 1.0) and np.allclose(self.offset + self.sign * self.offset[j], 0.0)):
            raise ValueError(f"the map x -> offset + sign * x[index] must be an involution: got sign "
                             f"{self.sign.tolist()}, index {j.tolist()}, offset {self.offset.tolist()}")
        self._plain = np.array_equal(j, np.arange(n)) and not self.offset.any()

    @property
    def size(self) -> int:
        return len(self.sign)

    def __call__(self, x: ArrayLike) -> NDArray:
        """The map applied to the last axis of ``x`` (floats keep their dtype; −x is exact)."""
        a = np.asarray(x)
        if a.shape[-1:] != (self.size,):
            raise ValueError(f"expected arrays whose last axis has {self.size} entries, got shape {a.shape}")
        dtype = a.dtype if a.dtype.kind == "f" else np.float64
        if self._plain:  # the common case, a pure sign flip: one multiply, exact in any float dtype
            return (a * self.sign.astype(dtype)).astype(dtype, copy=False)
        return (self.offset + self.sign * a[..., self.index]).astype(dtype, copy=False)

    def maps_box(self, low: NDArray, high: NDArray) -> bool:
        """True if the map sends the box [low, high] onto itself."""
        lo, hi = self(np.asarray(low, np.float64)), self(np.asarray(high, np.float64))
        new_low, new_high = np.minimum(lo, hi), np.maximum(lo, hi)
        close = lambda a, b: np.all((a == b) | np.isclose(a, b, rtol=1e-6, atol=0.0))  # noqa: E731
        return bool(close(new_low, np.asarray(low, np.float64)) and close(new_high, np.asarray(high, np.float64)))

    def config(self) -> dict[str, list]:
        out: dict[str, list] = {"sign": self.sign.tolist()}
        if not np.array_equal(self.index, np.arange(self.size)):
            out["index"] = self.index.tolist()
        if self.offset.any():
            out["offset"] = self.offset.tolist()
        return out

    @classmethod
    def from_config(cls, config: Any, name: str = "map") -> AffineMap:
        if isinstance(config, AffineMap):
            return config
        if isinstance(config, dict):
            unknown = set(config) - {"sign", "index", "offset"}
            if unknown or "sign" not in config:
                raise ValueError(f"{name} must be a dict with 'sign' (and optionally 'index', 'offset'), "
                                 f"got {config!r}")
            return cls(config["sign"], config.get("index"), config.get("offset"))
        if isinstance(config, (list, tuple, np.ndarray)):
            return cls(config)  # a bare sign vector
        raise ValueError(f"{name} must be a dict with 'sign', 'index', 'offset' or a list of signs, got {config!r}")

    def __eq__(self, other: object) -> bool:
        return isinstance(other, AffineMap) and self.config() == other.config()

    def __repr__(self) -> str:
        return f"AffineMap({self.config()})"


def reflection(low: ArrayLike, high: ArrayLike) -> AffineMap:
    """Every entry reflected within its bounds, x ↦ low + high − x (Amin + Amax − A)."""
    low_arr, high_arr = np.asarray(low, np.float64).reshape(-1), np.asarray(high, np.float64).reshape(-1)
    return AffineMap(-np.ones(len(low_arr)), offset=low_arr + high_arr)


class Mirror:
    """An involution of observations and actions under which the plant's transitions are invariant.

    :param observation: an :class:`AffineMap`, its config dict, or a list of signs.
    :param action: for ``Box`` / ``MultiBinary`` actions an :class:`AffineMap` (or its config); for
        ``Discrete`` actions a dict ``{"permutation": [...]}`` or pass ``action_permutation``; for
        ``MultiDiscrete`` actions a dict ``{"permutations": [[...], ...]}`` or pass ``action_permutations``.
    :param action_permutation: the mirrored index of each discrete action.
    :param action_permutations: per action variable of a ``MultiDiscrete`` space, the mirrored index of each
        of its choices (each an involution).
    """

    def __init__(self, observation: Any, action: Any = None, action_permutation: Sequence[int] | None = None,
                 action_permutations: Sequence[Sequence[int]] | None = None) -> None:
        self.observation = AffineMap.from_config(observation, "observation")
        for key in ("permutation", "permutations"):
            if isinstance(action, dict) and key in action:
                if set(action) != {key} or action_permutation is not None or action_permutations is not None:
                    raise ValueError(f"action must be {{'permutation': [...]}}, {{'permutations': [[...], ...]}} or "
                                     f"an affine map, got {action!r}")
                if key == "permutation":
                    action_permutation, action = action["permutation"], None
                else:
                    action_permutations, action = action["permutations"], None
        if sum(x is not None for x in (action, action_permutation, action_permutations)) != 1:
            raise ValueError("give exactly one of action (an affine map, for Box or MultiBinary actions), "
                             "action_permutation (for Discrete actions) or action_permutations (for MultiDiscrete "
                             "actions)")
        self.action_map = None if action is None else AffineMap.from_config(action, "action")
        self.action_permutation = (None if action_permutation is None
                                   else _permutation("action_permutation", action_permutation))
        self.action_permutations = None if action_permutations is None else _permutations(action_permutations)
        if self.action_permutations is not None:  # padded to (n, max k): one fancy index maps a batch
            k = max(len(p) for p in self.action_permutations)
            self._choice_table = np.stack([np.pad(p, (0, k - len(p))) for p in self.action_permutations])

    # ------------------------------------------------------------------ applying
    def observations(self, obs: ArrayLike) -> NDArray:
        """m(s) for one observation or a batch (last axis = observation entries)."""
        return self.observation(obs)

    def actions(self, actions: ArrayLike) -> NDArray:
        """m(a) for one action or a batch: discrete indices of any shape, or Box / MultiBinary / MultiDiscrete
        rows."""
        if self.action_permutations is not None:
            a = np.asarray(actions)
            nvec = np.array([len(p) for p in self.action_permutations])
            bad = a.dtype.kind not in "iu" or a.shape[-1:] != nvec.shape
            if bad or (a.size and (np.any(a < 0) or np.any(a >= nvec))):
                raise ValueError(f"MultiDiscrete actions must be rows of {len(nvec)} integers, entry j in "
                                 f"[0, {nvec.tolist()}[j]), got {a!r}")
            return self._choice_table[np.arange(len(nvec)), a].astype(a.dtype, copy=False)
        if self.action_permutation is None:
            a = np.asarray(actions)
            out = self.action_map(a)  # type: ignore[misc]
            return out.astype(a.dtype) if a.dtype.kind in "iub" else out
        a = np.asarray(actions)
        n = len(self.action_permutation)
        if a.dtype.kind not in "iu" or (a.size and (a.min() < 0 or a.max() >= n)):
            raise ValueError(f"discrete actions must be integers in [0, {n}), got {a!r}")
        return self.action_permutation[a].astype(a.dtype, copy=False)

    # ------------------------------------------------------------------ checking
    def check(self, observation_space: gym.Space, action_space: gym.Space) -> Mirror:
        """Raise ``ValueError`` unless this mirror fits the spaces and maps each onto itself."""
        if not isinstance(observation_space, spaces.Box) or len(observation_space.shape) != 1:
            raise ValueError(f"a mirror needs a flat Box observation space, got {observation_space}")
        d = observation_space.shape[0]
        if self.observation.size != d:
            raise ValueError(f"the observation map has {self.observation.size} entries, the observations have {d}")
        if not self.observation.maps_box(observation_space.low, observation_space.high):
            raise ValueError(f"the observation map {self.observation.config()} does not map the observation space "
                             f"{observation_space} onto itself")
        if isinstance(action_space, spaces.Discrete):
            if self.action_permutation is None or len(self.action_permutation) != action_space.n:
                raise ValueError(f"a Discrete({action_space.n}) action space needs an action permutation of "
                                 f"{action_space.n} indices, got {self._action_config()}")
        elif isinstance(action_space, spaces.MultiDiscrete):
            nvec = action_space.nvec
            sizes = None if self.action_permutations is None else [len(p) for p in self.action_permutations]
            if nvec.ndim != 1 or np.any(action_space.start != 0):
                raise ValueError(f"mirrors support MultiDiscrete action spaces with a flat nvec and start 0, got "
                                 f"{action_space}")
            if sizes != nvec.tolist():
                raise ValueError(f"a MultiDiscrete({nvec.tolist()}) action space needs one permutation per variable "
                                 f"of {nvec.tolist()} choices, got {self._action_config()}")
        elif isinstance(action_space, (spaces.Box, spaces.MultiBinary)):
            if self.action_map is None:
                raise ValueError(f"a {type(action_space).__name__} action space needs an affine action map, "
                                 f"got {self._action_config()}")
            low, high = ((action_space.low, action_space.high) if isinstance(action_space, spaces.Box)
                         else (np.zeros(action_space.n), np.ones(action_space.n)))
            size = int(np.prod(np.shape(low)))
            if self.action_map.size != size or not self.action_map.maps_box(np.ravel(low), np.ravel(high)):
                raise ValueError(f"the action map {self.action_map.config()} does not map the action space "
                                 f"{action_space} onto itself")
        else:
            raise ValueError(f"mirrors support Discrete, Box, MultiBinary and MultiDiscrete action spaces, got "
                             f"{action_space}")
        return self

    # ------------------------------------------------------------------ plain data
    def _action_config(self) -> dict[str, Any]:
        if self.action_permutations is not None:
            return {"permutations": [p.tolist() for p in self.action_permutations]}
        if self.action_permutation is not None:
            return {"permutation": self.action_permutation.tolist()}
        return self.action_map.config()  # type: ignore[union-attr]

    def config(self) -> dict[str, Any]:
        """JSON-able description; :meth:`from_config` rebuilds the mirror."""
        return {"observation": self.observation.config(), "action": self._action_config()}

    @classmethod
    def from_config(cls, config: Any) -> Mirror:
        if isinstance(config, Mirror):
            return config
        if not isinstance(config, dict) or set(config) != {"observation", "action"}:
            raise ValueError(f"a mirror config must be a dict with 'observation' and 'action', got {config!r}")
        return cls(config["observation"], config["action"])

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Mirror) and self.config() == other.config()

    def __repr__(self) -> str:
        return f"Mirror({self.config()})"


def mirror_of(env: Any) -> Mirror:
    """The mirror of an env (or of a registered env id): what its action front end or base env declares.

    Works on gymnasium envs and vector envs, through wrappers that keep the spaces (TimeLimit,
    Monitor, ...), and on SB3's ``DummyVecEnv``. A wrapper that changes the spaces without declaring a
    mirror of its own hides the base env's, so it is refused rather than guessed through.

    :raises ValueError: if nothing on the way declares a mirror (for another env, give
        ``AdaptiveDeltaWrapper`` its ``mirror_observation`` or build a :class:`Mirror`).
    """
    if isinstance(env, str):
        made = gym.make(env)
        try:
            return mirror_of(made)
        finally:
            made.close()
    if not isinstance(env, (gym.Env, gym.vector.VectorEnv)) and hasattr(env, "envs"):
        env = env.envs[0]  # SB3's DummyVecEnv: every sub-env is the same env
    node = env
    while True:
        if isinstance(getattr(type(node), "mirror", None), property):
            return node.mirror
        if isinstance(node, gym.wrappers.DiscretizeAction):
            return discretized_mirror(mirror_of(node.env), node)
        inner = getattr(node, "env", None)
        if isinstance(node, (gym.Wrapper, gym.vector.VectorWrapper)) and inner is not None:
            if _spaces(node) != _spaces(inner):
                raise ValueError(f"cannot carry the mirror of {inner} through {type(node).__name__}: the wrapper "
                                 "changes the spaces and declares no mirror of its own")
            node = inner
            continue
        declared = getattr(node, "metadata", {}).get("mirror")
        if declared is None:
            raise ValueError(f"{node} declares no mirror (metadata['mirror']); wrap it in AdaptiveDeltaWrapper("
                             "env, mirror_observation=...) or pass a sb3_adelta.frontends.symmetry.Mirror")
        observation_space, action_space = _spaces(node)
        return Mirror.from_config(declared).check(observation_space, action_space)


def discretized_mirror(base: Mirror, env: gym.wrappers.DiscretizeAction) -> Mirror:
    """The mirror of gymnasium's ``DiscretizeAction`` over an env whose mirror is ``base``: the bins of a
    variable are symmetric in its bounds, so a reflected variable's k bins map i ↦ k − 1 − i and a kept
    one's stay; as a permutation per variable (``multidiscrete=True``) or of the flat index.

    :raises ValueError: if ``base`` maps the Box action with anything but a sign per variable (a swap of
        variables or an offset that is not a reflection within the bounds).
    """
    act = base.action_map
    if act is None or not np.array_equal(act.index, np.arange(act.size)):
        raise ValueError(f"DiscretizeAction's mirror needs the base env's mirror to reflect or keep each action "
                         f"variable in place, got {base}")
    reflected = act.sign < 0
    if not np.allclose(act.offset, np.where(reflected, env.low + env.high, 0.0)):
        raise ValueError(f"DiscretizeAction's mirror needs each reflected variable mirrored within its bounds "
                         f"(offset low + high), got {base}")
    bins = [np.arange(k)[::-1] if r else np.arange(k) for k, r in zip(env.bins.tolist(), reflected, strict=True)]
    if env.multidiscrete:
        mirror = Mirror(base.observation, action_permutations=bins)
    else:  # the flat index is row-major over the variables' bins, as the wrapper unflattens it
        grids = np.unravel_index(np.arange(int(np.prod(env.bins))), tuple(env.bins.tolist()))
        images = tuple(b[g] for b, g in zip(bins, grids, strict=True))
        mirror = Mirror(base.observation, action_permutation=np.ravel_multi_index(images, tuple(env.bins.tolist())))
    return mirror.check(env.observation_space, env.action_space)


def requested_mirror(symmetry: Any, env: Any = None) -> Mirror | None:
    """What a learner's ``symmetry=`` asks for: None or False, none; True or ``"mirror"``, the mirror
    ``env`` declares (:func:`mirror_of`); a :class:`Mirror` or its config dict, that mirror."""
    if symmetry is None or symmetry is False:
        return None
    if symmetry is True or (isinstance(symmetry, str) and symmetry == "mirror"):
        if env is None:
            raise ValueError("symmetry='mirror' uses the mirror the env declares; without an env pass a "
                             "sb3_adelta.frontends.symmetry.Mirror or its config dict")
        return mirror_of(env)
    if isinstance(symmetry, (dict, Mirror)):
        return Mirror.from_config(symmetry)
    raise ValueError(f"symmetry must be None, False, True, 'mirror', a Mirror or a mirror config dict, "
                     f"got {symmetry!r}")


def _spaces(env: Any) -> tuple[gym.Space, gym.Space]:
    """The (single-row) observation and action spaces of an env or vector env."""
    if isinstance(env, gym.vector.VectorEnv):
        return env.single_observation_space, env.single_action_space
    return env.observation_space, env.action_space


def observation_map(mirror_observation: Any, observation_space: gym.Space) -> AffineMap | None:
    """A user's map of the base env's observations (a list of signs or an AffineMap config), checked."""
    if mirror_observation is None:
        return None
    obs_map = AffineMap.from_config(mirror_observation, "mirror_observation")
    if obs_map.size != observation_space.shape[0]:
        raise ValueError(f"mirror_observation has {obs_map.size} entries, the base observations have "
                         f"{observation_space.shape[0]}")
    return obs_map


def base_mirror(base_env: Any, obs_map: AffineMap | None) -> Mirror:
    """The base env's own mirror, or the user's observation map with every action variable reflected."""
    if obs_map is None:
        return mirror_of(base_env)
    observation_space, action_space = _spaces(base_env)
    return Mirror(obs_map, reflection(action_space.low, action_space.high)).check(observation_space, action_space)


def concatenate(maps: Sequence[AffineMap]) -> AffineMap:
    """Maps of consecutive blocks of entries as one map of the whole vector."""
    starts = np.cumsum([0] + [m.size for m in maps[:-1]])
    return AffineMap(np.concatenate([m.sign for m in maps]),
                     np.concatenate([m.index + s for m, s in zip(maps, starts, strict=True)]),
                     np.concatenate([m.offset for m in maps]))


def table_mirror(base_env: Any, obs_map: AffineMap | None, table: NDArray, observation_space: gym.Space,
                 action_space: gym.Space) -> Mirror:
    """A k-action env's mirror: the base env's observation map, and the permutation of the table under
    the base env's action map (the table must be closed under it)."""
    base = base_mirror(base_env, obs_map)
    if base.action_map is None:
        raise ValueError(f"the base env's mirror must map its Box action, got {base}")
    flat = table.reshape(len(table), -1).astype(np.float64)
    mirrored = base.action_map(flat)
    match = np.all(np.isclose(mirrored[:, None, :], flat[None, :, :], rtol=1e-6, atol=1e-12), axis=2)  # (k, k)
    if not np.all(match.sum(axis=1) == 1):
        missing = [flat[i].tolist() for i in np.flatnonzero(match.sum(axis=1) != 1)]
        raise ValueError(f"the action table is not closed under the mirror: the mirror images of {missing} are "
                         "not (uniquely) in the table")
    return Mirror(base.observation, action_permutation=np.argmax(match, axis=1)).check(observation_space, action_space)
