"""Physics and env tests for the inverted pendulum (thesis §5.1, DESIGN §4).

The reference values are computed here in plain Python floats from the equation of the thesis,
independently of the package's (batched, in-place) implementation.
"""

import math

import numpy as np
import pytest
from gymnasium.wrappers import TimeLimit

from sb3_adelta.envs.pendulum import (
    PendulumEnv,
    PendulumVectorEnv,
    angular_acceleration,
    pendulum_transition,
    rk4_step,
)

# Constants of the thesis §5.1, written out again (not imported) so a wrong constant fails.
G, M_POLE, M_CART, L = 9.8, 2.0, 8.0, 0.5
A = 1.0 / (M_POLE + M_CART)
DEN0 = 4.0 * L / 3.0 - A * M_POLE * L  # denominator at θ = 0: 4l/3 − α m l
LAMBDA = math.sqrt(G / DEN0)  # unstable exponent of the linearised model


def hand_acc(th, w, u):
    """θ̈ = (g sin θ − α m l θ̇² sin(2θ)/2 − α cos θ u) / (4l/3 − α m l cos² θ), plain floats."""
    num = G * math.sin(th) - A * M_POLE * L * w * w * math.sin(2.0 * th) / 2.0 - A * math.cos(th) * u
    den = 4.0 * L / 3.0 - A * M_POLE * L * math.cos(th) ** 2
    return num / den


def hand_rk4(th, w, u, h):
    """One classical RK4 step of (θ, θ̇)' = (θ̇, θ̈), u held constant, plain floats."""
    k1_t, k1_w = w, hand_acc(th, w, u)
    k2_t, k2_w = w + 0.5 * h * k1_w, hand_acc(th + 0.5 * h * k1_t, w + 0.5 * h * k1_w, u)
    k3_t, k3_w = w + 0.5 * h * k2_w, hand_acc(th + 0.5 * h * k2_t, w + 0.5 * h * k2_w, u)
    k4_t, k4_w = w + h * k3_w, hand_acc(th + h * k3_t, w + h * k3_w, u)
    th_new = th + h / 6.0 * (k1_t + 2.0 * k2_t + 2.0 * k3_t + k4_t)
    w_new = w + h / 6.0 * (k1_w + 2.0 * k2_w + 2.0 * k3_w + k4_w)
    return th_new, w_new


def arr(*xs):
    return np.array(xs, dtype=np.float64)


# --------------------------------------------------------------------------- physics functions


def test_angular_acceleration_hand_computed():
    th, w, u = 0.3, -0.7, 20.0
    # written out once more, term by term
    num = 9.8 * math.sin(0.3) - 0.1 * 2.0 * 0.5 * 0.49 * math.sin(0.6) / 2.0 - 0.1 * math.cos(0.3) * 20.0
    den = 4.0 * 0.5 / 3.0 - 0.1 * 2.0 * 0.5 * math.cos(0.3) ** 2
    assert hand_acc(th, w, u) == pytest.approx(num / den, rel=1e-15)
    assert num / den == pytest.approx(1.6885, abs=1e-3)  # a sanity number, not a tautology
    got = angular_acceleration(arr(th), arr(w), arr(u))
    assert got.shape == (1,)
    assert got[0] == pytest.approx(num / den, rel=1e-13, abs=1e-14)


def test_angular_acceleration_matches_equation_on_a_grid():
    rng = np.random.default_rng(1)
    th = np.concatenate([rng.uniform(-1.6, 1.6, 200), [0.0, math.pi / 2, -math.pi / 2, 1.0]])
    w = np.concatenate([rng.uniform(-6, 6, 200), [3.0, 0.0, 2.0, -8.0]])
    u = np.concatenate([rng.uniform(-60, 60, 200), [0.0, 50.0, -50.0, 10.0]])
    got = angular_acceleration(th.copy(), w.copy(), u.copy())
    want = np.array([hand_acc(a, b, c) for a, b, c in zip(th, w, u, strict=True)])
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_angular_acceleration_does_not_modify_inputs():
    th, w, u = arr(0.3, -0.2), arr(1.0, 2.0), arr(5.0, -5.0)
    angular_acceleration(th, w, u)
    rk4_step(th, w, u, 0.02, 2)
    np.testing.assert_array_equal(th, [0.3, -0.2])
    np.testing.assert_array_equal(w, [1.0, 2.0])
    np.testing.assert_array_equal(u, [5.0, -5.0])


@pytest.mark.parametrize("dt", [0.02, 0.005])
def test_first_step_hand_computed_rk4(dt):
    th, w, force = 0.3, -0.7, 20.0
    want_th, want_w = hand_rk4(th, w, force, dt)
    # the step must actually move the state: a do-nothing integrator fails here
    assert abs(want_th - th) > 1e-3 and abs(want_w - w) > 1e-3

    got_th, got_w = rk4_step(arr(th), arr(w), arr(force), dt)
    assert got_th[0] == pytest.approx(want_th, rel=0, abs=1e-13)
    assert got_w[0] == pytest.approx(want_w, rel=0, abs=1e-13)

    env = PendulumEnv(noise=0.0, dt=dt, action_units="physical")
    obs, _ = env.reset(options={"state": (th, w)})
    obs, reward, terminated, truncated, info = env.step(np.array([force], dtype=np.float32))
    assert obs.dtype == np.float32 and obs.shape == (2,)
    np.testing.assert_allclose(obs, [want_th, want_w], rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(env.unwrapped.state, [want_th, want_w], rtol=0, atol=1e-13)
    assert info["force"] == force
    assert reward == pytest.approx(-abs(2 * want_th / math.pi), abs=1e-12)
    assert terminated is False and truncated is False


def test_env_substeps_use_rk4_substeps():
    env = PendulumEnv(noise=0.0, substeps=8, action_units="physical")
    env.reset(options={"state": (0.3, -0.7)})
    env.step(np.array([20.0], dtype=np.float32))
    th, w = 0.3, -0.7
    for _ in range(8):
        th, w = hand_rk4(th, w, 20.0, 0.02 / 8)
    np.testing.assert_allclose(env.unwrapped.state, [th, w], rtol=0, atol=1e-13)


def test_rk4_substeps_converge_at_fourth_order():
    th, w, u = arr(0.3), arr(-0.7), arr(20.0)
    ref = np.concatenate(rk4_step(th, w, u, 0.02, 256))
    one = np.concatenate(rk4_step(th, w, u, 0.02, 1))
    two = np.concatenate(rk4_step(th, w, u, 0.02, 2))
    s64 = np.concatenate(rk4_step(th, w, u, 0.02, 64))
    np.testing.assert_allclose(one, s64, rtol=0, atol=5e-8)  # RK4 at dt = 0.02 is ~1e-8 accurate
    np.testing.assert_allclose(s64, ref, rtol=0, atol=1e-13)
    assert np.all(np.abs(one - ref) > 1e-10)  # the substeps are really taken
    # local error O(h^5): halving h over the same interval shrinks the error 2^5 / 2 = 16 times
    ratio = np.abs(one - ref) / np.abs(two - ref)
    assert np.all((ratio > 12) & (ratio < 20)), ratio

    rng = np.random.default_rng(2)
    th, w, u = rng.uniform(-1.5, 1.5, 100), rng.uniform(-4, 4, 100), rng.uniform(-60, 60, 100)
    a = np.stack(rk4_step(th, w, u, 0.02, 1))
    b = np.stack(rk4_step(th, w, u, 0.02, 64))
    assert np.abs(a - b).max() < 1e-6  # larger θ̇ and force than above


# --------------------------------------------------------------------------- symmetry / equilibrium


def test_mirror_symmetry_batched_functions():
    rng = np.random.default_rng(3)
    th, w = rng.uniform(-1, 1, 64), rng.uniform(-2, 2, 64)
    mth, mw = -th, -w
    assert np.array_equal(angular_acceleration(th, w, w * 20), -angular_acceleration(mth, mw, -w * 20))
    for _ in range(500):
        u = rng.uniform(-60, 60, 64)
        th, w, r, term = pendulum_transition(th, w, u, 0.02, 1, "thesis")
        mth, mw, mr, mterm = pendulum_transition(mth, mw, -u, 0.02, 1, "thesis")
        assert np.array_equal(mth, -th) and np.array_equal(mw, -w)
        assert np.array_equal(mr, r) and np.array_equal(mterm, term)
    assert np.abs(th).max() > 1.0  # the trajectories went somewhere


def test_mirror_symmetry_env():
    rng = np.random.default_rng(4)
    env, mirror = PendulumEnv(noise=0.0), PendulumEnv(noise=0.0)
    state = rng.uniform(-0.2, 0.2, 2)
    obs, _ = env.reset(options={"state": state})
    mobs, _ = mirror.reset(options={"state": -state})
    falls = 0
    for _ in range(1000):
        a = rng.uniform(-0.5, 0.5, 1).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        mobs, mr, mterm, mtrunc, minfo = mirror.step(-a)
        np.testing.assert_array_equal(mobs, -obs)
        np.testing.assert_array_equal(mirror.unwrapped.state, -env.unwrapped.state)
        assert (mr, mterm, mtrunc, minfo["force"]) == (r, term, trunc, -info["force"])
        if term:
            falls += 1
            state = rng.uniform(-0.2, 0.2, 2)
            env.reset(options={"state": state})
            mirror.reset(options={"state": -state})
    assert falls >= 1


def test_upright_rest_is_an_equilibrium():
    env = PendulumEnv(noise=0.0)
    obs, _ = env.reset(options={"state": (0.0, 0.0)})
    zero = np.zeros(1, dtype=np.float32)
    for _ in range(3000):
        obs, r, term, trunc, info = env.step(zero)
        assert r == 0.0 and not term and not trunc and info["force"] == 0.0
    np.testing.assert_array_equal(env.unwrapped.state, [0.0, 0.0])
    np.testing.assert_array_equal(obs, [0.0, 0.0])

    venv = PendulumVectorEnv(num_envs=16, noise=0.0)
    venv.reset(options={"state": (0.0, 0.0)})
    for _ in range(500):
        venv.step(np.zeros((16, 1), dtype=np.float32))
    assert np.all(venv.theta == 0.0) and np.all(venv.theta_dot == 0.0)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_tiny_perturbation_falls_to_its_side(sign):
    env = PendulumEnv(noise=0.0)
    theta0 = sign * 1e-9
    env.reset(options={"state": (theta0, 0.0)})
    # linear model θ = θ0 cosh(λt): reaches π/2 after acosh((π/2)/1e-9)/λ seconds
    predicted = math.acosh((math.pi / 2) / 1e-9) / LAMBDA / 0.02
    step, term = 0, False
    while not term and step < 2000:
        obs, r, term, _, _ = env.step(np.zeros(1, dtype=np.float32))
        step += 1
    assert term, "the upright position must be unstable"
    assert np.sign(obs[0]) == sign and abs(obs[0]) > math.pi / 2 and r == -1.0
    assert 0.85 * predicted < step < 1.1 * predicted, (step, predicted)


def test_small_angle_growth_matches_linearised_model():
    # start on the unstable eigenvector of θ̈ = λ² θ: θ(t) = θ0 exp(λt)
    theta0 = 1e-6
    env = PendulumEnv(noise=0.0)
    env.reset(options={"state": (theta0, LAMBDA * theta0)})
    thetas = [theta0]
    for _ in range(100):
        env.step(np.zeros(1, dtype=np.float32))
        thetas.append(env.unwrapped.state[0])
    thetas = np.array(thetas)
    t = 0.02 * np.arange(101)
    np.testing.assert_allclose(thetas, theta0 * np.exp(LAMBDA * t), rtol=1e-4)
    lam_est = math.log(thetas[100] / thetas[50]) / (50 * 0.02)
    assert lam_est == pytest.approx(LAMBDA, rel=1e-4)
    assert env.unwrapped.state[1] / env.unwrapped.state[0] == pytest.approx(LAMBDA, rel=1e-4)
    # a textbook cart-pole with the pole length halved or l/3 would give a different λ
    assert LAMBDA == pytest.approx(4.1587, abs=1e-3)


def test_small_force_linear_response():
    u = np.array([0.01, -0.5, 3.0, 0.2])
    beta = A / DEN0
    # at θ = 0 (any θ̇: sin θ = 0 kills the θ̇² term) θ̈ = −α u / (4l/3 − α m l) exactly
    got = angular_acceleration(np.zeros(4), np.array([0.0, 0.0, 0.0, 2.0]), u)
    np.testing.assert_allclose(got, -beta * u, rtol=1e-14)
    # near θ = 0: θ̈ ≈ (g θ − α u)/(4l/3 − α m l)
    th = np.array([1e-4, -2e-4, 5e-5, 0.0])
    np.testing.assert_allclose(
        angular_acceleration(th, np.zeros(4), u), (G * th - A * u) / DEN0, rtol=1e-6, atol=1e-12
    )
    # the trajectory under a small constant force: θ(t) = (β u / λ²)(1 − cosh λt)
    env = PendulumEnv(noise=0.0, action_units="physical")
    env.reset(options={"state": (0.0, 0.0)})
    force = 1 / 64  # exact in float32; θ stays ~5e-3, where the linear model holds to ~1e-5
    for _ in range(50):
        env.step(np.array([force], dtype=np.float32))
    want = beta * force / LAMBDA**2 * (1 - math.cosh(LAMBDA * 1.0))
    assert want < -4e-3  # a push to the right tilts the pole to negative θ
    assert env.unwrapped.state[0] == pytest.approx(want, rel=1e-4)


# --------------------------------------------------------------------------- reward


def test_thesis_reward_and_termination():
    env = PendulumEnv(noise=0.0)
    env.reset(options={"state": (0.4, 0.0)})
    obs, r, term, trunc, _ = env.step(np.zeros(1, dtype=np.float32))
    assert type(r) is float and type(term) is bool and type(trunc) is bool
    theta = env.unwrapped.state[0]
    assert theta > 0.4 and not term
    assert r == pytest.approx(-abs(2 * theta / math.pi), rel=1e-14)
    assert -0.27 < r < -0.25
    for sign in (1.0, -1.0):
        env.reset(options={"state": (sign * 1.55, sign * 3.0)})
        _, r, term, trunc, _ = env.step(np.zeros(1, dtype=np.float32))
        assert abs(env.unwrapped.state[0]) > math.pi / 2
        assert (r, term, trunc) == (-1.0, True, False)


def test_thesis_reward_along_a_trajectory():
    rng = np.random.default_rng(5)
    env = PendulumEnv(noise=10.0)
    env.reset(seed=5)
    seen_term = 0
    for _ in range(800):
        _, r, term, _, _ = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
        theta = env.unwrapped.state[0]
        assert term == (abs(theta) > math.pi / 2)
        assert r == (-1.0 if term else pytest.approx(-abs(2 * theta / math.pi), rel=1e-14))
        if term:
            seen_term += 1
            env.reset()
    assert seen_term >= 2


def test_lspi_reward():
    env = PendulumEnv(noise=0.0, reward="lspi")
    env.reset(options={"state": (0.4, 0.0)})
    _, r, term, _, _ = env.step(np.zeros(1, dtype=np.float32))
    assert (r, term) == (0.0, False)
    env.reset(options={"state": (-1.55, -3.0)})
    _, r, term, _, _ = env.step(np.zeros(1, dtype=np.float32))
    assert (r, term) == (-1.0, True)
    venv = PendulumVectorEnv(num_envs=2, noise=0.0, reward="lspi")
    venv.reset(options={"state": [[0.4, 0.0], [1.55, 3.0]]})
    _, r, term, _, _ = venv.step(np.zeros((2, 1), dtype=np.float32))
    np.testing.assert_array_equal(r, [0.0, -1.0])
    np.testing.assert_array_equal(term, [False, True])


# --------------------------------------------------------------------------- noise


def test_noise_is_uniform_on_the_noise_range():
    env = PendulumEnv(noise=10.0)
    env.reset(seed=11)
    forces = []
    for _ in range(4000):
        _, _, term, _, info = env.step(np.zeros(1, dtype=np.float32))
        forces.append(info["force"])
        if term:
            env.reset()
    f = np.array(forces)
    assert f.min() >= -10.0 and f.max() <= 10.0
    assert f.min() < -9.9 and f.max() > 9.9
    assert abs(f.mean()) < 0.5  # standard error 0.09
    assert f.var() == pytest.approx(100 / 3, abs=2.5)  # standard error 0.47
    counts, _ = np.histogram(f, bins=10, range=(-10, 10))
    assert np.all(np.abs(counts - 400) < 100), counts  # flat, not bell-shaped
    # excess kurtosis of a uniform is -1.2 (a normal's is 0)
    z = (f - f.mean()) / f.std()
    assert np.mean(z**4) - 3 == pytest.approx(-1.2, abs=0.15)


def test_noise_is_added_to_the_commanded_force():
    env = PendulumEnv(noise=10.0, action_units="physical")
    env.reset(seed=12)
    diffs = []
    for _ in range(500):
        _, _, term, _, info = env.step(np.array([20.0], dtype=np.float32))
        diffs.append(info["force"] - 20.0)
        if term:
            env.reset()
    d = np.array(diffs)
    assert d.min() >= -10.0 and d.max() <= 10.0 and d.std() > 4.0


def test_noise_off_gives_the_commanded_force():
    rng = np.random.default_rng(13)
    env = PendulumEnv(noise=0.0)
    env.reset(seed=13)
    for _ in range(300):
        a = rng.uniform(-1, 1, 1).astype(np.float32)
        _, _, term, _, info = env.step(a)
        assert info["force"] == float(a[0]) * 50.0
        if term:
            env.reset()


# --------------------------------------------------------------------------- vector env vs single env


def _balance(obs, episode):
    """Even episodes: a PD controller that balances (until truncation); odd: push until it falls."""
    if episode % 2:
        return np.array([1.0], dtype=np.float32)
    u = (298.0 * obs[0] + 80.0 * obs[1]) / 50.0
    return np.array([np.clip(u, -1.0, 1.0)], dtype=np.float32)


def test_vector_env_with_one_row_equals_single_env_noise_on():
    horizon = 60
    venv = PendulumVectorEnv(num_envs=1, max_episode_steps=horizon, noise=10.0)
    env = TimeLimit(PendulumEnv(noise=10.0), horizon)
    vobs, _ = venv.reset(seed=21)
    obs, _ = env.reset(seed=21)
    np.testing.assert_array_equal(vobs[0], obs)
    done, episode, n_term, n_trunc = False, 0, 0, 0
    for _ in range(400):
        a = _balance(obs, episode)
        vobs, vr, vterm, vtrunc, vinfo = venv.step(a[None])
        if done:  # the vector env resets on this step and ignores the action
            obs, _ = env.reset()
            episode += 1
            assert (vr[0], vterm[0], vtrunc[0]) == (0.0, False, False)
            assert not vinfo["_force"][0]
        else:
            obs, r, term, trunc, info = env.step(a)
            assert (vr[0], vterm[0], vtrunc[0]) == (r, term, trunc)
            assert vinfo["force"][0] == info["force"]
            n_term += term
            n_trunc += trunc
        np.testing.assert_array_equal(vobs[0], obs)
        np.testing.assert_array_equal([venv.theta[0], venv.theta_dot[0]], env.unwrapped.state)
        done = bool(vterm[0] or vtrunc[0])
    assert n_term >= 2 and n_trunc >= 2, (n_term, n_trunc)


def test_vector_env_rows_equal_single_envs_noise_off():
    n, steps = 12, 300
    rng = np.random.default_rng(22)
    starts = np.column_stack([rng.uniform(-1.0, 1.0, n), rng.uniform(-1.0, 1.0, n)])
    starts[:4] = rng.uniform(-0.1, 0.1, (4, 2))
    venv = PendulumVectorEnv(num_envs=n, noise=0.0, init_range=0.1)
    vobs, _ = venv.reset(seed=0, options={"state": starts})
    singles = [PendulumEnv(noise=0.0) for _ in range(n)]
    for k, env in enumerate(singles):
        obs, _ = env.reset(options={"state": starts[k]})
        np.testing.assert_array_equal(obs, vobs[k])
    alive = np.ones(n, dtype=bool)
    for _ in range(steps):
        pd = np.clip((298.0 * vobs[:, 0] + 80.0 * vobs[:, 1]) / 50.0 + rng.uniform(-0.2, 0.2, n), -1, 1)
        acts = np.where(np.arange(n) < 4, pd, rng.uniform(-1, 1, n)).astype(np.float32)[:, None]
        vobs, vr, vterm, vtrunc, _ = venv.step(acts)
        for k in np.flatnonzero(alive):
            obs, r, term, trunc, _ = singles[k].step(acts[k])
            np.testing.assert_array_equal(vobs[k], obs)
            np.testing.assert_array_equal([venv.theta[k], venv.theta_dot[k]], singles[k].unwrapped.state)
            assert (vr[k], vterm[k], vtrunc[k]) == (r, term, trunc)
            if term:
                alive[k] = False
    assert alive[:4].all() and not alive.all()  # some rows balanced all along, some fell


def test_same_seed_same_trajectory_different_seed_different():
    def run(seed):
        env = PendulumEnv()
        obs, _ = env.reset(seed=seed)
        traj, rng = [obs], np.random.default_rng(0)
        for _ in range(200):
            obs, r, term, _, info = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
            traj.append(np.array([*obs, r, info["force"]]))
            if term:
                traj.append(env.reset()[0])
        return np.concatenate(traj)

    a, b, c = run(7), run(7), run(8)
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)
    assert not np.array_equal(a[:2], c[:2])  # the random starts differ

    def run_vec(seed):
        venv = PendulumVectorEnv(num_envs=4)
        out = [venv.reset(seed=seed)[0]]
        for _ in range(100):
            out.append(venv.step(np.zeros((4, 1), dtype=np.float32))[0])
        return np.stack(out)

    np.testing.assert_array_equal(run_vec(7), run_vec(7))
    assert not np.array_equal(run_vec(7), run_vec(8))


# --------------------------------------------------------------------------- vector autoreset


def test_vector_autoreset_next_step():
    def make():
        venv = PendulumVectorEnv(num_envs=3, noise=0.0, init_range=0.05)
        venv.reset(seed=3, options={"state": [[1.55, 3.0], [0.0, 0.0], [0.01, 0.0]]})
        return venv

    venv, twin = make(), make()
    zero = np.zeros((3, 1), dtype=np.float32)
    _, r, term, trunc, _ = venv.step(zero)
    twin.step(zero)
    np.testing.assert_array_equal(term, [True, False, False])
    assert r[0] == -1.0
    th2, w2 = hand_rk4(0.01, 0.0, 0.0, 0.02)

    obs, r, term, trunc, info = venv.step(np.array([[1.0], [0.0], [0.0]], dtype=np.float32))
    tobs, *_ = twin.step(np.array([[-1.0], [0.0], [0.0]], dtype=np.float32))
    # row 0 restarted: reward 0, not done, a fresh start within ±init_range, its action ignored
    assert (r[0], term[0], trunc[0]) == (0.0, False, False)
    assert np.all(np.abs(obs[0]) <= 0.05) and np.any(obs[0] != 0)
    np.testing.assert_array_equal(tobs, obs)
    assert not info["_force"][0] and info["force"][0] == 0.0 and info["_force"][1:].all()
    # the other rows just kept stepping
    np.testing.assert_array_equal(obs[1], [0.0, 0.0])
    th, w = hand_rk4(*hand_rk4(0.01, 0.0, 0.0, 0.02), 0.0, 0.02)
    assert venv.theta[2] == pytest.approx(th, abs=1e-14) and venv.theta_dot[2] == pytest.approx(w, abs=1e-14)

    # and row 0 steps on from its new start with the action it is given
    start = (venv.theta[0], venv.theta_dot[0])
    venv.step(np.array([[0.5], [0.0], [0.0]], dtype=np.float32))
    want = hand_rk4(*start, 25.0, 0.02)
    assert venv.theta[0] == pytest.approx(want[0], abs=1e-14)
    assert venv.theta_dot[0] == pytest.approx(want[1], abs=1e-14)


def test_vector_truncation_at_max_episode_steps():
    venv = PendulumVectorEnv(num_envs=2, noise=0.0, max_episode_steps=5, init_range=0.01)
    venv.reset(seed=0, options={"state": [[1.55, 3.0], [0.0, 0.0]]})
    terms, truncs, rewards = [], [], []
    for _ in range(12):
        _, r, term, trunc, _ = venv.step(np.zeros((2, 1), dtype=np.float32))
        terms.append(term.copy())
        truncs.append(trunc.copy())
        rewards.append(r.copy())
    terms, truncs, rewards = np.array(terms), np.array(truncs), np.array(rewards)
    # row 0: falls at step 1, restarts at step 2, truncated 5 steps later (step 7), restarts at 8
    # row 1: at rest, truncated at steps 5 and 11, restarted at steps 6 and 12
    np.testing.assert_array_equal(np.flatnonzero(terms[:, 0]) + 1, [1])
    np.testing.assert_array_equal(np.flatnonzero(truncs[:, 0]) + 1, [7])
    np.testing.assert_array_equal(np.flatnonzero(truncs[:, 1]) + 1, [5, 11])
    assert not terms[:, 1].any()
    assert rewards[1, 0] == 0.0 and rewards[7, 0] == 0.0 and rewards[5, 1] == 0.0


def test_single_env_truncation_is_left_to_time_limit():
    env = PendulumEnv(noise=0.0)
    env.reset(options={"state": (0.0, 0.0)})
    for _ in range(200):
        _, _, _, trunc, _ = env.step(np.zeros(1, dtype=np.float32))
        assert trunc is False


# --------------------------------------------------------------------------- reset / action units


def test_reset_state_option_is_exact():
    state = np.array([0.123456789012345, -0.987654321098765])
    env = PendulumEnv()
    obs, info = env.reset(seed=0, options={"state": state})
    assert obs.dtype == np.float32 and info == {}
    np.testing.assert_array_equal(obs, state.astype(np.float32))
    np.testing.assert_array_equal(env.unwrapped.state, state)
    state[0] = 1.0  # the env keeps its own copy
    assert env.unwrapped.state[0] == 0.123456789012345
    env.reset(options={"state": (math.pi / 2, 0.0)})  # the boundary is allowed
    assert env.unwrapped.state[0] == math.pi / 2

    venv = PendulumVectorEnv(num_envs=3)
    rows = np.array([[0.1, 0.2], [-0.3, 0.4], [0.5, -0.6]])
    vobs, _ = venv.reset(seed=0, options={"state": rows})
    np.testing.assert_array_equal(vobs, rows.astype(np.float32))
    np.testing.assert_array_equal(venv.theta, rows[:, 0])
    np.testing.assert_array_equal(venv.theta_dot, rows[:, 1])
    vobs, _ = venv.reset(options={"state": (0.25, -0.5)})  # one state for every row
    np.testing.assert_array_equal(vobs, np.tile(np.float32([0.25, -0.5]), (3, 1)))


def test_random_start_within_init_range():
    env = PendulumEnv(init_range=0.05)
    starts = np.array([env.reset(seed=s)[0] for s in range(200)])
    assert np.all(np.abs(starts) <= 0.05)
    assert starts.min() < -0.04 and starts.max() > 0.04  # uniform over the range, both coordinates
    assert np.all(np.abs(starts.mean(axis=0)) < 0.01)
    venv = PendulumVectorEnv(num_envs=500)
    vobs, _ = venv.reset(seed=0)
    assert np.all(np.abs(vobs) <= 0.2) and vobs.min() < -0.19 and vobs.max() > 0.19


def test_newtons_and_normalized_units_give_the_same_physics():
    newtons = PendulumEnv(action_units="physical", max_force=50.0)
    normalized = PendulumEnv(action_units="normalized", max_force=50.0)
    assert (newtons.action_space.low[0], newtons.action_space.high[0]) == (-50.0, 50.0)
    assert (normalized.action_space.low[0], normalized.action_space.high[0]) == (-1.0, 1.0)
    newtons.reset(seed=31)
    normalized.reset(seed=31)
    rng = np.random.default_rng(31)
    for _ in range(300):
        a = rng.integers(-64, 65) / 64.0  # exact in float32, times 50 exact too
        o1, r1, t1, _, i1 = newtons.step(np.array([50.0 * a], dtype=np.float32))
        o2, r2, t2, _, i2 = normalized.step(np.array([a], dtype=np.float32))
        np.testing.assert_array_equal(o1, o2)
        assert (r1, t1, i1["force"]) == (r2, t2, i2["force"])
        if t1:
            newtons.reset()
            normalized.reset()
    for env, action in ((PendulumEnv(noise=0.0, max_force=100.0), 1.0),
                        (PendulumEnv(noise=0.0, max_force=100.0, action_units="physical"), 100.0)):
        env.reset(seed=0)
        assert env.step(np.array([action], dtype=np.float32))[4]["force"] == 100.0


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize("cls", [PendulumEnv, PendulumVectorEnv])
@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"max_force": 0.0}, "max_force"),
        ({"max_force": -5.0}, "max_force"),
        ({"max_force": float("nan")}, "max_force"),
        ({"max_force": float("inf")}, "max_force"),
        ({"noise": -1.0}, "noise"),
        ({"noise": float("nan")}, "noise"),
        ({"dt": 0.0}, "dt"),
        ({"dt": -0.02}, "dt"),
        ({"reward": "foo"}, "reward"),
        ({"substeps": 0}, "substeps"),
        ({"substeps": 1.5}, "substeps"),
        ({"init_range": -0.1}, "init_range"),
        ({"init_range": 2.0}, "init_range"),
        ({"action_units": "foo"}, "action_units"),
        ({"render_mode": "human"}, "render_mode"),
    ],
)
def test_bad_kwargs_raise(cls, kwargs, name):
    with pytest.raises(ValueError, match=name):
        cls(**kwargs)


@pytest.mark.parametrize(
    "kwargs, name", [({"num_envs": 0}, "num_envs"), ({"max_episode_steps": 0}, "max_episode_steps")]
)
def test_bad_vector_kwargs_raise(kwargs, name):
    with pytest.raises(ValueError, match=name):
        PendulumVectorEnv(**kwargs)


@pytest.mark.parametrize(
    "units, action",
    [("normalized", 1.0001), ("normalized", -1.5), ("normalized", float("nan")), ("physical", 50.5),
     ("physical", float("-inf"))],
)
def test_out_of_range_actions_raise(units, action):
    env = PendulumEnv(action_units=units, noise=0.0)
    env.reset(options={"state": (0.0, 0.0)})
    with pytest.raises(ValueError, match="action"):
        env.step(np.array([action], dtype=np.float32))
    np.testing.assert_array_equal(env.unwrapped.state, [0.0, 0.0])  # nothing was stepped
    bound = 1.0 if units == "normalized" else 50.0
    env.step(np.array([bound], dtype=np.float32))  # the bounds themselves are fine
    env.step(np.array([-bound], dtype=np.float32))

    venv = PendulumVectorEnv(num_envs=3, action_units=units)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        venv.step(np.array([[0.0], [action], [0.0]], dtype=np.float32))


def test_wrong_action_shape_raises():
    env = PendulumEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(2, dtype=np.float32))
    venv = PendulumVectorEnv(num_envs=3)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((2, 1), dtype=np.float32))


@pytest.mark.parametrize("state", [(0.1, 0.2, 0.3), [[0.1, 0.2], [0.3, 0.4]], (float("nan"), 0.0), (2.0, 0.0)])
def test_bad_state_option_raises(state):
    with pytest.raises(ValueError, match="state"):
        PendulumEnv().reset(options={"state": state})


@pytest.mark.parametrize("state", [np.zeros((2, 2)), np.zeros((3, 3)), np.zeros(3)])
def test_bad_vector_state_option_raises(state):
    with pytest.raises(ValueError, match="state"):
        PendulumVectorEnv(num_envs=3).reset(options={"state": state})


# --------------------------------------------------------------------------- rendering

POLE = np.array([202, 152, 101], dtype=np.uint8)
PUSH_RIGHT = np.array([200, 60, 60], dtype=np.uint8)


def _pole_columns(frame):
    return np.nonzero(np.all(frame[:270] == POLE, axis=-1))[1]


def test_render_rgb_array():
    env = PendulumEnv(render_mode="rgb_array", noise=0.0)
    env.reset(options={"state": (0.5, 0.0)})
    right = env.render()
    assert right.dtype == np.uint8 and right.shape == (400, 600, 3)
    cols = _pole_columns(right)
    assert len(cols) > 500 and np.mean(cols > 305) > 0.9  # leaning to +θ: drawn to the right

    env.reset(options={"state": (-0.5, 0.0)})
    left = env.render()
    assert not np.array_equal(left, right)
    cols = _pole_columns(left)
    assert len(cols) > 500 and np.mean(cols < 295) > 0.9

    env.reset(options={"state": (0.0, 0.0)})
    up = env.render()
    cols = _pole_columns(up)
    assert np.all(np.abs(cols - 300) <= 6)

    env.reset(options={"state": (0.1, 0.0)})
    before = env.render()
    env.step(np.array([1.0], dtype=np.float32))
    after = env.render()
    assert not np.array_equal(before, after)
    bar = np.nonzero(np.all(after[300:] == PUSH_RIGHT, axis=-1))[1]
    assert len(bar) > 0 and bar.min() >= 299  # the force bar points the way the cart is pushed

    with pytest.warns(UserWarning, match="render_mode"):
        assert PendulumEnv().render() is None

    venv = PendulumVectorEnv(num_envs=2, render_mode="rgb_array")
    venv.reset(options={"state": [[0.5, 0.0], [-0.5, 0.0]]})
    frames = venv.render()
    assert len(frames) == 2
    np.testing.assert_array_equal(frames[0], right)
    np.testing.assert_array_equal(frames[1], left)


# --------------------------------------------------------------------------- one-row path


@pytest.mark.parametrize("reward, substeps", [("thesis", 1), ("lspi", 3)])
def test_one_row_transition_is_the_batched_one_bit_for_bit(reward, substeps):
    from sb3_adelta.envs.pendulum import _transition_row

    rng = np.random.default_rng(40)
    n = 20_000  # states well past the fall angle and fast spins too
    theta, theta_dot, u = rng.uniform(-2.0, 2.0, n), rng.uniform(-20.0, 20.0, n), rng.uniform(-60.0, 60.0, n)
    th, thd, r, term = pendulum_transition(theta, theta_dot, u, 0.02, substeps, reward)
    rows = [_transition_row(a, b, c, 0.02, substeps, reward)
            for a, b, c in zip(theta.tolist(), theta_dot.tolist(), u.tolist(), strict=True)]
    np.testing.assert_array_equal(np.array([row[0] for row in rows]), th)
    np.testing.assert_array_equal(np.array([row[1] for row in rows]), thd)
    np.testing.assert_array_equal(np.array([row[2] for row in rows]), r)
    np.testing.assert_array_equal(np.array([row[3] for row in rows]), term)
    assert term.any() and not term.all()


def test_single_env_long_stream_equals_the_batched_plant():
    from sb3_adelta.envs.pendulum import PendulumPlant

    env = PendulumEnv(noise=10.0)
    plant = PendulumPlant(env.config, 1)
    actions = np.random.default_rng(41).uniform(-1.0, 1.0, size=(6_000, 1)).astype(np.float32)
    obs, _ = env.reset(seed=42)
    plant_rng, episodes = np.random.default_rng(42), 0
    plant.start(plant_rng, np.arange(1))  # the same draws as reset(seed=42)
    np.testing.assert_array_equal(plant.observation()[0], obs)
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        reward, terminated, _ = plant.step(a[None], plant_rng)
        np.testing.assert_array_equal(plant.observation()[0], obs)
        assert (float(reward[0]), bool(terminated[0]), trunc) == (r, term, False)
        assert info["force"] == plant.force[0] and info["action"].tolist() == plant.commanded.tolist()
        if term:
            episodes += 1
            obs, _ = env.reset()
            plant.start(plant_rng, np.arange(1))
    assert episodes >= 10


def test_single_env_steps_a_diverged_state_as_the_batched_plant():
    env = PendulumEnv(noise=0.0)
    env.reset(seed=0)
    env.state = (np.inf, 0.0)  # math.sin(inf) raises; the batched path gives NaN and ends the episode
    with np.errstate(invalid="ignore"):
        obs, r, term, _, _ = env.step(np.zeros(1, dtype=np.float32))
    assert np.isnan(obs).all() and (r, term) == (-1.0, True)


@pytest.mark.parametrize("action", [np.zeros(2), np.zeros((1, 2)), np.array([np.nan]), np.array([[1.5]]), 0.5])
def test_single_env_rejects_actions_as_the_batched_plant(action):
    env = PendulumEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must") as single:
        env.step(action)
    with pytest.raises(ValueError, match="action must") as batched:
        env.config.forces(action, 1)
    assert str(single.value) == str(batched.value)


# --------------------------------------------------------------------------- a frozen batched step
# The vector env's step as its arithmetic stood when first measured, operation for operation (the
# package's may reorder its temporaries, never its floating-point operations): a fixed second answer.

def _frozen_acc(theta, theta_dot, alpha_u):
    aml = (1.0 / (M_POLE + M_CART)) * M_POLE * L
    sin, cos = np.sin(theta), np.cos(theta)
    coupling = theta_dot * theta_dot * aml * sin
    coupling = (coupling + alpha_u) * cos
    num = sin * G - coupling
    den = cos * cos * -aml + 4.0 * L / 3.0
    return num / den


def _frozen_rk4(theta, theta_dot, u, dt, substeps):
    h = dt / substeps
    alpha_u = (1.0 / (M_POLE + M_CART)) * u
    for _ in range(substeps):
        k1_w = _frozen_acc(theta, theta_dot, alpha_u)
        k2_t = theta_dot + (0.5 * h) * k1_w
        k2_w = _frozen_acc(theta + (0.5 * h) * theta_dot, k2_t, alpha_u)
        k3_t = theta_dot + (0.5 * h) * k2_w
        k3_w = _frozen_acc(theta + (0.5 * h) * k2_t, k3_t, alpha_u)
        k4_t = theta_dot + h * k3_w
        k4_w = _frozen_acc(theta + h * k3_t, k4_t, alpha_u)
        sum_t = ((k2_t + k3_t) * 2.0 + theta_dot) + k4_t
        sum_w = ((k2_w + k3_w) * 2.0 + k1_w) + k4_w
        theta, theta_dot = theta + (h / 6.0) * sum_t, theta_dot + (h / 6.0) * sum_w
    return theta, theta_dot


class FrozenPendulumVector:
    """n rows stepped by the frozen arithmetic, with next-step autoreset, drawing as the env draws."""

    def __init__(self, n, max_episode_steps, noise, reward, substeps, scale, init_range=0.2):
        self.n, self.max_steps, self.noise, self.reward = n, max_episode_steps, noise, reward
        self.substeps, self.scale, self.init_range = substeps, scale, init_range

    def reset(self, seed):
        from gymnasium.utils.seeding import np_random
        self.rng = np_random(seed)[0]
        start = self.rng.uniform(-self.init_range, self.init_range, size=(self.n, 2))
        self.theta, self.theta_dot = start[:, 0].copy(), start[:, 1].copy()
        self.steps, self.done = np.zeros(self.n, np.int64), np.zeros(self.n, bool)
        return np.stack([self.theta, self.theta_dot], axis=1).astype(np.float32)

    def step(self, actions):
        rows, live = np.flatnonzero(self.done), ~self.done
        commanded = np.asarray(actions, np.float64).reshape(self.n) * self.scale
        force = commanded
        if self.noise > 0:
            noise = np.zeros(self.n)
            noise[live] = self.rng.uniform(-self.noise, self.noise, size=int(live.sum()))
            force = commanded + noise
        self.theta, self.theta_dot = _frozen_rk4(self.theta, self.theta_dot, force, 0.02, self.substeps)
        fell = ~((np.abs(self.theta) <= math.pi / 2) & np.isfinite(self.theta_dot))
        reward = np.where(fell, -1.0, np.abs(self.theta) * (-2.0 / math.pi) if self.reward == "thesis" else 0.0)
        self.steps += 1
        if len(rows):
            start = self.rng.uniform(-self.init_range, self.init_range, size=(len(rows), 2))
            self.theta[rows], self.theta_dot[rows], self.steps[rows] = start[:, 0], start[:, 1], 0
            reward[rows], fell[rows] = 0.0, False
            force, commanded = force.copy(), commanded.copy()
            force[rows] = commanded[rows] = 0.0
        truncated = self.steps >= self.max_steps
        self.done = fell | truncated
        obs = np.stack([self.theta, self.theta_dot], axis=1).astype(np.float32)
        return obs, reward, fell, truncated, {"force": force, "action": commanded[:, None], "_force": live}


@pytest.mark.parametrize("units, noise, reward, substeps", [
    ("physical", 10.0, "thesis", 1), ("normalized", 10.0, "lspi", 2), ("normalized", 0.0, "thesis", 1),
])
def test_vector_env_long_stream_equals_the_frozen_arithmetic(units, noise, reward, substeps):
    n, steps = 48, 1500
    venv = PendulumVectorEnv(n, max_episode_steps=60, noise=noise, reward=reward, substeps=substeps,
                             action_units=units)
    bound = 50.0 if units == "physical" else 1.0
    frozen = FrozenPendulumVector(n, 60, noise, reward, substeps, 1.0 if units == "physical" else 50.0)
    np.testing.assert_array_equal(venv.reset(seed=3)[0], frozen.reset(3))
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(steps):
        actions = rng.uniform(-bound, bound, size=(n, 1)).astype(np.float32)
        got, want = venv.step(actions), frozen.step(actions)
        for g, w in zip(got[:4], want[:4], strict=True):
            np.testing.assert_array_equal(g, w)
            assert g.dtype == w.dtype
        for key, w in want[4].items():
            np.testing.assert_array_equal(got[4][key], w)
        np.testing.assert_array_equal(venv.theta.view(np.int64), frozen.theta.view(np.int64))  # to the bit
        np.testing.assert_array_equal(venv.theta_dot.view(np.int64), frozen.theta_dot.view(np.int64))
        ends += int(got[2].sum() + got[3].sum())
    assert ends > 500  # falls and truncations: the stream went through many autoresets


def test_vector_env_returns_arrays_the_next_step_leaves_alone():
    # as gymnasium's vector envs (SyncVectorEnv's copy=True, CartPoleVectorEnv): a step's arrays are the caller's
    venv = PendulumVectorEnv(8, max_episode_steps=5, action_units="physical")
    venv.reset(seed=0)
    rng = np.random.default_rng(0)
    kept = []
    for _ in range(30):
        out = venv.step(rng.uniform(-50, 50, size=(8, 1)).astype(np.float32))
        kept.append((out, [np.copy(x) for x in out[:4]], {k: np.copy(v) for k, v in out[4].items()}))
    for (*arrays, info), copies, info_copy in kept:
        for got, want in zip(arrays, copies, strict=True):
            np.testing.assert_array_equal(got, want)
        for key, value in info_copy.items():
            np.testing.assert_array_equal(info[key], value)
