"""Physics and env tests for the bicycle (Randløv & Alstrøm 1998; thesis §5.2, DESIGN §4).

The reference step is transcribed here once more, in plain Python ``math`` floats, from the
original C simulator's ``bike()``, independently of the package's batched numpy implementation.
"""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

from sb3_adelta.envs import bicycle as bicycle_module
from sb3_adelta.envs.bicycle import (
    BicycleEnv,
    BicycleState,
    BicycleVectorEnv,
    angle_to_goal,
    bicycle_step,
    distance_to_goal,
    randlov_angle_to_goal,
    standard_start,
)

# Constants of Randløv & Alstrøm, written out again (not imported) so a wrong constant fails.
DT, V, G = 0.01, 10.0 / 3.6, 9.82
D_CM, C, H, L, R = 0.3, 0.66, 0.94, 1.11, 0.34
M_C, M_D, M_P = 15.0, 1.7, 60.0
M = M_C + M_P
SIGMA_DOT = V / R
I_BIKE = 13.0 / 3.0 * M_C * H**2 + M_P * (H + D_CM) ** 2
I_DC = M_D * R**2
I_DV = 1.5 * M_D * R**2
I_DL = 0.5 * M_D * R**2
CLIP = 1.3963
FALL = math.pi / 15
GOAL_X, GOAL_Y, GOAL_R = 1000.0, 0.0, 10.0
FIELDS = ("theta", "theta_dot", "omega", "omega_dot", "xf", "yf", "xb", "yb", "psi")
INFO_KEYS = {"distance", "closest_distance", "front_tyre", "back_tyre", "is_success", "success_step", "fell"}


def sign(x):
    return float((x > 0) - (x < 0))


def hand_step(theta, theta_dot, omega, omega_dot, xf, yf, xb, yb, psi, torque, d, dt=DT):
    """One step of the original ``bike()``, plain floats. Returns (new state dict, ω̈)."""
    if theta == 0:
        r_cm = rf = rb = 9999999.0
    else:
        r_cm = math.sqrt((L - C) ** 2 + L**2 / math.tan(theta) ** 2)
        rf = L / abs(math.sin(theta))
        rb = L / abs(math.tan(theta))
    phi = omega + math.atan(d / H)
    omega_dd = (
        H * M * G * math.sin(phi)
        - math.cos(phi)
        * (I_DC * SIGMA_DOT * theta_dot + sign(theta) * V**2 * (M_D * R * (1 / rf + 1 / rb) + M * H / r_cm))
    ) / I_BIKE
    theta_dd = (torque - I_DV * omega_dot * SIGMA_DOT) / I_DL
    omega_dot += omega_dd * dt
    omega += omega_dot * dt
    theta_dot += theta_dd * dt
    theta += theta_dot * dt
    if abs(theta) > CLIP:
        theta = sign(theta) * CLIP
    temp = V * dt / (2 * rf)
    temp = sign(psi + theta) * (math.pi / 2 if temp > 1 else math.asin(temp))
    xf += V * dt * (-math.sin(psi + theta + temp))
    yf += V * dt * math.cos(psi + theta + temp)
    temp = V * dt / (2 * rb)
    temp = sign(psi) * (math.pi / 2 if temp > 1 else math.asin(temp))
    xb += V * dt * (-math.sin(psi + temp))
    yb += V * dt * math.cos(psi + temp)
    length = math.sqrt((xf - xb) ** 2 + (yf - yb) ** 2)
    if abs(length - L) > 0.01:
        xb += (xb - xf) * (L - length) / length
        yb += (yb - yf) * (L - length) / length
    if xf == xb and yf - yb < 0:
        psi = math.pi
    elif yf - yb > 0:
        psi = math.atan((xb - xf) / (yf - yb))
    else:
        psi = sign(xb - xf) * math.pi / 2 - math.atan((yf - yb) / (xb - xf))
    new = dict(theta=theta, theta_dot=theta_dot, omega=omega, omega_dot=omega_dot,
               xf=xf, yf=yf, xb=xb, yb=yb, psi=psi)
    return new, omega_dd


def hand_distance(xf, yf):
    return math.sqrt(max(0.0, (GOAL_X - xf) ** 2 + (GOAL_Y - yf) ** 2 - GOAL_R**2))


def hand_angle_to_goal(xf, yf, xb, yb):
    hx, hy, gx, gy = xf - xb, yf - yb, GOAL_X - xf, GOAL_Y - yf
    return math.atan2(hx * gy - hy * gx, hx * gx + hy * gy)


def placed(theta, theta_dot, omega, omega_dot, xb, yb, psi):
    """A state dict with the front tyre l ahead of the back tyre along heading ψ."""
    return dict(theta=theta, theta_dot=theta_dot, omega=omega, omega_dot=omega_dot,
                xf=xb - L * math.sin(psi), yf=yb + L * math.cos(psi), xb=xb, yb=yb, psi=psi)


def batch(*states):
    return BicycleState(*(np.array([s[f] for s in states], dtype=np.float64) for f in FIELDS))


def assert_state_close(got, row, want, rel=1e-12, abs_=1e-13):
    for f in FIELDS:
        assert math.isclose(float(getattr(got, f)[row]), want[f], rel_tol=rel, abs_tol=abs_), (
            f, float(getattr(got, f)[row]), want[f])


def zero_action():
    return np.zeros(2, dtype=np.float32)


# --------------------------------------------------------------------------- physics step

CASES = {
    # generic: every term non-zero, tyres consistent with ψ
    "generic": (placed(0.3, -0.5, 0.05, 0.2, 2.0, -3.0, 0.4), 1.3, -0.015, DT),
    # facing south-west (ψ beyond π/2: the heading's second branch), negative θ
    "backward_branch": (placed(-0.25, 0.7, -0.08, -0.3, -5.0, 7.0, 2.3), -0.6, 0.025, DT),
    # heading into the third quadrant
    "third_quadrant": (placed(0.1, 0.2, 0.03, -0.1, 1.0, 1.0, -2.0), 0.4, 0.01, DT),
    # ψ and ψ + θ of opposite signs: the front tyre's chord turn follows sign(ψ + θ)
    "opposite_signs": (placed(-0.3, 0.2, 0.02, 0.1, 0.0, 0.0, 0.1), 0.2, -0.01, DT),
    # wheelbase 1.13 m (off by > 0.01): the back tyre is pulled back to l
    "length_fix": ({**placed(0.15, 0.3, -0.02, 0.1, 0.5, 0.5, 0.3), "xf": 0.5 - 1.13 * math.sin(0.3),
                    "yf": 0.5 + 1.13 * math.cos(0.3)}, -1.0, 0.0, DT),
    # a huge dt: v·dt/(2r) > 1 takes the original's π/2 guard for both tyres
    "chord_guard": (placed(1.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.2), 0.5, 0.0, 1.0),
}


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.filterwarnings("error")
def test_step_matches_hand_computation(case):
    state, torque, d, dt = CASES[case]
    want, want_dd = hand_step(**state, torque=torque, d=d, dt=dt)
    for f in ("theta", "theta_dot", "omega", "omega_dot", "xf", "yf"):
        assert want[f] != state[f], f  # the step really moves every field
    s = batch(state)
    got, omega_dd = bicycle_step(s, np.array([torque]), np.array([d]), dt)
    assert isinstance(got, BicycleState) and got.theta.shape == (1,)
    assert_state_close(got, 0, want)
    assert math.isclose(float(omega_dd[0]), want_dd, rel_tol=1e-12, abs_tol=1e-13)
    # the input state is left alone
    for f in FIELDS:
        assert getattr(s, f)[0] == state[f]
    if case == "length_fix":
        assert math.hypot(want["xf"] - want["xb"], want["yf"] - want["yb"]) == pytest.approx(L, abs=1e-3)
    if case == "chord_guard":
        assert V * dt / (2 * L / abs(math.sin(1.0))) > 1  # the guard really is taken


def test_all_cases_in_one_batch_match_row_by_row():
    # batched: a θ = 0 row and the clip must not leak into the other rows
    rows = [CASES[c] for c in ("generic", "backward_branch", "third_quadrant", "length_fix")]
    rows.append((placed(0.0, 0.4, 0.02, -0.1, 3.0, 2.0, -0.7), 0.5, 0.005, DT))
    rows.append((placed(1.39, 6.0, 0.0, 0.0, 0.0, 0.0, 0.1), 2.0, 0.0, DT))
    s = batch(*(r[0] for r in rows))
    got, omega_dd = bicycle_step(s, np.array([r[1] for r in rows]), np.array([r[2] for r in rows]))
    for i, (state, torque, d, _) in enumerate(rows):
        want, want_dd = hand_step(**state, torque=torque, d=d)
        assert_state_close(got, i, want)
        assert math.isclose(float(omega_dd[i]), want_dd, rel_tol=1e-12, abs_tol=1e-13)


def test_env_step_matches_hand_computation_from_standard_start():
    theta, theta_dot, omega, omega_dot = 0.2, -0.3, 0.04, 0.1
    action = np.array([1.5, -0.012], dtype=np.float32)
    torque, d = float(action[0]), float(action[1])
    env = BicycleEnv(noise=0.0, action_units="physical")
    obs0, info0 = env.reset(options={"state": (theta, theta_dot, omega, omega_dot)})
    np.testing.assert_array_equal(obs0[:5], np.float32([theta, theta_dot, omega, omega_dot, 0.0]))
    assert obs0[5] == np.float32(hand_angle_to_goal(0.0, L, 0.0, 0.0))
    assert info0["distance"] == pytest.approx(hand_distance(0.0, L), rel=1e-15)

    obs, reward, terminated, truncated, info = env.step(action)
    want, want_dd = hand_step(theta, theta_dot, omega, omega_dot, 0.0, L, 0.0, 0.0, 0.0, torque, d)
    assert obs.dtype == np.float32 and obs.shape == (6,)
    expected = [want["theta"], want["theta_dot"], want["omega"], want["omega_dot"], want_dd,
                hand_angle_to_goal(want["xf"], want["yf"], want["xb"], want["yb"])]
    np.testing.assert_allclose(obs, np.float32(expected), rtol=1e-6, atol=1e-7)
    assert_state_close(env.unwrapped.plant.state, 0, want)
    np.testing.assert_allclose(info["front_tyre"], [want["xf"], want["yf"]], rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(info["back_tyre"], [want["xb"], want["yb"]], rtol=1e-13, atol=1e-14)
    dist = hand_distance(want["xf"], want["yf"])
    assert info["distance"] == pytest.approx(dist, rel=1e-13)
    thesis = -(240 / math.pi) * abs(want["omega"]) + 1.2 * (hand_distance(0.0, L) - dist) / (V * DT)
    assert reward == pytest.approx(thesis, rel=1e-9, abs=1e-9)
    assert terminated is False and truncated is False and info["fell"] is False


@pytest.mark.filterwarnings("error")
def test_straight_handlebar_uses_the_large_radius():
    state = placed(0.0, 0.6, 0.03, -0.2, 1.0, 2.0, 0.5)
    want, want_dd = hand_step(**state, torque=0.7, d=0.01)
    got, omega_dd = bicycle_step(batch(state), np.array([0.7]), np.array([0.01]))
    assert_state_close(got, 0, want)
    assert math.isclose(float(omega_dd[0]), want_dd, rel_tol=1e-12, abs_tol=1e-13)
    # with θ = 0 the turning term vanishes: ω̈ is gravity and the gyroscopic term only
    phi = 0.03 + math.atan(0.01 / H)
    assert want_dd == pytest.approx((H * M * G * math.sin(phi) - math.cos(phi) * I_DC * SIGMA_DOT * 0.6) / I_BIKE,
                                    rel=1e-14)
    # the back tyre's chord correction is asin(v·dt / (2·9999999)): ~1.4e-9 rad, not 0 and not NaN
    straight = {**state, "theta_dot": 0.0}
    got, _ = bicycle_step(batch(straight), np.zeros(1), np.zeros(1))
    want, _ = hand_step(**straight, torque=0.0, d=0.0)
    assert_state_close(got, 0, want, rel=1e-14, abs_=1e-15)
    turn = math.asin(V * DT / (2 * 9999999.0))
    assert float(got.xb[0]) == pytest.approx(1.0 - V * DT * math.sin(0.5 + turn), rel=1e-15, abs=1e-15)
    assert float(got.xb[0]) != pytest.approx(1.0 - V * DT * math.sin(0.5), rel=1e-15, abs=1e-15)
    # in a batch, the straight rows get the large radius and the others their own, row by row
    rows = [straight, state, straight]
    both = batch(*rows)
    got, omega_dd = bicycle_step(both, np.array([0.0, 0.7, 0.0]), np.array([0.0, 0.01, 0.0]))
    for i, (r, tq, d) in enumerate(zip(rows, (0.0, 0.7, 0.0), (0.0, 0.01, 0.0), strict=True)):
        alone, alone_dd = bicycle_step(batch(r), np.array([tq]), np.array([d]))
        assert all(float(a[i]) == float(b[0]) for a, b in zip(got, alone, strict=True))
        assert float(omega_dd[i]) == float(alone_dd[0])


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_handlebar_clip_keeps_theta_dot(side):
    state = placed(side * 1.39, side * 6.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    got, _ = bicycle_step(batch(state), np.array([side * 2.0]), np.zeros(1))
    theta_dot = side * 6.0 + side * 2.0 / I_DL * DT
    assert float(got.theta[0]) == side * CLIP  # 1.39 + 0.06... is clipped to exactly 1.3963
    assert float(got.theta_dot[0]) == pytest.approx(theta_dot, rel=1e-14)  # not zeroed
    want, _ = hand_step(**state, torque=side * 2.0, d=0.0)
    assert_state_close(got, 0, want)

    env = BicycleEnv(noise=0.0, action_units="physical")
    env.reset(options={"state": (side * 1.39, side * 6.0, 0.0, 0.0)})
    obs, *_ = env.step(np.array([side * 2.0, 0.0], dtype=np.float32))
    assert obs[0] == np.float32(side * CLIP)
    assert obs[1] == pytest.approx(theta_dot, rel=1e-6)
    obs, *_ = env.step(np.array([side * 2.0, 0.0], dtype=np.float32))  # still pushing: stays clipped
    assert obs[0] == np.float32(side * CLIP) and abs(obs[1]) > abs(theta_dot)


# --------------------------------------------------------------------------- qualitative physics


def test_mirror_symmetry():
    rng = np.random.default_rng(7)
    start = np.array([0.02, -0.1, 0.005, 0.03])
    venv = BicycleVectorEnv(num_envs=2, noise=0.0, action_units="physical")
    obs, _ = venv.reset(options={"state": np.stack([start, -start])})
    max_psi, steps = 0.0, 0
    for steps in range(1, 400):  # noqa: B007
        a = np.float32([rng.uniform(-2, 2) * 0.3 + 0.5, rng.uniform(-0.02, 0.02)])
        obs, r, term, trunc, info = venv.step(np.stack([a, -a]))
        s = venv.plant.state
        for f in ("theta", "theta_dot", "omega", "omega_dot", "xf", "xb", "psi"):
            v = getattr(s, f)
            np.testing.assert_allclose(v[1], -v[0], rtol=0, atol=1e-12 * max(1.0, abs(v[0])), err_msg=f)
        for f in ("yf", "yb"):
            v = getattr(s, f)
            np.testing.assert_allclose(v[1], v[0], rtol=0, atol=1e-12 * max(1.0, abs(v[0])), err_msg=f)
        np.testing.assert_allclose(info["front_tyre"][1], info["front_tyre"][0] * [-1, 1], rtol=1e-12, atol=1e-12)
        assert term[0] == term[1]
        max_psi = max(max_psi, abs(float(s.psi[0])))
        if term[0]:
            break
    assert steps > 50 and max_psi > 0.02  # a long, turning trajectory, not a trivial one


def test_upright_rest_is_an_exact_equilibrium():
    s = standard_start(1)
    for _ in range(5000):
        y_prev = float(s.yf[0])
        s, omega_dd = bicycle_step(s, np.zeros(1), np.zeros(1))
        assert s.theta[0] == 0.0 and s.omega[0] == 0.0 and s.theta_dot[0] == 0.0 and s.omega_dot[0] == 0.0
        assert omega_dd[0] == 0.0 and s.psi[0] == 0.0 and s.xf[0] == 0.0 and s.xb[0] == 0.0
        assert float(s.yf[0]) - y_prev == pytest.approx(V * DT, rel=1e-9)
    assert float(s.yf[0]) == pytest.approx(L + 5000 * V * DT, rel=1e-12)
    assert float(s.yb[0]) == pytest.approx(5000 * V * DT, rel=1e-12)

    env = BicycleEnv(noise=0.0)
    obs, _ = env.reset(seed=0)
    for _ in range(2000):
        obs, r, term, trunc, info = env.step(zero_action())
        assert not term and not trunc
    np.testing.assert_array_equal(obs[:5], np.zeros(5, np.float32))
    assert info["front_tyre"][0] == 0.0 and info["back_tyre"][0] == 0.0
    assert info["front_tyre"][1] == pytest.approx(L + 2000 * V * DT, rel=1e-12)


@pytest.mark.parametrize("lean", [0.01, -0.01])
def test_small_lean_falls_to_its_side(lean):
    env = BicycleEnv(noise=0.0)
    env.reset(options={"state": (0.0, 0.0, lean, 0.0)})
    for k in range(1, 400):  # noqa: B007
        obs, r, term, trunc, info = env.step(zero_action())
        if term:
            break
    assert term and info["fell"] and not trunc
    assert 100 <= k <= 200  # 1-2 s at dt = 0.01
    assert abs(obs[2]) > FALL and np.sign(obs[2]) == np.sign(lean)
    assert abs(float(env.unwrapped.plant.state.omega[0])) > FALL


@pytest.mark.parametrize("theta", [0.2, -0.35])
def test_turning_circle_of_the_back_tyre(theta):
    # convention: xf = xb − l·sin ψ, yf = yb + l·cos ψ, so the heading is (−sin ψ, cos ψ) and ψ is
    # counter-clockwise from north; the front tyre moves along ψ + θ: θ > 0 steers left.
    s = standard_start(1)._replace(theta=np.array([theta]))
    pts, psi = [], []
    for _ in range(2500):
        s = s._replace(omega=np.zeros(1), omega_dot=np.zeros(1))  # held upright
        s, _ = bicycle_step(s, np.zeros(1), np.zeros(1))
        assert s.theta[0] == theta
        pts.append((s.xb[0], s.yb[0]))
        psi.append(s.psi[0])
    pts = np.array(pts)
    # least-squares circle: x² + y² = 2·cx·x + 2·cy·y + c
    a = np.column_stack([2 * pts, np.ones(len(pts))])
    (cx, cy, c), *_ = np.linalg.lstsq(a, (pts**2).sum(axis=1), rcond=None)
    radius = math.sqrt(c + cx**2 + cy**2)
    rb = L / abs(math.tan(theta))
    assert radius == pytest.approx(rb, rel=0.015)
    # centre on the left (west) of the northward start for θ > 0, on the right for θ < 0
    assert cx == pytest.approx(-math.copysign(rb, theta), abs=0.05 * rb) and abs(cy) < 0.05 * rb
    unwrapped = np.unwrap(psi)
    turn = np.diff(unwrapped)
    assert np.all(np.sign(turn) == np.sign(theta))  # ψ increases for θ > 0 (counter-clockwise)
    assert abs(unwrapped[-1]) > 2 * math.pi  # at least one full circle
    # the orbit sense: the back tyre's angle about the centre changes with ψ
    ang = np.unwrap(np.arctan2(pts[:, 1] - cy, pts[:, 0] - cx))
    assert np.sign(ang[-1] - ang[0]) == np.sign(theta)


# --------------------------------------------------------------------------- goal functions


def test_distance_to_goal():
    xf = np.array([0.0, 0.0, 995.0, 990.0, 1000.0, 1003.0])
    yf = np.array([0.0, L, 3.0, 0.0, 20.0, -4.0])
    want = [math.sqrt(max(0.0, (1000 - x) ** 2 + y**2 - 100)) for x, y in zip(xf, yf, strict=True)]
    np.testing.assert_allclose(distance_to_goal(xf, yf), want, rtol=1e-14)
    got = distance_to_goal(xf, yf)
    assert got[2] == 0.0 and got[3] == 0.0 and got[5] == 0.0  # inside or on the circle: exactly 0
    assert got[4] == pytest.approx(math.sqrt(300.0))  # the tangent length, not d − r = 10
    assert got[0] == pytest.approx(math.sqrt(1e6 - 100))


def test_angle_to_goal_sign_convention():
    # heading north at the standard start: the goal (east) is to the right, ≈ −π/2
    s = standard_start(1)
    a = angle_to_goal(s.xf, s.yf, s.xb, s.yb)
    assert a[0] == pytest.approx(-(math.pi / 2 + math.atan(L / 1000.0)), rel=1e-12)
    assert round(float(a[0]), 4) == -1.5719
    xb = np.array([-L, 0.0, 0.0, L])  # heading east, north, south, west from (0, 0)
    yb = np.array([0.0, -L, L, 0.0])
    z = np.zeros(4)
    a = angle_to_goal(z, z, xb, yb)
    np.testing.assert_allclose(a[:3], [0.0, -math.pi / 2, math.pi / 2], atol=1e-12)
    assert abs(a[3]) == pytest.approx(math.pi)
    rng = np.random.default_rng(0)
    xf, yf, xb, yb = rng.uniform(-500, 1500, (4, 50))
    want = [hand_angle_to_goal(*p) for p in zip(xf, yf, xb, yb, strict=True)]
    np.testing.assert_allclose(angle_to_goal(xf, yf, xb, yb), want, rtol=1e-12, atol=1e-14)
    # goal to the left ⇔ positive: the cross product of heading and goal direction
    cross = (xf - xb) * (GOAL_Y - yf) - (yf - yb) * (GOAL_X - xf)
    assert np.all(np.sign(angle_to_goal(xf, yf, xb, yb)) == np.sign(cross))


def test_randlov_angle_to_goal_compass_headings():
    z = np.zeros(4)
    xb = np.array([-L, 0.0, L, 0.0])  # front tyre at (0, 0) heading east, north, west, south
    yb = np.array([0.0, -L, 0.0, L])
    got = randlov_angle_to_goal(z, z, xb, yb)
    np.testing.assert_allclose(got[[0, 1, 3]], [0.0, -1.0, 1.0], atol=1e-12)
    assert abs(got[2]) == pytest.approx(2.0)
    # 45° to the goal on either side: cos 45° − 1 (goal to the right), |…| to the left
    c = L / math.sqrt(2)
    got = randlov_angle_to_goal(np.zeros(2), np.zeros(2), np.array([-c, -c]), np.array([-c, c]))
    np.testing.assert_allclose(got, [math.cos(math.pi / 4) - 1, 1 - math.cos(math.pi / 4)], atol=1e-12)


# --------------------------------------------------------------------------- goal and success


def _place_near_goal(env, gap):
    """Front tyre ``gap`` m outside the goal circle, on the x-axis, heading east into it."""
    plant = env.unwrapped.plant
    xf = GOAL_X - GOAL_R - gap
    plant.state = plant.state._replace(
        xf=np.array([xf]), yf=np.array([0.0]), xb=np.array([xf - L]), yb=np.array([0.0]),
        psi=np.array([-math.pi / 2]))
    plant.distance = distance_to_goal(plant.state.xf, plant.state.yf)


def test_reaching_the_goal_marks_success_and_rides_on():
    env = BicycleEnv(noise=0.0)
    env.reset(seed=0)
    _place_near_goal(env, 0.1)
    step_at_goal = None
    for k in range(1, 30):
        obs, r, term, trunc, info = env.step(zero_action())
        assert not term
        if step_at_goal is None and info["distance"] == 0.0:
            step_at_goal = k
        assert info["is_success"] == (step_at_goal is not None)
        assert info["success_step"] == (-1 if step_at_goal is None else step_at_goal)
    assert step_at_goal == math.ceil(0.1 / (V * DT))  # 0.1 m at v·dt per step: step 4
    assert abs(obs[5]) < 1e-6  # heading straight at the goal's centre

    env = BicycleEnv(noise=0.0, terminate_at_goal=True)
    _, info = env.reset(seed=0)
    assert info["is_success"] is False and info["success_step"] == -1
    _place_near_goal(env, 0.1)
    for k in range(1, 30):  # noqa: B007
        obs, r, term, trunc, info = env.step(zero_action())
        if term:
            break
    assert term and k == 4 and info["is_success"] and not info["fell"] and info["success_step"] == 4
    _, info = env.reset()
    assert info["is_success"] is False and info["success_step"] == -1


def test_vector_env_goal_termination():
    venv = BicycleVectorEnv(num_envs=2, noise=0.0, terminate_at_goal=True)
    venv.reset(seed=0)
    r = venv.plant
    r.state = r.state._replace(xf=np.array([989.95, 0.0]), yf=np.array([0.0, L]), xb=np.array([988.84, 0.0]),
                               yb=np.array([0.0, 0.0]), psi=np.array([-math.pi / 2, 0.0]))
    r.distance = distance_to_goal(r.state.xf, r.state.yf)
    _, _, term, _, info = venv.step(np.zeros((2, 2), np.float32))
    assert not term.any()
    _, _, term, _, info = venv.step(np.zeros((2, 2), np.float32))
    np.testing.assert_array_equal(term, [True, False])
    np.testing.assert_array_equal(info["success_step"], [2, -1])
    np.testing.assert_array_equal(info["is_success"], [True, False])


# --------------------------------------------------------------------------- rewards


def _ride(reward, steps=150, seed=0, start="random"):
    env = BicycleEnv(reward=reward)
    obs, info = env.reset(seed=seed, options={"start": start})
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(steps):
        prev_obs, prev_info = obs, info
        obs, r, term, trunc, info = env.step(rng.uniform(-0.3, 0.3, 2).astype(np.float32))
        out.append(dict(prev_obs=prev_obs, prev_info=prev_info, obs=obs, r=r, term=term, info=info))
        if term:
            break
    return out


def test_thesis_reward():
    for seed in (0, 1):
        trajectory = _ride("thesis", seed=seed)
        assert trajectory[-1]["term"]  # rode until it fell: covers the fall step too
        progress = []
        for t in trajectory:
            step_progress = t["prev_info"]["distance"] - t["info"]["distance"]
            progress.append(step_progress)
            want = -(240 / math.pi) * abs(float(t["obs"][2])) + 1.2 * step_progress / (V * DT)
            assert t["r"] == pytest.approx(want, rel=1e-5, abs=1e-5)
        assert max(abs(p) for p in progress) > 0.5 * V * DT  # the progress term really is exercised


def test_lspi_reward():
    trajectory = _ride("lspi", seed=2)
    assert trajectory[-1]["term"]
    for t in trajectory:
        want = (15 * float(t["prev_obs"][2]) / math.pi) ** 2 - (15 * float(t["obs"][2]) / math.pi) ** 2
        want += 0.01 * (t["prev_info"]["distance"] - t["info"]["distance"])
        assert t["r"] == pytest.approx(want, rel=1e-5, abs=1e-8)


def test_randlov_reward():
    trajectory = _ride("randlov", seed=3)
    assert trajectory[-1]["term"] and trajectory[-1]["r"] == -1.0  # −1 on the fall
    for t in trajectory[:-1]:
        (xf, yf), (xb, yb) = t["info"]["front_tyre"], t["info"]["back_tyre"]
        angle = float(randlov_angle_to_goal(np.array([xf]), np.array([yf]), np.array([xb]), np.array([yb]))[0])
        assert t["r"] == pytest.approx((0.95 - angle**2) * 1e-4, rel=1e-12)
    # inside the goal: 0.01 per step
    env = BicycleEnv(reward="randlov", noise=0.0)
    env.reset(seed=0)
    _place_near_goal(env, -3.0)
    for _ in range(3):
        _, r, term, _, info = env.step(zero_action())
        assert r == 0.01 and info["distance"] == 0.0 and not term


# --------------------------------------------------------------------------- noise


def _spy(monkeypatch):
    """Record (τ, d) as arrays of rows at the equations, which the batch and the single env's one row share."""
    seen = []
    equations = bicycle_module._bicycle_step

    def spy(s, torque, displacement, dt, m):
        seen.append((np.atleast_1d(np.array(torque, dtype=np.float64)),
                     np.atleast_1d(np.array(displacement, dtype=np.float64))))
        return equations(s, torque, displacement, dt, m)

    monkeypatch.setattr(bicycle_module, "_bicycle_step", spy)
    return seen


def test_noise_is_uniform_on_the_displacement(monkeypatch):
    seen = _spy(monkeypatch)
    venv = BicycleVectorEnv(num_envs=1000)
    venv.reset(seed=0)
    for _ in range(4):
        venv.step(np.zeros((1000, 2), np.float32))
    noise = np.concatenate([d for _, d in seen])
    assert noise.shape == (4000,) and np.all([np.all(t == 0.0) for t, _ in seen])
    assert noise.min() >= -0.02 and noise.max() <= 0.02
    assert noise.min() < -0.0195 and noise.max() > 0.0195
    assert abs(noise.mean()) < 4 * 0.02 / math.sqrt(3 * 4000)
    assert noise.std() == pytest.approx(0.02 / math.sqrt(3), rel=0.05)
    counts, _ = np.histogram(noise, bins=4, range=(-0.02, 0.02))
    assert np.all(np.abs(counts - 1000) < 150)
    assert len(np.unique(noise)) == 4000


def test_noise_is_added_to_the_commanded_displacement(monkeypatch):
    seen = _spy(monkeypatch)
    env = BicycleEnv(noise=0.005)  # normalized units: d = 0.02 · a
    env.reset(seed=1)
    a = np.float32([0.25, 0.5])
    for _ in range(200):
        env.step(a)
    d = np.array([d[0] for _, d in seen])
    noise = d - 0.02 * float(a[1])
    assert np.all(np.abs(noise) <= 0.005) and noise.max() > 0.0045 and noise.min() < -0.0045
    assert all(t[0] == 2.0 * float(a[0]) for t, _ in seen)  # the torque is not noisy

    # the recovered noise explains the whole step: a noise-off env with d + noise gives the same state
    quiet = BicycleEnv(noise=0.0, action_units="physical")
    loud = BicycleEnv(noise=0.02, action_units="physical")
    quiet.reset()
    loud.reset(seed=4)
    del seen[:]
    for _ in range(5):
        loud.step(np.float32([0.5, 0.01]))
    disp = [float(d[0]) for _, d in seen]
    assert all(abs(x - float(np.float32(0.01))) <= 0.02 for x in disp) and len(set(disp)) == 5
    s = quiet.plant.state
    for x in disp:
        s, _ = bicycle_step(s, np.array([0.5]), np.array([x]))
    for f in FIELDS:
        assert getattr(s, f)[0] == getattr(loud.plant.state, f)[0]


def test_noise_off_gives_the_commanded_displacement(monkeypatch):
    seen = _spy(monkeypatch)
    env = BicycleEnv(noise=0.0)
    env.reset(seed=0)
    actions = [np.float32([0.1, 0.37]), np.float32([-0.8, -1.0]), np.float32([0.0, 0.0])]
    for a in actions:
        env.step(a)
    for (t, d), a in zip(seen, actions, strict=True):
        assert t[0] == 2.0 * float(a[0]) and d[0] == 0.02 * float(a[1])
    physical = BicycleEnv(noise=0.0, action_units="physical")
    physical.reset()
    del seen[:]
    physical.step(np.float32([1.25, -0.0133]))
    assert seen[0][0][0] == float(np.float32(1.25)) and seen[0][1][0] == float(np.float32(-0.0133))


# --------------------------------------------------------------------------- starts and options


def test_random_start_spread():
    n = 4000
    venv = BicycleVectorEnv(num_envs=n)
    obs, _ = venv.reset(seed=0, options={"start": "random"})
    s = venv.plant.state
    for name, bound in (("theta", math.pi / 100), ("theta_dot", 0.1), ("omega", math.pi / 1200),
                        ("omega_dot", 0.05), ("psi", math.pi)):
        v = getattr(s, name)
        assert np.all(np.abs(v) <= bound), name
        assert np.abs(v).max() > 0.98 * bound, name
        assert v.std() == pytest.approx(bound / math.sqrt(3), rel=0.05), name
        assert abs(v.mean()) < 4 * bound / math.sqrt(3 * n), name
    np.testing.assert_array_equal(s.xb, 0.0)
    np.testing.assert_array_equal(s.yb, 0.0)
    np.testing.assert_allclose(np.hypot(s.xf - s.xb, s.yf - s.yb), L, rtol=1e-12)
    np.testing.assert_allclose(s.xf, -L * np.sin(s.psi), atol=1e-12)  # ψ is the heading of the placed frame
    np.testing.assert_allclose(s.yf, L * np.cos(s.psi), atol=1e-12)
    np.testing.assert_allclose(obs[:, 5], angle_to_goal(s.xf, s.yf, s.xb, s.yb), atol=1e-6)
    assert np.all(obs[:, 4] == 0.0)
    # the variables are drawn independently
    assert abs(np.corrcoef(s.theta, s.omega)[0, 1]) < 0.1

    env = BicycleEnv()
    obs, _ = env.reset(seed=0, options={"start": "random"})
    obs2, _ = env.reset(options={"start": "random"})
    assert not np.array_equal(obs, obs2)
    for o in (obs, obs2):
        assert abs(o[0]) <= math.pi / 100 and abs(o[1]) <= 0.1 and abs(o[2]) <= math.pi / 1200 and abs(o[3]) <= 0.05


def test_state_option_is_exact_and_standard_start_is_default():
    env = BicycleEnv()
    state = (0.123456789, -0.0987654321, 0.0314159, -0.2718281828)
    obs, info = env.reset(seed=0, options={"state": state})
    s = env.unwrapped.plant.state
    assert (s.theta[0], s.theta_dot[0], s.omega[0], s.omega_dot[0]) == state
    assert (s.xf[0], s.yf[0], s.xb[0], s.yb[0], s.psi[0]) == (0.0, L, 0.0, 0.0, 0.0)
    np.testing.assert_array_equal(obs[:4], np.float32(state))
    obs, info = env.reset()
    np.testing.assert_array_equal(obs[:5], np.zeros(5, np.float32))
    assert round(float(obs[5]), 4) == -1.5719
    np.testing.assert_array_equal(info["front_tyre"], [0.0, L])
    np.testing.assert_array_equal(info["back_tyre"], [0.0, 0.0])
    obs2, _ = env.reset(options={"start": "standard"})
    np.testing.assert_array_equal(obs, obs2)


@pytest.mark.parametrize(
    "options",
    [
        {"foo": 1},
        {"start": "upright"},
        {"state": (0.0, 0.0, 0.0)},
        {"state": np.zeros((2, 2))},
        {"state": (0.0, 0.0, math.nan, 0.0)},
        {"state": (0.0, math.inf, 0.0, 0.0)},
        {"state": (0.0, 0.0, 0.22, 0.0)},
        {"state": (1.4, 0.0, 0.0, 0.0)},
        {"state": (0.0, 0.0, 0.0, 0.0), "start": "random"},
    ],
)
def test_bad_options_raise(options):
    with pytest.raises(ValueError):
        BicycleEnv().reset(options=options)
    with pytest.raises(ValueError):
        BicycleVectorEnv(num_envs=2).reset(options=options)


def test_vector_state_option_rows():
    venv = BicycleVectorEnv(num_envs=3)
    with pytest.raises(ValueError):
        venv.reset(options={"state": np.zeros((2, 4))})
    states = np.array([[0.1, 0.0, 0.01, 0.0], [0.0, 0.2, 0.0, 0.0], [-0.1, 0.0, -0.02, 0.1]])
    obs, _ = venv.reset(options={"state": states})
    np.testing.assert_array_equal(obs[:, :4], np.float32(states))
    obs, _ = venv.reset(options={"state": states[0]})  # one state for every row
    np.testing.assert_array_equal(obs[:, :4], np.float32(np.tile(states[0], (3, 1))))


# --------------------------------------------------------------------------- vector env


@pytest.mark.parametrize("start", ["standard", "random"])
def test_vector_env_with_one_row_equals_single_env(start):
    env = BicycleEnv()
    venv = BicycleVectorEnv(num_envs=1)
    options = {"start": start}
    obs, _ = env.reset(seed=3, options=options)
    vobs, _ = venv.reset(seed=3, options=options)
    np.testing.assert_array_equal(vobs[0], obs)
    rng = np.random.default_rng(3)
    done, n_done = False, 0
    for _ in range(700):
        a = rng.uniform(-1, 1, 2).astype(np.float32)
        vobs, vr, vterm, vtrunc, vinfo = venv.step(a[None])
        if done:
            obs, _ = env.reset(options=options)
            assert (vr[0], vterm[0], vtrunc[0]) == (0.0, False, False)
        else:
            obs, r, term, trunc, info = env.step(a)
            assert (vr[0], vterm[0], vtrunc[0]) == (r, term, trunc)
            assert vinfo["distance"][0] == info["distance"] and vinfo["fell"][0] == info["fell"]
            np.testing.assert_array_equal(vinfo["front_tyre"][0], info["front_tyre"])
            n_done += term
        np.testing.assert_array_equal(vobs[0], obs)
        done = bool(vterm[0] or vtrunc[0])
    assert n_done >= 3


def test_vector_rows_equal_single_envs_noise_off():
    states = np.array([[0.0, 0.0, 0.0, 0.0], [0.05, -0.2, 0.01, 0.0], [-0.3, 0.5, -0.05, 0.2],
                       [0.8, 0.0, 0.1, -0.3]])
    n = len(states)
    venv = BicycleVectorEnv(num_envs=n, noise=0.0, action_units="physical")
    envs = [BicycleEnv(noise=0.0, action_units="physical") for _ in range(n)]
    vobs, _ = venv.reset(options={"state": states})
    for i, env in enumerate(envs):
        obs, _ = env.reset(options={"state": states[i]})
        np.testing.assert_array_equal(vobs[i], obs)
    rng = np.random.default_rng(11)
    done, n_done = np.zeros(n, bool), 0
    for _ in range(250):
        actions = np.float32(rng.uniform([-2, -0.02], [2, 0.02], (n, 2)))
        vobs, vr, vterm, vtrunc, vinfo = venv.step(actions)
        for i, env in enumerate(envs):
            if done[i]:
                obs, _ = env.reset()  # autoresets restart from the standard start
                assert (vr[i], vterm[i]) == (0.0, False)
            else:
                obs, r, term, trunc, info = env.step(actions[i])
                assert (vr[i], vterm[i], vtrunc[i]) == (r, term, trunc)
                assert vinfo["distance"][i] == info["distance"]
                n_done += term
            np.testing.assert_array_equal(vobs[i], obs)
        done = vterm | vtrunc
    assert n_done >= n


def test_same_seed_same_trajectory_different_seed_different():
    def run(seed, cls):
        env = cls() if cls is BicycleEnv else cls(num_envs=3)
        obs, _ = env.reset(seed=seed, options={"start": "random"})
        out = [obs]
        for _ in range(60):
            a = np.full(env.action_space.shape, 0.1, np.float32)
            out.append(env.step(a)[0])
        return np.array(out)

    for cls in (BicycleEnv, BicycleVectorEnv):
        np.testing.assert_array_equal(run(5, cls), run(5, cls))
        assert not np.array_equal(run(5, cls), run(6, cls))
    # noise alone (same start) also depends on the seed
    a, b = BicycleEnv(), BicycleEnv()
    a.reset(seed=1)
    b.reset(seed=2)
    assert a.reset()[0].tolist() == b.reset()[0].tolist()
    oa = [a.step(zero_action())[0] for _ in range(20)]
    ob = [b.step(zero_action())[0] for _ in range(20)]
    assert not np.array_equal(oa, ob)


def test_vector_autoreset_next_step():
    venv = BicycleVectorEnv(num_envs=2, noise=0.0)
    reset_obs, _ = BicycleVectorEnv(num_envs=2).reset()
    venv.reset(options={"state": np.array([[0.0, 0.0, 0.2, 1.0], [0.0, 0.0, 0.0, 0.0]])})
    obs, r, term, trunc, info = venv.step(np.zeros((2, 2), np.float32))
    np.testing.assert_array_equal(term, [True, False])
    np.testing.assert_array_equal(info["fell"], [True, False])
    assert r[0] < -15  # thesis reward at a large lean: −(240/π)·0.21
    obs, r, term, trunc, info = venv.step(np.ones((2, 2), np.float32))  # action of row 0 ignored
    assert r[0] == 0.0 and not term[0] and not trunc[0] and not info["fell"][0]
    np.testing.assert_array_equal(obs[0], reset_obs[0])  # the standard start
    assert info["distance"][0] == pytest.approx(hand_distance(0.0, L))
    assert info["closest_distance"][0] == info["distance"][0] and info["success_step"][0] == -1
    assert obs[1, 1] != 0.0  # row 1 stepped with its action
    obs, r, term, trunc, info = venv.step(np.zeros((2, 2), np.float32))
    assert obs[0, 0] == 0.0 and obs[0, 5] != reset_obs[0, 5]  # row 0 rides on from the restart
    assert r[0] != 0.0


def test_vector_autoreset_after_random_reset_is_random():
    venv = BicycleVectorEnv(num_envs=4, noise=0.0)
    venv.reset(seed=0, options={"start": "random"})
    venv.plant.state.omega[:] = 0.25  # every row falls on the next step
    _, _, term, _, _ = venv.step(np.zeros((4, 2), np.float32))
    assert term.all()
    obs, r, term, _, _ = venv.step(np.zeros((4, 2), np.float32))
    assert np.all(r == 0.0) and not term.any()
    assert np.all(np.abs(obs[:, 2]) <= math.pi / 1200) and len(np.unique(obs[:, 0])) == 4
    assert np.all(obs[:, 0] != 0.0)


def test_vector_truncation_at_max_episode_steps():
    venv = BicycleVectorEnv(num_envs=2, max_episode_steps=5, noise=0.0)
    reset_obs, _ = venv.reset(seed=0)
    for k in range(1, 12):
        obs, r, term, trunc, _ = venv.step(np.zeros((2, 2), np.float32))
        assert not term.any()
        assert trunc.tolist() == [k in (5, 11)] * 2, k
        if k == 6:
            np.testing.assert_array_equal(r, [0.0, 0.0])
            np.testing.assert_array_equal(obs, reset_obs)
        elif k < 6:
            assert not np.array_equal(obs, reset_obs)
    env = gym.make("ContinuousBicycle-v0", max_episode_steps=3, noise=0.0)
    env.reset(seed=0)
    assert [env.step(zero_action())[3] for _ in range(3)] == [False, False, True]


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize("cls", [BicycleEnv, BicycleVectorEnv])
@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"noise": -0.01}, "noise"),
        ({"noise": math.nan}, "noise"),
        ({"noise": math.inf}, "noise"),
        ({"noise": "0.02"}, "noise"),
        ({"reward": "foo"}, "reward"),
        ({"action_units": "foo"}, "action_units"),
        ({"terminate_at_goal": "yes"}, "terminate_at_goal"),
        ({"render_mode": "human"}, "render_mode"),
    ],
)
def test_bad_kwargs_raise(cls, kwargs, name):
    with pytest.raises(ValueError, match=name):
        cls(**kwargs)


@pytest.mark.parametrize(
    "kwargs, name",
    [({"num_envs": 0}, "num_envs"), ({"num_envs": 2.0}, "num_envs"), ({"max_episode_steps": 0}, "max_episode_steps"),
     ({"max_episode_steps": True}, "max_episode_steps")],
)
def test_bad_vector_kwargs_raise(kwargs, name):
    with pytest.raises(ValueError, match=name):
        BicycleVectorEnv(**kwargs)


@pytest.mark.parametrize(
    "units, action",
    [
        ("normalized", [1.01, 0.0]),
        ("normalized", [0.0, -1.5]),
        ("normalized", [math.nan, 0.0]),
        ("physical", [2.5, 0.0]),
        ("physical", [0.0, 0.03]),
        ("physical", [0.0, math.nan]),
        ("normalized", [0.0, 0.0, 0.0]),
        ("normalized", [0.0]),
    ],
)
def test_bad_actions_raise(units, action):
    env = BicycleEnv(action_units=units)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.array(action, dtype=np.float32))
    venv = BicycleVectorEnv(num_envs=2, action_units=units)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        venv.step(np.array([action, [0.0] * len(action)], dtype=np.float32))


def test_vector_action_shape_and_edges():
    venv = BicycleVectorEnv(num_envs=3, action_units="physical")
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        venv.step(np.zeros(2, np.float32))
    with pytest.raises(ValueError, match="action"):
        venv.step(np.zeros((2, 2), np.float32))
    venv.step(np.float32([[2.0, 0.02], [-2.0, -0.02], [0.0, 0.0]]))  # the box edges are allowed
    assert venv.action_space.shape == (3, 2)
    np.testing.assert_array_equal(venv.single_action_space.high, np.float32([2.0, 0.02]))
    env = BicycleEnv()
    np.testing.assert_array_equal(env.action_space.high, [1.0, 1.0])
    with pytest.raises(gym.error.ResetNeeded):
        env.step(zero_action())


# --------------------------------------------------------------------------- render and info


def _red_pixels(frame):
    return int(np.all(frame == (200, 40, 40), axis=-1).sum())


def test_render_rgb_array():
    env = BicycleEnv(noise=0.0, render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    assert first.dtype == np.uint8 and first.shape == (400, 600, 3)
    for _ in range(1200):
        env.step(zero_action())
    later = env.render()
    assert later.dtype == np.uint8 and later.shape == (400, 600, 3)
    assert not np.array_equal(first, later)
    assert _red_pixels(later) >= _red_pixels(first) + 3  # the path grew by ~33 m
    env.reset()
    assert _red_pixels(env.render()) == _red_pixels(first)  # a new episode starts a new path

    with pytest.warns(UserWarning):
        assert BicycleEnv().render() is None

    venv = BicycleVectorEnv(num_envs=3, render_mode="rgb_array")
    venv.reset(seed=0)
    frames = venv.render()
    assert isinstance(frames, tuple) and len(frames) == 3
    for f in frames:
        assert f.dtype == np.uint8 and f.shape == (400, 600, 3)


def test_info_keys_and_closest_distance():
    env = BicycleEnv()
    obs, info = env.reset(seed=3, options={"start": "random"})
    assert set(info) == INFO_KEYS
    distances, closest = [info["distance"]], [info["closest_distance"]]
    assert closest[0] == distances[0]
    for _ in range(300):
        obs, r, term, trunc, info = env.step(np.float32([0.05, 0.0]))
        assert set(info) == INFO_KEYS | {"action"}  # a step also reports the commanded (τ, d)
        np.testing.assert_allclose(info["action"], [0.05 * 2.0, 0.0], rtol=1e-6)  # physical, from [-1, 1]
        assert type(info["distance"]) is float and type(info["closest_distance"]) is float
        assert type(info["is_success"]) is bool and type(info["success_step"]) is int
        assert type(info["fell"]) is bool and info["fell"] == term
        assert info["front_tyre"].shape == (2,) and info["back_tyre"].shape == (2,)
        assert math.hypot(*(info["front_tyre"] - info["back_tyre"])) == pytest.approx(L, abs=0.011)
        assert info["distance"] == pytest.approx(hand_distance(*info["front_tyre"]), rel=1e-13)
        distances.append(info["distance"])
        closest.append(info["closest_distance"])
        if term:
            break
    assert len(distances) > 30
    assert all(b <= a for a, b in zip(closest, closest[1:], strict=False))
    assert closest == list(np.minimum.accumulate(distances))
    assert distances[-1] != distances[0]

    venv = BicycleVectorEnv(num_envs=2)
    _, vinfo = venv.reset(seed=0)
    assert INFO_KEYS <= set(vinfo)
    _, _, _, _, vinfo = venv.step(np.zeros((2, 2), np.float32))
    assert INFO_KEYS <= set(vinfo) and vinfo["front_tyre"].shape == (2, 2)
    assert all(vinfo[f"_{k}"].tolist() == [True, True] for k in INFO_KEYS)


def test_physics_emits_no_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        venv = BicycleVectorEnv(num_envs=64)
        venv.reset(seed=0, options={"start": "random"})
        venv.action_space.seed(0)
        for _ in range(300):
            venv.step(venv.action_space.sample())
