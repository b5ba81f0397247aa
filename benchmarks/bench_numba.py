"""Would numba make the plants faster than the numpy batched path? Measured in one run, bit for bit checked.

Run: ``python benchmarks/bench_numba.py [--sizes 1 256 1024 4096] [--repeats 5] [--check-steps 2000]``.
numba is an optional evaluation: without it the script says so and exits 0.

Nothing is transcribed a second time. The package's own one-row functions (the pendulum's
``_transition_row`` with its ``_rk4``, ``_stage`` and ``_angular_acceleration``; the bicycle's ``_bicycle_step``,
``_distance_to_goal``, ``_fallen`` and ``BicycleConfig.reward_fn`` on the elementary functions of
``_FLOATS``) are compiled by ``numba.njit`` from their own code objects, with their module's globals
pointing at the compiled versions of each other. A loop over the rows of a batch, written here, calls
them; it is the only new code and holds no physics.

For each batch size the table gives M row-steps/s of the numpy batched path (``pendulum_transition``;
``bicycle_step`` + ``distance_to_goal`` + the fall test + the reward, as ``BicyclePlant.advance``) and of
the numba loop, their ratio, and for one row also the Python-float path the single envs use. A second
table steps the native vector envs with the plant's batched function replaced by the numba loop
(autoreset, action checks, noise and observations stay numpy). Compile time is the first call.
Bit identity: ``tobytes()`` of every output of every step of a long random stream (restarts included).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import statistics
import sys
import time
import types
from collections.abc import Callable, Iterator
from typing import Any, NamedTuple

import numpy as np

from sb3_adelta.envs import bicycle as B
from sb3_adelta.envs import pendulum as P

try:
    import numba
except ImportError:  # an optional evaluation: nothing to measure without numba
    numba = None


def jit_family(module: types.ModuleType, names: list[str], functions: dict[str, Callable] | None = None,
               overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """``numba.njit`` of the module's functions ``names`` (or of ``functions``, by name), compiled from their
    own code objects with the module's globals, in which each name is the compiled function (so that they
    call each other compiled) and ``overrides`` replace globals numba cannot compile (the functions'
    code is untouched)."""
    scope = {**vars(module), **(overrides or {})}
    functions = {**{name: getattr(module, name) for name in names}, **(functions or {})}
    for name, f in functions.items():
        clone = types.FunctionType(f.__code__, scope, f.__name__, None, f.__closure__)
        scope[name] = numba.njit(clone)  # compiled lazily, on first call: the scope is complete by then
    return {name: scope[name] for name in functions}


@contextlib.contextmanager
def patched(module: types.ModuleType, name: str, value: Any) -> Iterator[None]:
    """``module.name = value`` for the block (how the vector envs are stepped with a numba kernel here)."""
    old = getattr(module, name)
    setattr(module, name, value)
    try:
        yield
    finally:
        setattr(module, name, old)


# ---------------------------------------------------------------------------------------------- pendulum
def pendulum_kernels() -> tuple[Callable, Callable]:
    """The numba row loop over the package's ``_transition_row`` (and a Python wrapper with
    ``pendulum_transition``'s signature and outputs)."""
    row = jit_family(P, ["_angular_acceleration", "_stage", "_rk4", "_transition_row"])["_transition_row"]

    @numba.njit
    def rows(theta, theta_dot, u, dt, substeps, reward, out_theta, out_theta_dot, out_r, out_t):
        for i in range(theta.size):  # the loop over rows: no physics here
            out_theta[i], out_theta_dot[i], out_r[i], out_t[i] = row(theta[i], theta_dot[i], u[i], dt, substeps,
                                                                       reward)

    def transition(theta: np.ndarray, theta_dot: np.ndarray, u: np.ndarray, dt: float, substeps: int,
                   reward: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        n = theta.size
        out = np.empty(n), np.empty(n), np.empty(n), np.empty(n, dtype=np.bool_)
        rows(theta, theta_dot, np.broadcast_to(np.asarray(u, dtype=np.float64), (n,)), dt, substeps, reward, *out)
        return out

    return transition, row


class PendulumStream(NamedTuple):
    """Random forces (noise included) and restart states for every step of a stream of n rows."""

    start: np.ndarray
    forces: np.ndarray
    restarts: np.ndarray


def pendulum_stream(n: int, steps: int, seed: int) -> PendulumStream:
    rng = np.random.default_rng(seed)
    return PendulumStream(rng.uniform(-0.2, 0.2, size=(n, 2)), rng.uniform(-60.0, 60.0, size=(steps, n)),
                          rng.uniform(-0.2, 0.2, size=(steps, n, 2)))


def pendulum_outputs(transition: Callable, stream: PendulumStream, reward: str) -> Iterator[tuple[np.ndarray, ...]]:
    """Every step's (θ, θ̇, reward, terminated); a fallen row restarts from the stream's state."""
    theta, theta_dot = stream.start[:, 0].copy(), stream.start[:, 1].copy()
    for u, again in zip(stream.forces, stream.restarts, strict=True):
        theta, theta_dot, r, t = transition(theta, theta_dot, u, 0.02, 1, reward)
        yield theta, theta_dot, r, t
        theta, theta_dot = np.where(t, again[:, 0], theta), np.where(t, again[:, 1], theta_dot)


# ---------------------------------------------------------------------------------------------- bicycle
class _Config(NamedTuple):
    """What ``BicycleConfig.reward_fn`` reads of ``self``: a compiled function takes it as a named tuple."""

    reward: str


def _numba_maths() -> B._Maths:
    """``_FLOATS`` (math's functions and Python's min/max/abs/bool/not) as compiled functions: numba passes
    functions between compiled functions as dispatchers, not as builtins."""
    wrap = numba.njit
    return B._Maths(
        wrap(lambda x: math.sin(x)), wrap(lambda x: math.cos(x)), wrap(lambda x: math.tan(x)),
        wrap(lambda x: math.atan(x)), wrap(lambda x: math.asin(x)), wrap(lambda y, x: math.atan2(y, x)),
        wrap(lambda x: math.sqrt(x)), wrap(lambda x: abs(x)), numba.njit(B._sign), wrap(lambda a, b: min(a, b)),
        wrap(lambda a, b: max(a, b)), numba.njit(B._select), wrap(lambda x: bool(x)), wrap(lambda x: not x),
    )


def bicycle_kernels() -> tuple[Callable, Callable, Callable]:
    """The numba row loop over the package's one-row bicycle step (the functions ``step_row`` calls), and
    Python wrappers with ``bicycle_step``'s and ``distance_to_goal``'s signatures for the vector env."""
    jitted = jit_family(B, ["_bicycle_step", "_half_chord_angle", "_heading", "_distance_to_goal", "_fallen",
                            "_randlov_angle_to_goal"], functions={"reward_fn": B.BicycleConfig.reward_fn})
    step, distance_fn, fallen_fn, reward_fn = (jitted[k] for k in ("_bicycle_step", "_distance_to_goal", "_fallen",
                                                                    "reward_fn"))
    m = _numba_maths()
    State, Config = B.BicycleState, _Config

    @numba.njit
    def advance_rows(reward, x, torque, displacement, dt, out_x, out_wdd, last_distance, out_distance, out_reward,
                     out_fallen):
        cfg = Config(reward)  # built here: numba types a named tuple passed from Python slowly
        for i in range(torque.size):  # the loop over rows: no physics here
            s = State(x[0, i], x[1, i], x[2, i], x[3, i], x[4, i], x[5, i], x[6, i], x[7, i], x[8, i])
            new, wdd = step(s, torque[i], displacement[i], dt, m)
            distance = distance_fn(new.xf, new.yf, m)
            fallen = fallen_fn(new.omega, m)
            out_reward[i] = reward_fn(cfg, new, s.omega, last_distance[i], distance, fallen, m)
            for k in range(9):
                out_x[k, i] = new[k]
            out_wdd[i], out_distance[i], out_fallen[i] = wdd, distance, fallen

    @numba.njit
    def step_rows(x, torque, displacement, dt, out_x, out_wdd):
        for i in range(torque.size):
            s = State(x[0, i], x[1, i], x[2, i], x[3, i], x[4, i], x[5, i], x[6, i], x[7, i], x[8, i])
            new, out_wdd[i] = step(s, torque[i], displacement[i], dt, m)
            for k in range(9):
                out_x[k, i] = new[k]

    @numba.njit
    def distance_rows(xf, yf, out):
        for i in range(xf.size):
            out[i] = distance_fn(xf[i], yf[i], m)

    def advance(cfg: _Config, s: B.BicycleState, torque: np.ndarray, displacement: np.ndarray,
                last_distance: np.ndarray) -> tuple[B.BicycleState, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        n = torque.size
        out_x, wdd, distance, reward = np.empty((9, n)), np.empty(n), np.empty(n), np.empty(n)
        fallen = np.empty(n, dtype=np.bool_)
        advance_rows(cfg.reward, np.stack(s), torque, displacement, B.DT, out_x, wdd, last_distance, distance, reward,
                     fallen)
        return B.BicycleState(*out_x), wdd, distance, reward, fallen

    def bicycle_step(s: B.BicycleState, torque: np.ndarray, displacement: np.ndarray,
                     dt: float = B.DT) -> tuple[B.BicycleState, np.ndarray]:
        n = torque.size
        out_x, wdd = np.empty((9, n)), np.empty(n)
        step_rows(np.stack(s), torque, np.broadcast_to(displacement, (n,)), dt, out_x, wdd)
        return B.BicycleState(*out_x), wdd

    def distance_to_goal(xf: np.ndarray, yf: np.ndarray) -> np.ndarray:
        out = np.empty(xf.size)
        distance_rows(xf, yf, out)
        return out

    return advance, bicycle_step, distance_to_goal


def numpy_advance(cfg: B.BicycleConfig, s: B.BicycleState, torque: np.ndarray, displacement: np.ndarray,
                  last_distance: np.ndarray) -> tuple[B.BicycleState, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The numpy batched path of one step, as ``BicyclePlant.advance`` computes it."""
    new, wdd = B.bicycle_step(s, torque, displacement)
    distance = B.distance_to_goal(new.xf, new.yf)
    fallen = B._fallen(new.omega, B._NUMPY)
    return new, wdd, distance, cfg.reward_fn(new, s.omega, last_distance, distance, fallen), fallen


class BicycleStream(NamedTuple):
    """Random controls (displacement noise included) and random restart states for a stream of n rows."""

    start: B.BicycleState
    torque: np.ndarray
    displacement: np.ndarray
    restarts: list[B.BicycleState]


def bicycle_stream(n: int, steps: int, seed: int, restarts: int = 16) -> BicycleStream:
    rng = np.random.default_rng(seed)
    plant = B.BicyclePlant(B.BicycleConfig(0.02, "thesis", False, "physical", None, [None]), n)
    starts = []
    for _ in range(restarts + 1):  # LSPI's random starts, through the plant's own start
        plant.start(rng, np.arange(n), ("random", None))
        starts.append(B.BicycleState(*(v.copy() for v in plant.state)))
    torque = rng.uniform(-2.0, 2.0, size=(steps, n))
    displacement = rng.uniform(-0.02, 0.02, size=(steps, n)) + rng.uniform(-0.02, 0.02, size=(steps, n))
    return BicycleStream(starts[0], torque, displacement, starts[1:])


def bicycle_outputs(advance: Callable, cfg: Any, stream: BicycleStream) -> Iterator[tuple[np.ndarray, ...]]:
    """Every step's state, ω̈, distance, reward and fall; a fallen row restarts from one of the stream's starts."""
    s = stream.start
    distance = B.distance_to_goal(s.xf, s.yf)
    for t, (torque, displacement) in enumerate(zip(stream.torque, stream.displacement, strict=True)):
        s, wdd, distance, reward, fallen = advance(cfg, s, torque, displacement, distance)
        yield (*s, wdd, distance, reward, fallen)
        again = stream.restarts[t % len(stream.restarts)]
        s = B.BicycleState(*(np.where(fallen, a, v) for a, v in zip(again, s, strict=True)))
        distance = np.where(fallen, B.distance_to_goal(again.xf, again.yf), distance)


if numba is not None:
    @numba.njit
    def sine_rows(x: np.ndarray, out: np.ndarray) -> None:
        """math.sin of every element, as the compiled row functions call it."""
        for i in range(x.size):
            out[i] = math.sin(x[i])


# ---------------------------------------------------------------------------------------------- checks
def first_mismatch(a: Iterator[tuple[np.ndarray, ...]], b: Iterator[tuple[np.ndarray, ...]],
                   fields: tuple[str, ...]) -> str | None:
    """None if every output of every step is the same bytes, else where the first difference is."""
    for step, (xs, ys) in enumerate(zip(a, b, strict=True)):
        for name, x, y in zip(fields, xs, ys, strict=True):
            x, y = np.asarray(x), np.asarray(y)
            if x.dtype != y.dtype or x.tobytes() != y.tobytes():
                rows = np.flatnonzero(x != y) if x.shape == y.shape else []
                return f"step {step}, {name}, rows {rows[:5].tolist()} (of {len(rows)})"
    return None


def env_outputs(env: Any, actions: np.ndarray) -> Iterator[tuple[np.ndarray, ...]]:
    env.reset(seed=0)
    for a in actions:
        obs, reward, terminated, truncated, _ = env.step(a)
        yield obs, reward, terminated, truncated


# ---------------------------------------------------------------------------------------------- timing
def timed(f: Callable[[], Any]) -> float:
    start = time.perf_counter()
    f()
    return time.perf_counter() - start


def round_robin(cases: dict[str, Callable[[], float]], repeats: int) -> dict[str, float]:
    """Median over ``repeats`` round-robin passes of each case's rows-steps/s (each case returns row-steps)."""
    samples: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(repeats):
        for name, case in cases.items():
            start = time.perf_counter()
            work = case()
            samples[name].append(work / (time.perf_counter() - start))
    return {name: statistics.median(v) for name, v in samples.items()}


def chain(step: Callable[[Any], Any], state: Any, steps: int, rows: int) -> Callable[[], float]:
    """A case that applies ``step`` ``steps`` times from ``state`` (every repeat the same states); returns the
    row-steps done."""
    def run() -> float:
        s = state
        for _ in range(steps):
            s = step(s)
        return steps * rows
    return run


def physics_cases(n: int, k: int, p_transition: Callable, p_row: Callable,
                  b_advance: Callable) -> dict[str, Callable[[], float]]:
    """The timed cases of ``n`` rows, ``k`` steps each: numpy and numba for both plants, and for one row the
    Python-float path of the single envs and the compiled pendulum row called from Python."""
    ps = pendulum_stream(n, 1, seed=5)
    p_state = (ps.start[:, 0].copy(), ps.start[:, 1].copy())
    u = ps.forces[0]  # the same force every step: the cost does not depend on it
    bs = bicycle_stream(n, 1, seed=6, restarts=0)
    b_state = (bs.start, B.distance_to_goal(bs.start.xf, bs.start.yf))
    torque, displacement = bs.torque[0], bs.displacement[0]
    cfg = B.BicycleConfig(0.02, "thesis", False, "physical", None, [None])

    def p_case(f: Callable) -> Callable[[tuple], tuple]:
        return lambda st: f(st[0], st[1], u, 0.02, 1, "thesis")[:2]

    def b_case(f: Callable, c: Any) -> Callable[[tuple], tuple]:
        def go(st: tuple) -> tuple:
            new, _, distance, _, _ = f(c, st[0], torque, displacement, st[1])
            return new, distance
        return go

    cases = {"pendulum numpy": chain(p_case(P.pendulum_transition), p_state, k, n),
             "pendulum numba": chain(p_case(p_transition), p_state, k, n),
             "bicycle numpy": chain(b_case(numpy_advance, cfg), b_state, k, n),
             "bicycle numba": chain(b_case(b_advance, _Config("thesis")), b_state, k, n)}
    if n == 1:  # the single envs' path: Python floats through the same functions
        th, thd, f = float(p_state[0][0]), float(p_state[1][0]), float(u[0])
        cases["pendulum floats"] = chain(lambda st: P._transition_row(st[0], st[1], f, 0.02, 1, "thesis")[:2],
                                         (th, thd), k, 1)
        s1 = B.BicycleState(*(float(v[0]) for v in bs.start))
        d1, t1, x1 = float(b_state[1][0]), float(torque[0]), float(displacement[0])

        def b_floats(st: tuple) -> tuple:
            new, _ = B._bicycle_step(st[0], t1, x1, B.DT, B._FLOATS)
            distance = B._distance_to_goal(new.xf, new.yf, B._FLOATS)
            cfg.reward_fn(new, st[0].omega, st[1], distance, B._fallen(new.omega, B._FLOATS), B._FLOATS)
            return new, distance

        cases["bicycle floats"] = chain(b_floats, (s1, d1), k, 1)
        cases["pendulum numba row"] = chain(lambda st: p_row(st[0], st[1], f, 0.02, 1, "thesis")[:2],
                                            (th, thd), k, 1)
    return cases


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 256, 1024, 4096])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--work", type=int, default=200_000, help="row-steps per timed block (at least 20 steps)")
    parser.add_argument("--row-steps", type=int, default=5000, help="steps per timed block of one row")
    parser.add_argument("--check-rows", type=int, default=1024)
    parser.add_argument("--check-steps", type=int, default=2000)
    parser.add_argument("--env-rows", type=int, default=1024)
    args = parser.parse_args()
    if numba is None:
        print("numba is not installed: nothing to compare (pip install numba to run this evaluation)")
        return 0
    load = ", ".join(f"{x:.2f}" for x in _load())
    print(f"numba {numba.__version__}, numpy {np.__version__}; load average {load}")

    # compile (the first call), then bit identity on long random streams
    t0 = time.perf_counter()
    p_transition, p_row = pendulum_kernels()
    p_transition(np.zeros(2), np.zeros(2), np.zeros(2), 0.02, 1, "thesis")
    p_compile = time.perf_counter() - t0
    t0 = time.perf_counter()
    b_advance, b_step, b_distance = bicycle_kernels()
    s0 = B.standard_start(2)
    b_advance(_Config("thesis"), s0, np.zeros(2), np.zeros(2), np.zeros(2))
    b_step(s0, np.zeros(2), np.zeros(2))
    b_distance(s0.xf, s0.yf)
    b_compile = time.perf_counter() - t0
    print(f"compile (first call): pendulum {p_compile:.2f} s, bicycle {b_compile:.2f} s")

    rows, steps = args.check_rows, args.check_steps
    identical: dict[str, str | None] = {}
    p_fields = ("theta", "theta_dot", "reward", "terminated")
    for reward in ("thesis", "lspi"):
        stream = pendulum_stream(rows, steps, seed=1)
        identical[f"pendulum transition ({reward})"] = first_mismatch(
            pendulum_outputs(P.pendulum_transition, stream, reward), pendulum_outputs(p_transition, stream, reward),
            p_fields)
    b_fields = (*B.BicycleState._fields, "omega_d_dot", "distance", "reward", "fallen")
    for reward in ("thesis", "lspi", "randlov"):
        stream = bicycle_stream(rows, steps, seed=2)
        identical[f"bicycle advance ({reward})"] = first_mismatch(
            bicycle_outputs(numpy_advance, B.BicycleConfig(0.02, reward, False, "physical", None, [None]), stream),
            bicycle_outputs(b_advance, _Config(reward), stream), b_fields)
    env_actions = {"pendulum": np.random.default_rng(3).uniform(-1, 1, size=(steps, 64, 1)).astype(np.float32),
                   "bicycle": np.random.default_rng(4).uniform(-1, 1, size=(steps, 64, 2)).astype(np.float32)}
    identical["PendulumVectorEnv step"] = first_mismatch(
        env_outputs(P.PendulumVectorEnv(64), env_actions["pendulum"]),
        _patched_outputs(P, {"pendulum_transition": p_transition}, P.PendulumVectorEnv(64), env_actions["pendulum"]),
        ("obs", "reward", "terminated", "truncated"))
    identical["BicycleVectorEnv step"] = first_mismatch(
        env_outputs(B.BicycleVectorEnv(64), env_actions["bicycle"]),
        _patched_outputs(B, {"bicycle_step": b_step, "distance_to_goal": b_distance}, B.BicycleVectorEnv(64),
                         env_actions["bicycle"]), ("obs", "reward", "terminated", "truncated"))
    print(f"bit identity, {steps} steps × {rows} rows (vector envs: × 64 envs), restarts included:")
    for name, where in identical.items():
        print(f"  {name:34s} {'identical' if where is None else 'MISMATCH at ' + where}")

    # throughput of the physics alone
    print(f"\nphysics, M row-steps/s (median of {args.repeats} round-robin repeats):")
    print(f"  {'plant':9s} {'rows':>5s} {'numpy':>9s} {'numba':>9s} {'ratio':>7s} {'floats':>9s} {'numba/floats':>12s}")
    for n in args.sizes:
        cases = physics_cases(n, args.row_steps if n == 1 else max(20, args.work // n), p_transition, p_row, b_advance)
        rates = round_robin(cases, args.repeats)
        for plant in ("pendulum", "bicycle"):
            a, b = rates[f"{plant} numpy"], rates[f"{plant} numba"]
            line = f"  {plant:9s} {n:5d} {a / 1e6:9.3f} {b / 1e6:9.3f} {b / a:6.1f}x"
            if f"{plant} floats" in rates:
                fl = rates[f"{plant} floats"]
                line += f" {fl / 1e6:9.3f} {b / fl:11.2f}x"
            print(line)
        if "pendulum numba row" in rates:
            row_rate = rates["pendulum numba row"]
            print(f"  pendulum one row, the compiled _transition_row called from Python: {row_rate / 1e6:.3f} M/s "
                  f"({row_rate / rates['pendulum floats']:.2f}x the floats)")

    # what bounds both paths at large batches: a sine per element, numpy's loop against libm's (numba's)
    x = np.random.default_rng(8).uniform(-0.3, 0.3, size=args.env_rows)
    out = np.empty_like(x)
    sine_rows(x, out)
    sines = round_robin({"numpy": chain(lambda _: np.sin(x, out=out), None, 200, x.size),
                         "numba": chain(lambda _: sine_rows(x, out), None, 200, x.size)}, args.repeats)
    print(f"  a sine per element ({x.size} elements): numpy {1e9 / sines['numpy']:.1f} ns, numba (libm) "
          f"{1e9 / sines['numba']:.1f} ns; a pendulum row-step takes 8 sines and cosines (4 RK4 stages)")

    # the native vector envs' full step, with the batched physics swapped for the numba loop
    n = args.env_rows
    k = max(20, args.work // n)
    rng = np.random.default_rng(7)
    actions = {"pendulum": rng.uniform(-1, 1, size=(k, n, 1)).astype(np.float32),
               "bicycle": rng.uniform(-1, 1, size=(k, n, 2)).astype(np.float32)}
    envs = {"pendulum numpy": (P.PendulumVectorEnv(n), P, {}),
            "pendulum numba": (P.PendulumVectorEnv(n), P, {"pendulum_transition": p_transition}),
            "bicycle numpy": (B.BicycleVectorEnv(n), B, {}),
            "bicycle numba": (B.BicycleVectorEnv(n), B, {"bicycle_step": b_step, "distance_to_goal": b_distance})}
    for env, _, _ in envs.values():
        env.reset(seed=0)

    def env_case(name: str) -> Callable[[], float]:
        env, module, swaps = envs[name]
        acts = actions[name.split()[0]]

        def run() -> float:
            with contextlib.ExitStack() as stack:
                for key, value in swaps.items():
                    stack.enter_context(patched(module, key, value))
                for a in acts:
                    env.step(a)
            return k * n
        return run

    rates = round_robin({name: env_case(name) for name in envs}, args.repeats)
    print(f"\nvector env step at {n} envs, M env-steps/s (median of {args.repeats}):")
    for plant in ("pendulum", "bicycle"):
        a, b = rates[f"{plant} numpy"], rates[f"{plant} numba"]
        print(f"  {plant:9s} numpy {a / 1e6:7.3f}  numba {b / 1e6:7.3f}  ratio {b / a:5.2f}x")
    load = ", ".join(f"{x:.2f}" for x in _load())
    print(f"load average after the run: {load}")
    return 0


def _patched_outputs(module: types.ModuleType, swaps: dict[str, Any], env: Any,
                     actions: np.ndarray) -> Iterator[tuple[np.ndarray, ...]]:
    """:func:`env_outputs` with the module's functions swapped while each step runs."""
    it = env_outputs(env, actions)
    while True:
        with contextlib.ExitStack() as stack:
            for key, value in swaps.items():
                stack.enter_context(patched(module, key, value))
            try:
                out = next(it)
            except StopIteration:
                return
        yield tuple(np.copy(x) for x in out)


def _load() -> tuple[float, ...]:
    """The 1, 5 and 15 minute load averages (NaN where the system has none)."""
    try:
        return os.getloadavg()
    except OSError:
        return (float("nan"),) * 3


if __name__ == "__main__":
    sys.exit(main())
