"""Export a learned controller as dependency-free C99: the features, the greedy decision and the
adaptive-delta controller of Fig. 4.4 in one ``step(observation) → action`` call.

:func:`export_c` writes ``NAME.h`` and ``NAME.c`` for a linear-Q model (LSPI, linear FQI, either of them
``decoupled``, SB3 DQN with :class:`~sb3_adelta.learners.dqn_linear.LinearDQNPolicy`) on an adaptive-delta env
(a registered id or any env behind :class:`~sb3_adelta.frontends.wrappers.AdaptiveDeltaWrapper`). The C code
keeps all state in a struct the caller owns, allocates nothing and includes only ``<stdint.h>`` (and
``<math.h>`` for ``expf``). A decoupled Q decides each bit of the index with its own head (n sums, not
2^n − 1), and each bit is its variable's increase/decrease::

    NAME_state s;
    NAME_reset(&s);                  /* A = A0, Δ = Δ0, e_prev = 0 */
    for (;;) {
        read_sensors(obs);           /* the plant's observation, as the env gives it */
        NAME_step(&s, obs, action);  /* decide, step the controller, A in physical units */
        actuate(action);
    }

The ``float32`` build (:mod:`sb3_adelta.export.float32`) computes the features with ``expf`` and float
weights, as the Python policy computes them in float64 (their decisions differ only where two Q-values
are within float32 rounding); the ``fixed`` build (:mod:`sb3_adelta.export.fixedpoint`) uses int32 Q
formats and no floating point. The controller runs the integer path of thesis §4.3
(:func:`~sb3_adelta.export.csource.controller_core`): a level index and the exponent of Δ per variable,
shifts and adds only, so its levels, Δ and e_prev are those of
:class:`~sb3_adelta.control.controller.AdaptiveDelta` bit for bit; in float32, A is computed from the level
in double and rounded to float, the value the Python env puts in the observation. A skewed grid is a
table of A per level; factors that are not powers of two take the float path (float32 only), in double,
in the Python controller's order of operations.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from sb3_adelta.export.csource import (
    MAX_SKEW_TABLE,
    ExportedC,
    ExportSpec,
    check_controller,
    check_name,
    check_weights,
    head_weights,
    level_type,
    skewed_actions,
)
from sb3_adelta.export.fixedpoint import check_fixed, fixed_formats, fixed_header, fixed_operations, fixed_source
from sb3_adelta.export.float32 import float32_header, float32_operations, float32_source
from sb3_adelta.files import write_atomic

__all__ = ["EXPORT_ALGOS", "NUMERIC_BUILDS", "ExportedC", "export_c"]

NUMERIC_BUILDS = ("float32", "fixed")
EXPORT_ALGOS = ("lspi", "fqi", "dqn")  # the CLI's learners with a linear Q (DQN: LinearDQNPolicy, net_arch=[])


def export_c(model: Any, env: Any, out_dir: str | Path, name: str = "adelta",
             numeric: str = "float32", verify: bool = False) -> ExportedC:
    """Write ``out_dir/NAME.h`` and ``out_dir/NAME.c`` for ``model``'s greedy policy on ``env``.

    :param model: a linear-Q model or policy (:func:`sb3_adelta.evaluation.rollout.linear_weights` reads it).
    :param env: the env it was trained on (its adaptive-delta front end gives the controller).
    :param name: the prefix of every C symbol and the files' stem: a C identifier of at most 24 characters
        that starts with a letter, has no ``__`` and is not a standard header's name (``math``, ``stdint``, ...).
    :param numeric: ``"float32"`` or ``"fixed"`` (int32 Q formats, no floating point:
        :mod:`sb3_adelta.export.fixedpoint`).
    :param verify: compile the files and compare them with the Python policy
        (:func:`sb3_adelta.export.verify.verify_export`; ``env`` must come from ``gym.make`` of an sb3-adelta
        id): the result is the returned ``verification``, and a check that fails raises
        :class:`~sb3_adelta.export.verify.VerificationError` (the files stay, for a look at them).
    """
    from sb3_adelta.evaluation.rollout import linear_weights

    check_name(name)
    if numeric not in NUMERIC_BUILDS:
        raise ValueError(f"numeric must be one of {NUMERIC_BUILDS}, got {numeric!r}")
    front = _front_end(env)
    if not isinstance(verify, bool):
        raise TypeError(f"verify must be True or False, got {verify!r}")
    env_id, env_kwargs = _made_from(env, front) if verify else (None, None)
    if numeric == "fixed" and not front.controller.integer_path:
        raise ValueError("the fixed-point build runs the controller's integer path (thesis §4.3): it needs "
                         "power-of-two K_up and K_down, power-of-two delta_min, delta_max and initial_delta, integer "
                         f"magnitudes and an initial_action on the grid; this controller is {front.controller!r} "
                         "(the float32 build takes it)")
    basis, weights, bias = linear_weights(model)
    n_actions = int(front.action_space.n)
    if weights.shape[0] != n_actions:
        raise ValueError(f"the model has {weights.shape[0]} actions, the env's front end {n_actions}")
    plant_dim = front.observation_space.shape[0] - len(front.observe) * front.n_vars
    if basis.obs_dim != front.observation_space.shape[0]:
        raise ValueError(f"the model's basis reads {basis.obs_dim} observation entries, the env gives "
                         f"{front.observation_space.shape[0]}")
    if not (np.all(np.isfinite(weights)) and np.all(np.isfinite(bias))):
        raise ValueError("the model's weights must be finite to be exported")
    heads = head_weights(model)  # a decoupled Q: each head decides its bit of the index on its own
    if heads is not None and not np.all(np.isfinite(heads)):
        raise ValueError("the model's weights must be finite to be exported")
    spec = ExportSpec(name, plant_dim, front, basis, weights, bias, heads)
    check_weights(spec)
    check_controller(spec)
    # every text is generated before anything is written: a refusal leaves the folder as it was
    if numeric == "fixed":
        check_fixed(spec)
        formats = fixed_formats(spec)
        texts = fixed_header(spec, formats), fixed_source(spec, formats)
        operations = fixed_operations(spec)
    else:
        formats = None
        texts = float32_header(spec), float32_source(spec)
        operations = float32_operations(spec)
    out = Path(out_dir)
    header, source = out / f"{name}.h", out / f"{name}.c"
    write_atomic(header, texts[0])  # a symlink at either name is replaced, its target left alone
    write_atomic(source, texts[1])
    exported = ExportedC(header, source, name, plant_dim, front.n_vars, n_actions,
                         32 if "32" in level_type(spec) else 64, operations, numeric, formats,
                         front.controller.integer_path, front.controller.resolution)
    if verify:
        from sb3_adelta.export.verify import verify_export

        exported = dataclasses.replace(exported, verification=verify_export(model, env_id, env_kwargs, exported))
        exported.verification.check()
    return exported


def _made_from(env: Any, front: Any) -> tuple[str, dict[str, Any]]:
    """The sb3-adelta id and kwargs ``env`` was made from, which the verification makes its plants and its
    Python controller from: they must give the front end that is exported."""
    import gymnasium as gym

    from sb3_adelta.registration import find_env_spec

    spec = getattr(env, "spec", None)
    record = find_env_spec(env)
    if record is None or spec is None:
        raise ValueError("verify=True runs the plant of an sb3-adelta id: env must be made with gym.make of one "
                         f"(an AdaptiveDelta* id), got {env}")
    kwargs = dict(spec.kwargs)
    twin = gym.make(spec.id, **kwargs)
    try:
        same = _same_controller(twin.get_wrapper_attr("front_end").controller, front.controller)
    finally:
        twin.close()
    if not same:
        raise ValueError(f"verify=True compares with gym.make({spec.id!r}, **{kwargs}), whose controller is not the "
                         "env's (a wrapper changed it); verify an env made with gym.make alone")
    return spec.id, kwargs


def _front_end(env: Any) -> Any:
    """The adaptive-delta front end of ``env`` (a single env), checked for what the C code implements."""
    from sb3_adelta.frontends.batched import AdaptiveDeltaFrontEnd

    try:
        front = env.get_wrapper_attr("front_end")
    except AttributeError:
        front = None
    if not isinstance(front, AdaptiveDeltaFrontEnd):
        raise ValueError("env must be an adaptive-delta env (a registered AdaptiveDelta* id or an env wrapped in "
                         f"AdaptiveDeltaWrapper), got {env}")
    c = front.controller
    if front.decision_space != "discrete":
        raise ValueError("the export needs the Discrete decision space (action_space='discrete'), got multibinary")
    if c.skew is not None and not c.integer_path:
        raise ValueError("a skewed grid is exported as a table of A per level, which needs the integer path "
                         f"(power-of-two factors and Δ); this controller is {c!r}")
    if c.skew is not None and c.resolution > MAX_SKEW_TABLE:
        raise ValueError(f"a skewed grid is exported as a table of A per level, so it needs resolution <= "
                         f"{MAX_SKEW_TABLE}; got {c.resolution}")
    return front




def _same_controller(a: Any, b: Any) -> bool:
    """Whether two controllers have the same settings and bounds; skewed grids are compared by their A per
    level (gymnasium copies a spec's kwargs, so a skew function comes back as an equal copy, not itself)."""
    if not (np.array_equal(a.low, b.low) and np.array_equal(a.high, b.high)
            and dataclasses.replace(a.config, skew=None) == dataclasses.replace(b.config, skew=None)):
        return False
    if a.skew is None or b.skew is None:
        return a.skew is None and b.skew is None
    return bool(np.array_equal(skewed_actions(a), skewed_actions(b)))
