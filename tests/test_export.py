"""The exported C against the Python it came from, compiled with the machine's gcc: the controller bit
for bit on random decision streams, the greedy decision on states from real episodes, and the C
controller balancing the Python pendulum."""

import ctypes
import re
import shutil
import subprocess
import warnings
from pathlib import Path
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest

import sb3_adelta  # noqa: F401  (registers the ids)
from sb3_adelta import LSPI
from sb3_adelta.export import export_c
from sb3_adelta.export.fixedpoint import action_q
from sb3_adelta.export.verify import CFLAGS, NO_FLOATING_POINT, closed_loop, compile_library, decision_agreement, floats

GCC = shutil.which("gcc")
pytestmark = pytest.mark.skipif(GCC is None, reason="no C compiler (gcc) on this machine")


BUILDS = ("float32", "fixed")


def compile_shared(exported):
    """The export as a shared library; the fixed-point build compiled so that floating point is an error."""
    return compile_library(exported, GCC)


def run_controller_in_c(lib, actions, resets):
    """Levels, Δ exponents, e_prev and A of C controllers fed ``actions`` (streams × steps),
    restarted where ``resets`` is set."""
    streams, steps = actions.shape
    n_vars = lib.exported.n_vars
    states = lib.new_states(streams)
    out = {k: np.zeros((streams, steps, n_vars)) for k in ("level", "delta", "e_prev")}
    out["A"] = np.zeros((streams, steps, n_vars), dtype=lib.dtype)
    integer = lib.exported.integer_path
    centre = 0.0 if integer else (lib.exported.n_levels - 1) / 2  # the float path counts from the centre
    a = np.zeros(n_vars, dtype=lib.dtype)
    for i, s in enumerate(states):
        ref = ctypes.byref(s)
        for t in range(steps):
            if resets[i, t]:
                lib.reset(ref)
            lib.apply(ref, int(actions[i, t]))
            lib.action(ref, floats(a))
            out["level"][i, t], out["e_prev"][i, t] = np.array(s.level[:]) + centre, s.e_prev[:]
            out["delta"][i, t] = np.ldexp(1.0, s.shift[:]) if integer else s.delta[:]
            out["A"][i, t] = a
    return out


def run_controller_in_python(front, actions, resets):
    """The same with the env's front end (the Python controller), all streams as rows."""
    streams, steps = actions.shape
    front = front.fresh(streams)
    c = front.controller
    out = {k: np.zeros((streams, steps, c.n_vars)) for k in ("level", "delta", "e_prev")}
    out["A"] = np.zeros((streams, steps, c.n_vars), dtype=np.float32)
    out["A64"] = np.zeros((streams, steps, c.n_vars))
    for t in range(steps):
        if resets[:, t].any():
            front.reset_rows(resets[:, t])
        front.step(actions[:, t])
        out["level"][:, t], out["delta"][:, t], out["e_prev"][:, t] = c.level, c.delta, c.e_prev  # level from 0
        out["A"][:, t] = c.A.astype(np.float32)  # as the env's float32 observation holds it
        out["A64"][:, t] = c.A
    return out


def zero_policy(env, seed=0):
    """A linear-Q stand-in with random weights on the env's own basis (the controller tests need no fit)."""
    from types import SimpleNamespace

    from sb3_adelta.linear.basis import basis_for_env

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
    ("AdaptiveDeltaPendulum-v0", {"skew": ["mu-law", 8.0]}),  # a table of A per level
    ("AdaptiveDeltaBicycle-v0", {"skew": ["power", 2.0], "magnitudes": [1, 2]}),
    ("AdaptiveDeltaPendulum-v0", {"K": 1.5}),  # the float path (float32 build only)
    ("AdaptiveDeltaBicycle-v0", {"K_up": 1.5, "K_down": 3.0, "run_length": 3, "magnitudes": [1, 2.5],
                                 "observe": ["action", "delta"]}),
]


@pytest.mark.parametrize("numeric", BUILDS)
@pytest.mark.parametrize(("env_id", "kwargs"), CONTROLLERS,
                         ids=[f"{e[13:-3].lower()}-{'-'.join(k) or 'fig4.4'}" for e, k in CONTROLLERS])
def test_the_c_controller_is_the_python_controller_bit_for_bit(env_id, kwargs, numeric, tmp_path):
    env = gym.make(env_id, **kwargs)
    if numeric == "fixed" and not env.get_wrapper_attr("front_end").controller.integer_path:
        with pytest.raises(ValueError, match="fixed-point build runs the controller's integer path"):
            export_c(zero_policy(env), env, tmp_path, "ctl", numeric=numeric)
        return
    exported = export_c(zero_policy(env), env, tmp_path, "ctl", numeric=numeric)
    lib = compile_shared(exported)
    rng = np.random.default_rng(7)
    streams, steps = 100, 1000  # 10^5 decisions, with runs long enough to reach Δmax and the bounds
    runs = rng.integers(1, 12, size=(streams, steps))  # hold a decision for a random run, as a policy does
    choice = rng.integers(0, exported.n_actions, size=(streams, steps))
    actions = np.take_along_axis(choice, np.maximum.accumulate(np.where(np.cumsum(runs, axis=1) % 7 == 0,
                                                                       np.arange(steps), 0), axis=1), axis=1)
    resets = rng.random((streams, steps)) < 0.002
    c = run_controller_in_c(lib, actions, resets)
    py = run_controller_in_python(env.get_wrapper_attr("front_end"), actions, resets)
    for key in ("level", "delta", "e_prev"):  # float64 to the bit
        assert c[key].tobytes() == py[key].tobytes(), key
    ctl = env.get_wrapper_attr("front_end").controller
    if numeric == "float32":
        assert c["A"].tobytes() == py["A"].tobytes()
    else:  # A in its Q format: the integer formula's value, within half a unit of the exact A
        frac = np.array(exported.formats.action_frac)
        np.testing.assert_array_equal(c["A"], action_q(ctl, py["level"], exported.formats.action_frac))
        assert np.all(np.abs(c["A"] / 2.0**frac - py["A64"]) <= 0.5 * 2.0**-frac * (1 + 1e-9))
    top = ctl.resolution - 1
    assert np.ptp(c["level"]) == top  # both bounds were reached


@pytest.mark.parametrize("numeric", BUILDS)
@pytest.mark.parametrize(("env_id", "kwargs", "n_episodes"), [
    ("AdaptiveDeltaPendulum-v0", {}, 1000),
    ("AdaptiveDeltaPendulum-v0", {"run_length": 3, "observe": ["action", "delta"]}, 400),
    ("AdaptiveDeltaBicycle-v0", {}, 3000),
    ("AdaptiveDeltaPendulum-v0", {"observe": ["action", "delta", "e_prev"]}, 300),  # the default polynomial
    ("AdaptiveDeltaPendulum-v0", {"skew": ["mu-law", 8.0]}, 400),
])
def test_the_c_policy_decides_as_python_on_states_of_real_episodes(env_id, kwargs, n_episodes, numeric, tmp_path,
                                                                   fitted_lspi):
    env, model = fitted_lspi(env_id, n_episodes, **kwargs)
    lib = compile_shared(export_c(model, env, tmp_path, "pol", numeric=numeric))
    agreement = decision_agreement(model, env_id, kwargs, lib, rows=20, steps=5000)  # 10^5 states
    assert agreement.states == 100_000 and agreement.rate >= (0.999 if numeric == "float32" else 0.995)
    assert agreement.worst_gap_over_bound <= 1.0  # a different decision only within the build's bound


@pytest.mark.parametrize("numeric", BUILDS)
def test_the_c_controller_balances_the_python_pendulum_as_the_python_policy_does(numeric, tmp_path, fitted_lspi):
    env, model = fitted_lspi("AdaptiveDeltaPendulum-v0", 1000)
    lib = compile_shared(export_c(model, env, tmp_path, "pend", numeric=numeric))
    result = closed_loop(model, "AdaptiveDeltaPendulum-v0", {}, lib, episodes=20, horizon=15000, seed=11)
    np.testing.assert_array_equal(result.c_success, result.python_success)
    assert result.c_success.all()  # the policy balances: otherwise the comparison of forces says little
    assert result.c_mean_abs_action == pytest.approx(result.python_mean_abs_action, rel=0.02)
    with pytest.raises(ValueError, match="closed_loop runs the pendulum's ids"):
        closed_loop(model, "AdaptiveDeltaBicycle-v0", {}, lib)


@pytest.mark.parametrize("numeric", BUILDS)
def test_export_command_and_the_example_host_drive_an_episode_through_a_pipe(numeric, tmp_path, capsys):
    from sb3_adelta import zoo
    from sb3_adelta.cli import main

    logs, out = tmp_path / "logs", tmp_path / "export"
    assert main(["train", "--algo", "lspi", "--env", "AdaptiveDeltaPendulum-v0", "-params", "n_episodes:300",
                 "--no-eval", "--no-progress", "-f", str(logs)]) == 0
    assert main(["export", "--algo", "lspi", "--env", "AdaptiveDeltaPendulum-v0", "-f", str(logs),
                 "--out", str(out), "--numeric", numeric, *(["--verify"] if numeric == "float32" else [])]) == 0
    printed = capsys.readouterr().out
    assert f"wrote {out / 'adelta.c'}" in printed
    takes = "int32, Q formats ADELTA_OBS_FRAC" if numeric == "fixed" else "float"
    assert f"2 observation entries in ({takes}), 1 action(s) out" in printed  # the build's own types
    assert sorted(p.name for p in out.iterdir()) == ["adelta.c", "adelta.h"]  # the compiled check leaves nothing
    if numeric == "float32":
        assert "of 100000 states of real episodes as Python" in printed and "closed loop, 20 episodes" in printed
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
    c = np.array([float(v) for v in result.stdout.split()])
    if numeric == "float32":
        np.testing.assert_array_equal(c.astype(np.float32), np.array(applied, dtype=np.float32))
    else:  # A in Q24 (±50 N), printed to 9 digits, against the env's float32 A
        np.testing.assert_allclose(c, applied, rtol=2.0**-23, atol=2.0**-24)
    bad = subprocess.run([str(host)], input="0.1\n", capture_output=True, text=True)
    assert bad.returncode == 1 and "expected 2 numbers per line" in bad.stderr


@pytest.mark.parametrize("numeric", BUILDS)
def test_a_wrapped_third_party_env_exports_and_decides_as_python(numeric, tmp_path):
    from sb3_adelta import AdaptiveDeltaVectorWrapper, AdaptiveDeltaWrapper
    from sb3_adelta.evaluation.rollout import linear_weights

    settings = {"resolution": 256, "initial_delta": 8.0}
    env = AdaptiveDeltaWrapper(gym.make("Pendulum-v1"), **settings)
    model = LSPI("LinearQPolicy", env, seed=0, ridge=0.01).learn(0, n_episodes=100)
    exported = export_c(model, env, tmp_path, "gp", numeric=numeric)
    assert (exported.obs_dim, exported.n_vars, exported.n_actions) == (3, 1, 2)
    lib = compile_shared(exported)
    basis, w, b = linear_weights(model)
    rows = 100
    # next-step autoreset: a sub-env's reset step ignores its action and restarts its controller row
    venv = AdaptiveDeltaVectorWrapper(gym.make_vec("Pendulum-v1", num_envs=rows, vectorization_mode="sync"),
                                      **settings)
    obs, _ = venv.reset(seed=0)
    states = lib.new_states(rows)
    resetting, seen, same = np.zeros(rows, dtype=bool), 0, 0
    a = np.zeros(1, dtype=lib.dtype)
    while seen < 100_000:
        q = basis.q_values(obs, w) + b
        py = q.argmax(axis=1)
        plant = lib.observation(obs[:, :3])
        for i in range(rows):
            if resetting[i]:
                lib.reset(ctypes.byref(states[i]))
                continue
            c = lib.decide(ctypes.byref(states[i]), floats(plant[i]))
            seen, same = seen + 1, same + (c == py[i])
            if c != py[i]:
                assert abs(q[i, c] - q[i, py[i]]) <= 2 * lib.q_bound(basis, w, b, obs[i : i + 1])[0]
            lib.apply(ctypes.byref(states[i]), int(py[i]))
        obs, _, terminated, truncated, info = venv.step(py)
        for i in np.flatnonzero(~resetting):
            lib.action(ctypes.byref(states[i]), floats(a))
            if numeric == "float32":
                assert a[0] == np.float32(info["action"][i, 0])  # the controller's A, bit for bit
            else:
                near = 2.0 ** -exported.formats.action_frac[0] + 2.0**-23 * abs(info["action"][i, 0])  # float32's A
                assert abs(lib.physical(a)[0] - info["action"][i, 0]) <= near
        resetting = terminated | truncated
    assert seen == 100_000 and same / seen >= (0.999 if numeric == "float32" else 0.995)


def test_the_fixed_build_has_no_floating_point_and_the_check_would_see_it(tmp_path):
    env = gym.make("AdaptiveDeltaBicycle-v0")
    fixed = export_c(zero_policy(env), env, tmp_path / "fixed", "fx", numeric="fixed")
    code = re.sub(r"/\*.*?\*/", "", fixed.source.read_text() + fixed.header.read_text(), flags=re.S)  # no comments
    assert not re.search(r"\b(float|double)\b", code) and "math.h" not in code
    compile_shared(fixed)  # -mgeneral-regs-only: an error if any floating point is left
    with pytest.raises(RuntimeError, match="could not compile"):  # the float32 build, under the same check
        compile_library(export_c(zero_policy(env), env, tmp_path / "float", "fl"), GCC, (*CFLAGS, NO_FLOATING_POINT))


def test_both_builds_declare_one_state_struct_and_count_their_operations(tmp_path):
    from sb3_adelta.export.csource import ExportSpec, state_struct

    env = gym.make("AdaptiveDeltaBicycle-v0")
    exported = {n: export_c(zero_policy(env), env, tmp_path / n, "ctl", numeric=n) for n in BUILDS}
    structs = {n: re.search(r"typedef struct \{.*?\} ctl_state;", e.header.read_text(), re.S).group(0)
               for n, e in exported.items()}
    assert structs["float32"] == structs["fixed"] and "int32_t level[2];" in structs["fixed"]
    front = env.get_wrapper_attr("front_end")
    float_path = gym.make("AdaptiveDeltaPendulum-v0", K=1.5).get_wrapper_attr("front_end")
    assert "double delta[1];" in state_struct(ExportSpec("ctl", 1, float_path, None, None, None))
    assert state_struct(ExportSpec("ctl", 6, front, None, None, None)) == structs["fixed"]
    ops = {n: e.operations for n, e in exported.items()}
    assert set(ops["float32"]) == set(ops["fixed"]) == {"features", "decision", "controller"}
    assert "exp" not in ops["float32"]["features"]  # the bicycle's basis is a polynomial
    assert all(set(part) <= {"mul", "add", "shift", "compare", "div", "int"} for part in ops["fixed"].values())


def test_the_float_path_exports_in_the_float32_build(tmp_path, fitted_lspi):
    env, model = fitted_lspi("AdaptiveDeltaPendulum-v0", 1000, K=1.5)  # the K study's K = 1.5
    lib = compile_shared(export_c(model, env, tmp_path, "k15"))
    assert not lib.exported.integer_path
    agreement = decision_agreement(model, "AdaptiveDeltaPendulum-v0", {"K": 1.5}, lib, rows=20, steps=5000)
    assert agreement.rate >= 0.999 and agreement.worst_gap_over_bound <= 1.0


@pytest.mark.parametrize("numeric", BUILDS)
def test_a_decoupled_controller_decides_each_variable_with_its_own_head_as_python(numeric, tmp_path, fitted_lspi):
    from sb3_adelta import FQI

    env, lspi = fitted_lspi("AdaptiveDeltaBicycle-v0", 3000, decoupled=True)
    models = [("dlspi", lspi, 2500)]
    if numeric == "float32":  # a weak policy rides into states where the fixed build's polynomial terms saturate
        models.append(("dfqi", FQI("LinearQPolicy", env, seed=0, n_iterations=10, decoupled=True).learn(
            0, n_episodes=300), 500))
    for name, model, steps in models:
        exported = export_c(model, env, tmp_path, name, numeric=numeric)
        text = exported.source.read_text()
        assert "HEAD[2][N_FEATURES]" in text and "WEIGHT[" not in text  # two heads, not 3 joint rows
        k = lspi.basis.n_features
        assert exported.operations["decision"]["mul"] == 2 * k and exported.operations["decision"]["compare"] == 2
        lib = compile_shared(exported)
        agreement = decision_agreement(model, "AdaptiveDeltaBicycle-v0", {}, lib, rows=20, steps=steps)
        assert agreement.rate >= (0.999 if numeric == "float32" else 0.995), name
        assert agreement.worst_gap_over_bound <= 1.0, name


@pytest.mark.parametrize("numeric", BUILDS)
def test_a_decoupled_pendulum_controller_balances_as_the_python_policy_does(numeric, tmp_path, fitted_lspi):
    env, model = fitted_lspi("AdaptiveDeltaPendulum-v0", 1000, decoupled=True)  # one head: the one variable
    lib = compile_shared(export_c(model, env, tmp_path, "dpend", numeric=numeric))
    result = closed_loop(model, "AdaptiveDeltaPendulum-v0", {}, lib, episodes=10, horizon=5000, seed=11)
    np.testing.assert_array_equal(result.c_success, result.python_success)
    assert result.c_success.all()
    assert result.c_mean_abs_action == pytest.approx(result.python_mean_abs_action, rel=0.02)


@pytest.mark.parametrize("numeric", BUILDS)
def test_fqi_and_linear_dqn_models_export_too(numeric, tmp_path):
    from stable_baselines3 import DQN

    from sb3_adelta import FQI
    from sb3_adelta.learners.dqn_linear import LinearDQNPolicy

    env = gym.make("AdaptiveDeltaPendulum-v0")
    fqi = FQI("LinearQPolicy", env, seed=0, n_iterations=5).learn(0, n_episodes=100)
    dqn = DQN(LinearDQNPolicy, env, buffer_size=1000, learning_starts=10, seed=0).learn(300)
    for name, model in (("fqi", fqi), ("dqn", dqn)):  # DQN's bias is part of Q: it goes into the sum too
        lib = compile_shared(export_c(model, env, tmp_path, name, numeric=numeric))
        agreement = decision_agreement(model, "AdaptiveDeltaPendulum-v0", {}, lib, rows=10, steps=300)
        assert agreement.rate >= 0.995 and agreement.worst_gap_over_bound <= 1.0, name


def test_two_exports_in_one_folder_load_as_two_libraries(tmp_path):
    pendulum, bicycle = gym.make("AdaptiveDeltaPendulum-v0"), gym.make("AdaptiveDeltaBicycle-v0")
    first = compile_shared(export_c(zero_policy(pendulum), pendulum, tmp_path, "ctl"))
    second = compile_shared(export_c(zero_policy(bicycle), bicycle, tmp_path, "ctl"))  # the same file names
    a = np.zeros(2, dtype=np.float32)
    second.action(ctypes.byref(second.new_states(1)[0]), floats(a))
    assert a[1] == np.float32(bicycle.get_wrapper_attr("front_end").controller.A[0, 1])  # the bicycle's d, not F
    first.action(ctypes.byref(first.new_states(1)[0]), floats(a[:1]))
    assert a[0] == np.float32(pendulum.get_wrapper_attr("front_end").controller.A[0, 0])


def test_export_refuses_what_it_cannot_write_naming_why(tmp_path):
    pendulum = gym.make("AdaptiveDeltaPendulum-v0")
    policy = zero_policy(pendulum)
    with pytest.raises(ValueError, match="name must be a C identifier"):
        export_c(policy, pendulum, tmp_path, "2bad")
    with pytest.raises(ValueError, match=r"numeric must be one of \('float32', 'fixed'\)"):
        export_c(policy, pendulum, tmp_path, numeric="float64")
    with pytest.raises(ValueError, match="must be an adaptive-delta env"):
        export_c(policy, gym.make("DiscretePendulum-v0"), tmp_path)
    for kwargs, why in (({"K": 1.5, "skew": ["mu-law", 8.0]}, "needs the integer path"),
                        ({"skew": ["mu-law", 8.0], "resolution": 8192},
                                                        "table of A per level, so it needs resolution <= 4096"),
                        ({"action_space": "multibinary"}, "Discrete decision space")):
        env = gym.make("AdaptiveDeltaPendulum-v0", **kwargs)
        with pytest.raises(ValueError, match=why):
            export_c(zero_policy(env) if "action_space" not in kwargs else policy, env, tmp_path)
    fine = gym.make("AdaptiveDeltaPendulum-v0", resolution=2**25, delta_max=2.0**10)
    with pytest.raises(ValueError, match=r"fixed-point build needs resolution <= 2\*\*24"):
        export_c(zero_policy(fine), fine, tmp_path, numeric="fixed")
    export_c(zero_policy(fine), fine, tmp_path)  # the float32 build takes it
    bicycle = gym.make("AdaptiveDeltaBicycle-v0")
    with pytest.raises(ValueError, match="the model has 2 actions, the env's front end 4"):
        export_c(policy, bicycle, tmp_path)
    policy.weights[0] = np.nan
    with pytest.raises(ValueError, match="weights must be finite"):
        export_c(policy, pendulum, tmp_path)


class HostileRepr:
    """The identity as a skew, with a repr that closes a C comment and declares a symbol."""

    def __call__(self, x):
        return np.asarray(x, dtype=np.float64)

    def __repr__(self):
        return "*/ int INJECTED_SYMBOL = 42; /*"


@pytest.mark.parametrize("numeric", BUILDS)
def test_no_text_of_the_user_reaches_the_c_code(numeric, tmp_path):
    env = gym.make("AdaptiveDeltaPendulum-v0", skew=HostileRepr())
    exported = export_c(zero_policy(env), env, tmp_path, "ctl", numeric=numeric)
    text = exported.header.read_text() + exported.source.read_text()
    assert "INJECTED" not in text and "*/ int" not in text
    lib = compile_shared(exported)
    with pytest.raises(AttributeError):
        lib._lib.INJECTED_SYMBOL  # noqa: B018  (the symbol must not exist in the library)


HOST = """#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include "{name}.h"
int main(void) {{
    {name}_state s;
    {name}_reset(&s);
    printf("%d %f\\n", (int)INT32_MAX, sqrt(2.0));
    return 0;
}}
"""


@pytest.mark.parametrize("name", ["_MATH", "_STDINT", "_FEATURES", "_adelta", "math", "stdint", "features", "Math",
                                  "STDINT", "stdio", "limits", "a__b", "adelta_", "x" * 25, "2bad", "a-b", "ctl.h",
                                  "é"])
@pytest.mark.parametrize("numeric", BUILDS)
def test_a_name_that_would_break_the_c_build_is_refused_before_writing(name, numeric, tmp_path):
    env = gym.make("AdaptiveDeltaPendulum-v0")
    with pytest.raises(ValueError, match="name"):
        export_c(zero_policy(env), env, tmp_path / "out", name, numeric=numeric)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("name", ["adelta", "Pendulum_ctl", "ctl2", "m", "x" * 24])
@pytest.mark.parametrize("numeric", BUILDS)
def test_an_accepted_name_builds_beside_the_c_library_headers(name, numeric, tmp_path):
    env = gym.make("AdaptiveDeltaPendulum-v0")
    exported = export_c(zero_policy(env), env, tmp_path, name, numeric=numeric)
    (tmp_path / "host.c").write_text(HOST.format(name=name))
    subprocess.run([GCC, *CFLAGS, f"-I{tmp_path}", str(tmp_path / "host.c"), str(exported.source), "-lm", "-o",
                    str(tmp_path / "host")], check=True, capture_output=True)
    assert subprocess.run([str(tmp_path / "host")], capture_output=True, text=True, check=True).stdout.startswith(
        "2147483647 1.414")


@pytest.mark.parametrize("numeric", BUILDS)
def test_the_export_replaces_a_symlink_at_its_names_and_leaves_the_target_alone(numeric, tmp_path):
    env = gym.make("AdaptiveDeltaPendulum-v0")
    out, target = tmp_path / "out", tmp_path / "precious.txt"
    out.mkdir()
    target.write_text("keep me")
    for suffix in (".h", ".c"):
        (out / f"adelta{suffix}").symlink_to(target)
    exported = export_c(zero_policy(env), env, out, numeric=numeric)
    assert target.read_text() == "keep me"
    for path in (exported.header, exported.source):
        assert not path.is_symlink() and path.is_file() and "adelta" in path.read_text()
    compile_shared(exported)  # the library is built and loaded outside the output folder
    assert target.read_text() == "keep me" and sorted(p.name for p in out.iterdir()) == ["adelta.c", "adelta.h"]


@pytest.mark.parametrize("numeric", BUILDS)
def test_a_verified_export_leaves_only_the_exported_files_in_its_folder(numeric, tmp_path):
    env = gym.make("AdaptiveDeltaPendulum-v0")
    out = tmp_path / "out"
    exported = export_c(zero_policy(env), env, out, numeric=numeric, verify=True)
    assert exported.verification.passed
    assert sorted(p.name for p in out.iterdir()) == ["adelta.c", "adelta.h"]
    again = export_c(zero_policy(env, seed=1), env, out, numeric=numeric, verify=True)  # rewritten in place
    assert again.verification.passed and sorted(p.name for p in out.iterdir()) == ["adelta.c", "adelta.h"]


@pytest.mark.parametrize("scale", [1e-300, 1e300])
@pytest.mark.parametrize("numeric", BUILDS)
def test_a_refused_export_leaves_the_files_of_the_last_one_as_they_were(scale, numeric, tmp_path):
    env = gym.make("AdaptiveDeltaPendulum-v0")
    first = export_c(zero_policy(env), env, tmp_path, numeric=numeric)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    hostile = zero_policy(env)
    hostile.weights *= scale  # finite, but beyond what the exported types hold
    with pytest.raises(ValueError, match=r"weight differences .* is \d\.\d+e[+-]300; .* float32's range"):
        export_c(hostile, env, tmp_path, numeric=numeric)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before  # no partial file, no temporary one
    assert first.header.read_text().startswith("/* adelta.h")


def pendulum_rbf(**changes):
    """The pendulum's RBF basis with some of its settings changed."""
    from sb3_adelta.linear.basis import RBFBasis, basis_for_env

    b = basis_for_env(gym.make("AdaptiveDeltaPendulum-v0"))
    settings = {"centers": b.centers, "sigma2": b.sigma2, "scales": b.scales, "dims": b.dims, "constant": b.constant}
    return RBFBasis(**{**settings, **changes})


def policy_on(env, basis, seed=0):
    """Random weights on ``basis`` (a stand-in for a model fitted on it)."""
    policy = zero_policy(env, seed)
    policy.basis = basis
    policy.weights = np.random.default_rng(seed).normal(size=int(env.action_space.n) * basis.n_features)
    return policy


def polynomial(power):
    from sb3_adelta.linear.basis import PolynomialBasis

    return PolynomialBasis([(0, 0, 0), (1, 0, 0), (0, 1, 0), (power, 0, 0)], scales=[0.5, 2.0, 50.0])


UNREPRESENTABLE = [  # (basis, {build that must refuse it: what its message names}); the other build compiles it
    (lambda: pendulum_rbf(sigma2=1e-300), {"float32": r"-1 / \(2 sigma2\) of sigma2 = 1e-300 .*float32",
                                           "fixed": r"sigma2 >= 0.01"}),
    (lambda: pendulum_rbf(centers=[[1e39, 0.0], [-2.5, 2.5], [-50.0, 50.0]]),
     {"float32": r"RBF_CENTRE .* float32 cannot hold",
      "fixed": r"RBF_CENTRE .* holds 1.27\d+e\+39, too large for the fixed-point"}),
    (lambda: pendulum_rbf(centers=[[0.0], [-2.5, 2.5], [-50.0, 50.0]], scales=[1e-39, 2.5, 50.0]),
     {"float32": r"RBF_SCALE .* at least 1.1754944e-38", "fixed": r"RBF scale 1e-39 of observation entry 0"}),
    (lambda: pendulum_rbf(scales=[1e12, 2.5, 50.0]), {"fixed": r"RBF scale 1000000000000.0 of observation entry 0"}),
    (lambda: polynomial(40000), dict.fromkeys(BUILDS, r"exponents .*FACTOR.* int16_t's range \[-32768, 32767\]")),
    (lambda: polynomial(70000), dict.fromkeys(BUILDS, r"exponents .*FACTOR.* int16_t's range \[-32768, 32767\]")),
]


@pytest.mark.parametrize("numeric", BUILDS)
@pytest.mark.parametrize(("basis", "why"), UNREPRESENTABLE)
def test_a_value_the_c_type_cannot_hold_is_refused_naming_the_array(basis, why, numeric, tmp_path):
    env = gym.make("AdaptiveDeltaPendulum-v0")
    policy = policy_on(env, basis())
    if numeric not in why:  # the other build holds it: it compiles
        compile_shared(export_c(policy, env, tmp_path / "out", numeric=numeric))
        return
    with pytest.raises(ValueError, match=why[numeric]):
        export_c(policy, env, tmp_path / "out", numeric=numeric)
    assert not (tmp_path / "out").exists()


DRIVER = r"""#include <stdio.h>
#include <stdlib.h>
#include "ctl.h"
#ifdef CTL_OBS_FRAC
typedef int32_t value;
#else
typedef float value;
#endif
/* decisions on stdin (-1: reset), the state after each on stdout; argv[1]: a run count to start from */
int main(int argc, char **argv) {
    ctl_state s;
    value obs[CTL_OBS_DIM] = {0}, act[CTL_N_VARS];
    int a, j;
    ctl_reset(&s);
    for (j = 0; argc > 1 && j < CTL_N_VARS; ++j) { s.run[j] = atoi(argv[1]); s.e_prev[j] = 1; }
    while (scanf("%d", &a) == 1) {
        if (a < 0) { ctl_reset(&s); continue; }
        (void)ctl_decide(&s, obs);
        ctl_apply(&s, a);
        ctl_action(&s, act);
        for (j = 0; j < CTL_N_VARS; ++j)
            printf("%lld %d %d ", (long long)s.level[j], (int)s.shift[j], (int)s.e_prev[j]);
        printf("\n");
    }
    return 0;
}
"""


def run_under_ubsan(exported, decisions, *args):
    """The export's controller driven by ``decisions`` (-1: reset) in a process built with gcc's undefined
    behaviour sanitizer, which ends it on the first overflow or bad shift: (steps, n_vars, 3) of level, Δ's
    exponent and e_prev."""
    folder = exported.source.parent
    (folder / "driver.c").write_text(DRIVER)
    binary = folder / "driver"
    subprocess.run([GCC, *CFLAGS, "-fsanitize=undefined", "-fno-sanitize-recover=all", f"-I{folder}",
                    str(folder / "driver.c"), str(exported.source), "-lm", "-o", str(binary)], check=True)
    result = subprocess.run([str(binary), *args], input=" ".join(map(str, decisions)), capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return np.array(result.stdout.split(), dtype=np.int64).reshape(-1, exported.n_vars, 3)


# the largest moves the controller accepts: max(magnitudes) · Δmax = 2^52, at R = 2^32 (float32) or 2^24 (fixed)
LARGEST_MOVES = [
    ("float32", {"resolution": 2**32, "delta_max": 2.0**48, "magnitudes": [1, 16]}),
    ("float32", {"resolution": 2**32, "delta_max": 2.0**52}),
    ("float32", {"resolution": 2**32, "delta_max": 2.0**50, "magnitudes": [1, 3]}),
    ("fixed", {"resolution": 2**24, "delta_max": 2.0**48, "magnitudes": [1, 16]}),
    ("fixed", {"resolution": 2**24, "delta_max": 2.0**50, "magnitudes": [1, 3]}),
]


@pytest.mark.parametrize(("numeric", "kwargs"), LARGEST_MOVES)
def test_the_largest_accepted_moves_run_without_overflow_and_decide_as_python(numeric, kwargs, tmp_path):
    env_id = "AdaptiveDeltaPendulum-v0"
    kwargs = {**kwargs, "observe": ["action", "delta"]}  # Δ up to 2^52 in the observation too
    env = gym.make(env_id, **kwargs)
    policy = zero_policy(env)
    exported = export_c(policy, env, tmp_path, "ctl", numeric=numeric)
    rng = np.random.default_rng(1)
    runs = rng.integers(1, 70, size=60)  # long enough for Δ to reach Δmax from Δ0 = 32
    magnitudes = len(kwargs.get("magnitudes", [1]))
    # a decision is 2 · magnitude index + direction: each run holds its direction, with random magnitudes
    actions = np.concatenate([2 * rng.integers(0, magnitudes, size=n) + d
                              for n, d in zip(runs, rng.integers(0, 2, size=len(runs)), strict=True)])
    resets = np.zeros(len(actions), dtype=bool)
    resets[len(actions) // 2] = True
    c = run_under_ubsan(exported, [x for a, r in zip(actions, resets, strict=True) for x in ([-1, a] if r else [a])])
    py = run_controller_in_python(env.get_wrapper_attr("front_end"), actions[None], resets[None])
    np.testing.assert_array_equal(c[:, :, 0], py["level"][0])
    np.testing.assert_array_equal(np.ldexp(1.0, c[:, :, 1]), py["delta"][0])
    np.testing.assert_array_equal(c[:, :, 2], py["e_prev"][0])
    ctl = env.get_wrapper_attr("front_end").controller
    assert py["delta"].max() == ctl.delta_max and np.ptp(py["level"]) == ctl.resolution - 1  # the extremes were hit
    agreement = decision_agreement(policy, env_id, kwargs, compile_shared(exported), rows=10, steps=300)
    assert agreement.rate >= 0.995 and agreement.worst_gap_over_bound <= 1.0


@pytest.mark.parametrize("numeric", BUILDS)
def test_the_run_count_stops_at_the_run_length_however_long_the_run(numeric, tmp_path):
    env = gym.make("AdaptiveDeltaPendulum-v0", run_length=3, delta_max=2.0**20)
    exported = export_c(zero_policy(env), env, tmp_path, "ctl", numeric=numeric)
    c = run_under_ubsan(exported, [1] * 20, str(2**31 - 2))  # a run of 2^31 - 2 increases so far
    shift0 = int(np.log2(env.get_wrapper_attr("front_end").controller.initial_delta))
    np.testing.assert_array_equal(c[:, 0, 1], np.minimum(shift0 + np.arange(1, 21), 20))  # Δ doubles every step


def test_a_move_beyond_int64_is_refused(tmp_path):
    with pytest.raises(ValueError, match="delta_max"):  # by the controller's settings or by the export
        env = gym.make("AdaptiveDeltaPendulum-v0", resolution=2**32, delta_max=2.0**60, magnitudes=[1, 16])
        export_c(zero_policy(env), env, tmp_path / "out")
    env = gym.make("AdaptiveDeltaPendulum-v0", run_length=2**31)
    with pytest.raises(ValueError, match=r"run_length must be at most 2\*\*31 - 1"):
        export_c(zero_policy(env), env, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def overflowing_policy(env):
    """A policy on θ^40 and θ^41 whose Q difference θ^40 (θ − 1) float64 holds where float32's terms
    overflow to inf and their difference is nan: the export compiles, but decides otherwise than Python."""
    from sb3_adelta.linear.basis import PolynomialBasis

    basis = PolynomialBasis([(0, 0, 0), (40, 0, 0), (41, 0, 0)], scales=[0.1, 2.5, 50.0])
    policy = zero_policy(env)
    policy.basis, policy.weights = basis, np.array([0.0, 0.0, 0.0, 0.0, -1.0, 1.0])
    return policy


@pytest.mark.parametrize("numeric", BUILDS)
def test_a_failed_verification_raises_and_returns_what_failed(numeric, tmp_path):
    from sb3_adelta.export.verify import VerificationError, verify_export

    env = gym.make("AdaptiveDeltaPendulum-v0")
    policy = overflowing_policy(env)
    failed = r"adelta\.c failed its verification.*decisions as Python, below"
    with pytest.raises(VerificationError, match=failed) as err:
        export_c(policy, env, tmp_path, numeric=numeric, verify=True)
    verification = err.value.verification
    assert not verification.passed and verification.agreement.rate < 0.99
    assert verification.exported.source == tmp_path / "adelta.c" and verification.exported.source.exists()
    again = verify_export(policy, "AdaptiveDeltaPendulum-v0", {}, verification.exported)  # returned, not raised
    assert again.failures == verification.failures
    fine = export_c(zero_policy(env), env, tmp_path, numeric=numeric, verify=True)
    assert fine.verification.passed and fine.verification.check() is fine.verification


def test_verify_needs_an_env_made_from_an_sb3_adelta_id(tmp_path):
    from sb3_adelta import AdaptiveDeltaWrapper

    env = AdaptiveDeltaWrapper(gym.make("Pendulum-v1"))
    with pytest.raises(ValueError, match="verify=True runs the plant of an sb3-adelta id"):
        export_c(zero_policy(env), env, tmp_path / "out", verify=True)
    rewrapped = AdaptiveDeltaWrapper(gym.make("AdaptiveDeltaPendulum-v0").unwrapped, resolution=64)
    with pytest.raises(ValueError, match="whose controller is not the env's"):
        export_c(zero_policy(rewrapped), rewrapped, tmp_path / "out", verify=True)
    assert not (tmp_path / "out").exists()
    with pytest.raises(TypeError, match="verify must be True or False"):
        export_c(zero_policy(env), env, tmp_path / "out", verify="yes")


def saved_run(tmp_path, policy_for):
    """A run folder of a short LSPI fit, with the saved model's weights (and basis) replaced by ``policy_for``'s."""
    from sb3_adelta import zoo
    from sb3_adelta.cli import main

    logs = tmp_path / "logs"
    assert main(["train", "--algo", "lspi", "--env", "AdaptiveDeltaPendulum-v0", "-params", "n_episodes:20",
                 "--no-eval", "--no-progress", "-f", str(logs)]) == 0
    path = zoo.find_run(logs, "lspi", "AdaptiveDeltaPendulum-v0", 0) / "AdaptiveDeltaPendulum-v0.zip"
    env = gym.make("AdaptiveDeltaPendulum-v0", **zoo.resolve("lspi", "AdaptiveDeltaPendulum-v0")["env_kwargs"])
    wanted = policy_for(env)
    with warnings.catch_warnings():  # the fit only makes the model object: an ill-posed basis may warn
        warnings.simplefilter("ignore")
        model = LSPI("LinearQPolicy", env, basis=wanted.basis, seed=0).learn(0, n_episodes=5)
    model.policy.weights = wanted.weights
    model.save(path)
    return logs


@pytest.mark.parametrize(("policy_for", "printed", "error"), [
    (overflowing_policy, "the largest Q gap of a disagreement is",
     r"adelta\.c failed its verification against the Python policy: .* times the float32 build's bound"),
    (lambda env: SimpleNamespace(**{**vars(zero_policy(env)), "weights": zero_policy(env).weights * 1e290}), "",
     r"the largest of the model's weight differences w_a - w_0 \(WEIGHT, BIAS\) is \d\.\d+e\+29\d; .*float32's range"),
])
def test_export_verify_exits_2_with_one_line_unless_the_export_passes(policy_for, printed, error, tmp_path, capsys):
    from sb3_adelta.cli import main

    logs, out = saved_run(tmp_path, policy_for), tmp_path / "export"
    capsys.readouterr()
    assert main(["export", "--algo", "lspi", "--env", "AdaptiveDeltaPendulum-v0", "-f", str(logs), "--out", str(out),
                 "--verify"]) == 2
    captured = capsys.readouterr()
    assert printed in captured.out and (out / "adelta.c").exists() == bool(printed)
    assert len(captured.err.strip().splitlines()) == 1 and re.search(error, captured.err), captured.err
    assert "Traceback" not in captured.err


def scaled_policy(scale):
    def make(env):
        policy = zero_policy(env)
        policy.weights *= scale
        return policy
    return make


def basis_policy(basis):
    return lambda env: policy_on(env, basis())


PASSES = dict.fromkeys(BUILDS, "passes")
FLOAT_PATH = {"float32": "passes", "fixed": "fixed-point build runs the controller's integer path"}
# (id, env kwargs, model for the env, name, per build: "passes" or what its refusal names)
EXPORTS = [
    ("AdaptiveDeltaPendulum-v0", {}, zero_policy, "adelta", PASSES),
    ("AdaptiveDeltaBicycle-v0", {}, zero_policy, "bike", PASSES),
    ("AdaptiveDeltaPendulum-v0", {"run_length": 3, "magnitudes": [1, 3], "observe": ["action", "delta"]},
     zero_policy, "cvsd", PASSES),
    ("AdaptiveDeltaPendulum-v0", {"skew": ["mu-law", 8.0]}, zero_policy, "mu", PASSES),
    ("AdaptiveDeltaPendulum-v0", {"skew": HostileRepr()}, zero_policy, "adelta", PASSES),
    ("AdaptiveDeltaPendulum-v0", {"K": 1.5}, zero_policy, "adelta", FLOAT_PATH),
    ("AdaptiveDeltaPendulum-v0", {"resolution": 2**32, "delta_max": 2.0**48, "magnitudes": [1, 16],
                                  "observe": ["action", "delta"]}, zero_policy, "adelta",
     {"float32": "passes", "fixed": r"resolution <= 2\*\*24"}),
    ("AdaptiveDeltaPendulum-v0", {"resolution": 2**24, "delta_max": 2.0**50, "magnitudes": [1, 3],
                                  "observe": ["action", "delta"]}, zero_policy, "adelta", PASSES),
    ("AdaptiveDeltaPendulum-v0", {}, zero_policy, "_MATH", dict.fromkeys(BUILDS, "name must be a C identifier")),
    ("AdaptiveDeltaPendulum-v0", {}, zero_policy, "math", dict.fromkeys(BUILDS, "hides the C library's <math.h>")),
    ("AdaptiveDeltaPendulum-v0", {}, zero_policy, "features", dict.fromkeys(BUILDS, "hides")),
    ("AdaptiveDeltaPendulum-v0", {}, scaled_policy(1e300), "adelta", dict.fromkeys(BUILDS, "float32's range")),
    ("AdaptiveDeltaPendulum-v0", {}, scaled_policy(1e-300), "adelta", dict.fromkeys(BUILDS, "float32's range")),
    *[("AdaptiveDeltaPendulum-v0", {}, basis_policy(basis), "adelta", {**PASSES, **why})
      for basis, why in UNREPRESENTABLE],
]


@pytest.mark.parametrize("numeric", BUILDS)
@pytest.mark.parametrize(("env_id", "kwargs", "model", "name", "outcome"), EXPORTS)
def test_every_export_compiles_and_verifies_or_is_refused_before_writing(env_id, kwargs, model, name, outcome, numeric,
                                                                        tmp_path):
    env = gym.make(env_id, **kwargs)
    out = tmp_path / "out"
    if outcome[numeric] == "passes":  # compiled with CFLAGS (-std=c99 -Wall -Wextra -Werror) and checked
        exported = export_c(model(env), env, out, name, numeric=numeric, verify=True)
        assert exported.verification.passed and exported.source.exists()
    else:
        with pytest.raises(ValueError, match=outcome[numeric]):
            export_c(model(env), env, out, name, numeric=numeric, verify=True)
        assert not out.exists()


def cube_in_place(x):
    """x^3, computed in its argument (a skew may work on the array it is given, as the controller allows)."""
    x **= 3
    return x


@pytest.mark.parametrize("numeric", BUILDS)
def test_the_skew_table_is_the_controllers_a_at_every_level(numeric, tmp_path):
    env = gym.make("AdaptiveDeltaPendulum-v0", skew=cube_in_place, resolution=512)
    exported = export_c(zero_policy(env), env, tmp_path, "sk", numeric=numeric)
    lib = compile_shared(exported)
    rng = np.random.default_rng(3)
    actions = np.repeat(rng.integers(0, 2, size=(20, 60)), 5, axis=1)  # runs of 5: Δ grows, A crosses the grid
    resets = rng.random(actions.shape) < 0.01
    c, py = run_controller_in_c(lib, actions, resets), run_controller_in_python(env.get_wrapper_attr("front_end"),
                                                                                 actions, resets)
    if numeric == "float32":
        assert c["A"].tobytes() == py["A"].tobytes()
    else:
        np.testing.assert_array_equal(c["A"], action_q(env.get_wrapper_attr("front_end").controller, py["level"],
                                                       exported.formats.action_frac))
    controller = env.get_wrapper_attr("front_end").controller
    with pytest.raises(ValueError, match=r"grid levels in \[0, 511\]"):
        controller.action_at([[512]])


@pytest.mark.parametrize("numeric", BUILDS)
def test_the_export_says_what_its_build_takes_and_gives(numeric, tmp_path):
    env = gym.make("AdaptiveDeltaBicycle-v0")
    exported = export_c(zero_policy(env), env, tmp_path, "bike", numeric=numeric)
    header = exported.header.read_text()
    text = exported.interface
    assert text.startswith(f"{exported.obs_dim} observation entries in (")
    assert f"{exported.n_vars} action(s) out" in text
    if numeric == "fixed":  # int32 in the Q formats the header declares
        assert "float" not in text and "const int32_t obs[BIKE_OBS_DIM]" in header
        for macro in ("BIKE_OBS_FRAC", "BIKE_ACTION_FRAC"):
            assert macro in text and f"#define {macro} " in header
    else:
        assert "int32" not in text and "const float obs[BIKE_OBS_DIM]" in header
