"""The exported C against the Python it came from, compiled with the machine's gcc: the controller bit
for bit on random decision streams, the greedy decision on states from real episodes, and the C
controller balancing the Python pendulum."""

import ctypes
import shutil
import subprocess
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import sb3_adelta  # noqa: F401  (registers the ids)
from sb3_adelta import LSPI
from sb3_adelta.export import export_c

GCC = shutil.which("gcc")
pytestmark = pytest.mark.skipif(GCC is None, reason="no C compiler (gcc) on this machine")
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-ffp-contract=off"]


def compile_shared(exported, tmp_path):
    """The exported source as a shared library, with ctypes signatures and a state type."""
    lib_path = tmp_path / f"lib{exported.name}.so"
    subprocess.run([GCC, *CFLAGS, "-shared", "-fPIC", "-o", str(lib_path), str(exported.source), "-lm"],
                   check=True, capture_output=True, text=True)
    lib = ctypes.CDLL(str(lib_path))
    n, level = exported.n_vars, ctypes.c_int32 if exported.level_bits == 32 else ctypes.c_int64

    class State(ctypes.Structure):
        _fields_ = [("level", level * n), ("shift", ctypes.c_int32 * n), ("e_prev", ctypes.c_int32 * n),
                    ("run", ctypes.c_int32 * n)]

    p = exported.name
    floats = ctypes.POINTER(ctypes.c_float)
    for fn, args, res in (("reset", [ctypes.POINTER(State)], None),
                          ("apply", [ctypes.POINTER(State), ctypes.c_int32], None),
                          ("action", [ctypes.POINTER(State), floats], None),
                          ("decide", [ctypes.POINTER(State), floats], ctypes.c_int32),
                          ("step", [ctypes.POINTER(State), floats, floats], None)):
        f = getattr(lib, f"{p}_{fn}")
        f.argtypes, f.restype = args, res
    return lib, State


def _ptr(a):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_float))


def run_controller_in_c(lib, State, name, n_vars, actions, resets):
    """Levels, Δ exponents, e_prev and A of C controllers fed ``actions`` (streams × steps),
    restarted where ``resets`` is set."""
    streams, steps = actions.shape
    states = (State * streams)()
    for s in states:
        getattr(lib, f"{name}_reset")(ctypes.byref(s))
    out = {k: np.zeros((streams, steps, n_vars), dtype=np.int64) for k in ("level", "shift", "e_prev")}
    out["A"] = np.zeros((streams, steps, n_vars), dtype=np.float32)
    a = np.zeros(n_vars, dtype=np.float32)
    apply_, reset, action = (getattr(lib, f"{name}_{f}") for f in ("apply", "reset", "action"))
    for i, s in enumerate(states):
        ref = ctypes.byref(s)
        for t in range(steps):
            if resets[i, t]:
                reset(ref)
            apply_(ref, int(actions[i, t]))
            action(ref, _ptr(a))
            out["level"][i, t], out["shift"][i, t], out["e_prev"][i, t] = s.level[:], s.shift[:], s.e_prev[:]
            out["A"][i, t] = a
    return out


def run_controller_in_python(front, actions, resets):
    """The same with the env's front end (the Python controller), all streams as rows."""
    streams, steps = actions.shape
    front = front.fresh(streams)
    c = front.controller
    out = {k: np.zeros((streams, steps, c.n_vars), dtype=np.int64) for k in ("level", "shift", "e_prev")}
    out["A"] = np.zeros((streams, steps, c.n_vars), dtype=np.float32)
    for t in range(steps):
        if resets[:, t].any():
            front.reset_rows(resets[:, t])
        front.step(actions[:, t])
        out["level"][:, t], out["shift"][:, t], out["e_prev"][:, t] = c.level, np.log2(c.delta), c.e_prev
        out["A"][:, t] = c.A.astype(np.float32)  # as the env's float32 observation holds it
    return out


def zero_policy(env, seed=0):
    """A linear-Q stand-in with random weights on the env's own basis (the controller tests need no fit)."""
    from types import SimpleNamespace

    from sb3_adelta.basis import basis_for_env

    basis = basis_for_env(env)
    n = int(env.action_space.n)
    return SimpleNamespace(weights=np.random.default_rng(seed).normal(size=n * basis.n_features), basis=basis,
                           n_actions=n)


CONTROLLERS = [
    ("AdaptiveDeltaPendulum-v0", {}),
    ("AdaptiveDeltaPendulum-v0", {"K_up": 4.0, "K_down": 2.0, "initial_delta": 4.0}),
    ("AdaptiveDeltaPendulum-v0", {"run_length": 3}),
    ("AdaptiveDeltaPendulum-v0", {"magnitudes": [1, 4], "delta_max": 64.0}),
    ("AdaptiveDeltaPendulum-v0", {"magnitudes": [1, 3]}),
    ("AdaptiveDeltaPendulum-v0", {"mode": "constant", "initial_delta": 2.0, "magnitudes": [1, 4, 16]}),
    ("AdaptiveDeltaPendulum-v0", {"max_force": 25600.0, "resolution": 65536, "observe": ["action", "delta", "e_prev"]}),
    ("AdaptiveDeltaBicycle-v0", {}),
    ("AdaptiveDeltaBicycle-v0", {"decisions": "one-at-a-time", "K_down": 4.0}),
]


@pytest.mark.parametrize(("env_id", "kwargs"), CONTROLLERS,
                         ids=[f"{e[13:-3].lower()}-{'-'.join(k) or 'fig4.4'}" for e, k in CONTROLLERS])
def test_the_c_controller_is_the_python_controller_bit_for_bit(env_id, kwargs, tmp_path):
    env = gym.make(env_id, **kwargs)
    exported = export_c(zero_policy(env), env, tmp_path, "ctl")
    lib, State = compile_shared(exported, tmp_path)
    rng = np.random.default_rng(7)
    streams, steps = 100, 1000  # 10^5 decisions, with runs long enough to reach Δmax and the bounds
    runs = rng.integers(1, 12, size=(streams, steps))  # hold a decision for a random run, as a policy does
    choice = rng.integers(0, exported.n_actions, size=(streams, steps))
    actions = np.take_along_axis(choice, np.maximum.accumulate(np.where(np.cumsum(runs, axis=1) % 7 == 0,
                                                                       np.arange(steps), 0), axis=1), axis=1)
    resets = rng.random((streams, steps)) < 0.002
    c = run_controller_in_c(lib, State, "ctl", exported.n_vars, actions, resets)
    py = run_controller_in_python(env.get_wrapper_attr("front_end"), actions, resets)
    for key in ("level", "shift", "e_prev"):
        np.testing.assert_array_equal(c[key], py[key], err_msg=key)
    assert c["A"].tobytes() == py["A"].tobytes()
    ctl = env.get_wrapper_attr("front_end").controller
    assert c["level"].min() == 0 and c["level"].max() == ctl.resolution - 1  # both bounds were reached


def fitted(env_id, n_episodes, **kwargs):
    env = gym.make(env_id, **kwargs)
    model = LSPI("LinearQPolicy", env, seed=0, symmetry="mirror",
                 **({"collection_max_episode_steps": 15, "collection_options": {"start": "random"}, "gamma": 0.8}
                    if "Bicycle" in env_id else {"ridge": 0.03}))
    return env, model.learn(0, n_episodes=n_episodes)


def plant_rows(env_id, kwargs, n, seed, streams=None):
    """n rows of the env's batched plant and what draws its starts and noise (default a Generator;
    the rollout's per-episode streams give the episodes :func:`evaluate_linear_policies` runs)."""
    native = gym.make_vec(env_id, num_envs=1, vectorization_mode="vector_entry_point", **kwargs).unwrapped
    plant = type(native.plant)(native.config, n)
    streams = np.random.default_rng(seed) if streams is None else streams
    plant.start(streams, np.arange(n), plant.parse_options(None))
    return plant, streams


@pytest.mark.parametrize(("env_id", "kwargs", "n_episodes"), [
    ("AdaptiveDeltaPendulum-v0", {}, 1000),
    ("AdaptiveDeltaPendulum-v0", {"run_length": 3, "observe": ["action", "delta"]}, 400),
    ("AdaptiveDeltaBicycle-v0", {}, 3000),
])
def test_the_c_policy_decides_as_python_on_states_of_real_episodes(env_id, kwargs, n_episodes, tmp_path):
    from sb3_adelta.export import float32_q_bound
    from sb3_adelta.rollout import linear_weights

    env, model = fitted(env_id, n_episodes, **kwargs)
    exported = export_c(model, env, tmp_path, "pol")
    lib, State = compile_shared(exported, tmp_path)
    basis, w, b = linear_weights(model)
    rows, steps = 20, 5000  # 10^5 states, the policy's own (the Python decisions drive both)
    plant, streams = plant_rows(env_id, kwargs, rows, seed=3)
    front = env.get_wrapper_attr("front_end").fresh(rows)
    states = (State * rows)()
    for s in states:
        lib.pol_reset(ctypes.byref(s))
    seen, same, gaps, bounds = 0, 0, [], []
    for _ in range(steps):
        plant_obs = np.ascontiguousarray(plant.observation(), dtype=np.float32)
        obs = front.observation(plant_obs)
        q = basis.q_values(obs, w) + b
        py = q.argmax(axis=1)
        c = np.array([lib.pol_decide(ctypes.byref(states[i]), _ptr(plant_obs[i])) for i in range(len(py))])
        seen += len(py)
        same += int(np.sum(c == py))
        if np.any(c != py):
            bad = np.flatnonzero(c != py)
            gaps += list(np.abs(q[bad, py[bad]] - q[bad, c[bad]]))
            bounds += list(2 * float32_q_bound(basis, w, b, obs[bad]))
        applied = front.step(py)
        for i, a in enumerate(py):
            lib.pol_apply(ctypes.byref(states[i]), int(a))
        _, terminated, _ = plant.step(applied, streams)
        if terminated.any():  # a fallen row starts again, in both controllers
            plant.start(streams, np.flatnonzero(terminated))
            front.reset_rows(terminated)
            for i in np.flatnonzero(terminated):
                lib.pol_reset(ctypes.byref(states[i]))
    assert seen == rows * steps and same / seen >= 0.999, (same, seen)
    assert np.all(np.array(gaps) <= np.array(bounds)), list(zip(gaps, bounds, strict=True))[:5]


def test_the_c_controller_balances_the_python_pendulum_as_the_python_policy_does(tmp_path):
    from sb3_adelta.rollout import RowStreams, episode_keys, evaluate_linear_policies, linear_weights

    env, model = fitted("AdaptiveDeltaPendulum-v0", 1000)
    exported = export_c(model, env, tmp_path, "pend")
    lib, State = compile_shared(exported, tmp_path)
    episodes, horizon, seed = 20, 15000, 11
    basis, w, b = linear_weights(model)
    python = evaluate_linear_policies("AdaptiveDeltaPendulum-v0", w[None], basis, episodes, seed=seed,
                                      bias=b[None], horizon=horizon)
    # the same episodes (starts and noise: one stream per episode), driven by the C step
    plant, streams = plant_rows("AdaptiveDeltaPendulum-v0", {}, episodes, seed,
                                RowStreams(episode_keys(np.array([seed]), episodes)))
    states = (State * episodes)()
    for s in states:
        lib.pend_reset(ctypes.byref(s))
    live, force, steps = np.arange(episodes), np.zeros(episodes), np.zeros(episodes, dtype=np.int64)
    action = np.zeros((episodes, 1), dtype=np.float32)
    for _ in range(horizon):
        obs = np.ascontiguousarray(plant.observation(), dtype=np.float32)
        for row, i in enumerate(live):
            lib.pend_step(ctypes.byref(states[i]), _ptr(obs[row]), _ptr(action[row]))
        _, terminated, _ = plant.step(action[: len(live)], streams)
        force[live] += np.abs(action[: len(live), 0])
        steps[live] += 1
        if terminated.any():
            keep = np.flatnonzero(~terminated)
            live = live[keep]
            plant.keep_rows(keep)
            streams.keep_rows(keep)
            if len(live) == 0:
                break
    success = steps == horizon
    np.testing.assert_array_equal(success, python.success.reshape(-1))
    assert success.all()  # the policy balances: otherwise the comparison of forces says little
    mean_force = np.mean(force / steps)
    assert mean_force == pytest.approx(float(np.mean(python.mean_abs_action)), rel=0.02)


def test_export_command_and_the_example_host_drive_an_episode_through_a_pipe(tmp_path, capsys):
    from sb3_adelta import zoo
    from sb3_adelta.cli import main

    logs, out = tmp_path / "logs", tmp_path / "export"
    assert main(["train", "--algo", "lspi", "--env", "AdaptiveDeltaPendulum-v0", "-params", "n_episodes:300",
                 "--no-eval", "--no-progress", "-f", str(logs)]) == 0
    assert main(["export", "--algo", "lspi", "--env", "AdaptiveDeltaPendulum-v0", "-f", str(logs),
                 "--out", str(out)]) == 0
    assert f"wrote {out / 'adelta.c'}" in capsys.readouterr().out
    host = tmp_path / "controller"
    example = Path(__file__).resolve().parents[1] / "examples" / "c" / "main.c"
    subprocess.run([GCC, *CFLAGS, f"-I{out}", example, str(out / "adelta.c"), "-lm", "-o", str(host)], check=True)
    # one episode of the saved policy in Python: the plant's observations in, the applied actions out
    model = zoo.algo_class("lspi").load(zoo.find_run(logs, "lspi", "AdaptiveDeltaPendulum-v0", 0)
                                        / "AdaptiveDeltaPendulum-v0.zip")
    env = gym.make("AdaptiveDeltaPendulum-v0", **zoo.resolve("lspi", "AdaptiveDeltaPendulum-v0")["env_kwargs"])
    obs, _ = env.reset(seed=5)
    lines, applied = [], []
    for _ in range(300):
        lines.append(" ".join(repr(float(v)) for v in obs[:2]))
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        applied.append(float(info["action"][0]))
        if terminated or truncated:
            break
    result = subprocess.run([str(host)], input="\n".join(lines) + "\n", capture_output=True, text=True, check=True)
    c = np.array([float(v) for v in result.stdout.split()], dtype=np.float32)
    np.testing.assert_array_equal(c, np.array(applied, dtype=np.float32))
    bad = subprocess.run([str(host)], input="0.1\n", capture_output=True, text=True)
    assert bad.returncode == 1 and "expected 2 numbers per line" in bad.stderr


def test_a_wrapped_third_party_env_exports_and_decides_as_python(tmp_path):
    from sb3_adelta import AdaptiveDeltaVectorWrapper, AdaptiveDeltaWrapper
    from sb3_adelta.export import float32_q_bound
    from sb3_adelta.rollout import linear_weights

    settings = {"resolution": 256, "initial_delta": 8.0}
    env = AdaptiveDeltaWrapper(gym.make("Pendulum-v1"), **settings)
    model = LSPI("LinearQPolicy", env, seed=0, ridge=0.01).learn(0, n_episodes=100)
    exported = export_c(model, env, tmp_path, "gp")
    assert (exported.obs_dim, exported.n_vars, exported.n_actions) == (3, 1, 2)
    lib, State = compile_shared(exported, tmp_path)
    basis, w, b = linear_weights(model)
    rows = 100
    # next-step autoreset: a sub-env's reset step ignores its action and restarts its controller row
    venv = AdaptiveDeltaVectorWrapper(gym.make_vec("Pendulum-v1", num_envs=rows, vectorization_mode="sync"),
                                      **settings)
    obs, _ = venv.reset(seed=0)
    states = (State * rows)()
    for s in states:
        lib.gp_reset(ctypes.byref(s))
    resetting, seen, same = np.zeros(rows, dtype=bool), 0, 0
    a = np.zeros(1, dtype=np.float32)
    while seen < 100_000:
        q = basis.q_values(obs, w) + b
        py = q.argmax(axis=1)
        plant = np.ascontiguousarray(obs[:, :3], dtype=np.float32)
        for i in range(rows):
            if resetting[i]:
                lib.gp_reset(ctypes.byref(states[i]))
                continue
            c = lib.gp_decide(ctypes.byref(states[i]), _ptr(plant[i]))
            seen, same = seen + 1, same + (c == py[i])
            if c != py[i]:
                assert abs(q[i, c] - q[i, py[i]]) <= 2 * float32_q_bound(basis, w, b, obs[i : i + 1])[0]
            lib.gp_apply(ctypes.byref(states[i]), int(py[i]))
        obs, _, terminated, truncated, info = venv.step(py)
        for i in np.flatnonzero(~resetting):
            lib.gp_action(ctypes.byref(states[i]), _ptr(a))
            assert a[0] == np.float32(info["action"][i, 0])  # the controller's A, bit for bit
        resetting = terminated | truncated
    assert seen == 100_000 and same / seen >= 0.999
