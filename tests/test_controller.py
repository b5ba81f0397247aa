"""AdaptiveDelta against thesis Fig. 4.4, by hand and against a literal scalar transcription."""

import math

import numpy as np
import pytest

from sb3_adelta import AdaptiveDelta
from sb3_adelta.control import controller as controller_module


def fig_4_4(decisions, A0, delta0, K, delta_min, delta_max, A_res, A_min, A_max):
    """Thesis Fig. 4.4 transcribed literally for one variable, in physical units."""
    A, delta, e_prev, out = A0, delta0, 0, []
    for e in decisions:
        delta = delta * K ** (e * e_prev)
        if delta > delta_max:
            delta = delta_max
        elif delta < delta_min:
            delta = delta_min
        A = A + (e * delta * (A_max - A_min) / (A_res - 1))
        if A > A_max:
            A = A_max
        elif A < A_min:
            A = A_min
        e_prev = e
        out.append((A, delta))
    return out


def run(ctrl, decisions):
    """Step a 1×1 controller through a decision list; return (A, Δ) after each step."""
    out = []
    for e in decisions:
        A = ctrl.step(np.array([[e]]))
        out.append((A[0, 0], ctrl.delta[0, 0]))
    return out


def test_hand_worked_sequence_fig_4_3():
    # Unit levels (0..255 maps to A = 0..255) so every value below is worked out by hand.
    ctrl = AdaptiveDelta(0.0, 255.0, resolution=256, initial_action=128.0)
    decisions = [+1, +1, +1, +1, -1, -1, +1, -1, +1, -1]
    expected = [
        (129, 1),  # first step after reset: e_prev = 0, Δ unchanged
        (131, 2),  # same sign: Δ doubles
        (135, 4),
        (143, 8),
        (139, 4),  # sign flips: Δ halves, then moves down
        (131, 8),
        (135, 4),
        (133, 2),
        (134, 1),
        (133, 1),  # Δ would be 0.5: held at Δmin = 1
    ]
    assert run(ctrl, decisions) == expected
    assert ctrl.integer_path


def test_delta_growth_is_capped_and_action_clipped_at_both_bounds():
    ctrl = AdaptiveDelta(-50.0, 50.0, resolution=256, delta_max=8.0)
    ups = run(ctrl, [+1] * 40)
    assert [d for _, d in ups[:6]] == [1, 2, 4, 8, 8, 8] and max(d for _, d in ups) == 8
    assert ups[-1][0] == 50.0  # saturated exactly at Amax, never beyond
    ctrl.reset()
    downs = run(ctrl, [-1] * 40)
    assert downs[-1][0] == -50.0
    assert all(a >= -50.0 for a, _ in downs)


def test_default_delta_max_is_resolution_and_initial_action_mid_grid():
    ctrl = AdaptiveDelta(-50.0, 50.0, resolution=256)
    assert ctrl.delta_max == 256
    assert ctrl.level[0, 0] == 128
    assert ctrl.A[0, 0] == pytest.approx(-50 + 128 * 100 / 255)
    assert ctrl.e_prev[0, 0] == 0 and ctrl.delta[0, 0] == 1.0


@pytest.mark.parametrize("K", [2.0, 1.5, 3.0])
def test_matches_literal_figure_4_4(K):
    rng = np.random.default_rng(int(K * 10))
    decisions = rng.choice([-1, 1], size=3000, p=[0.45, 0.55]).tolist()
    ctrl = AdaptiveDelta(-20.0, 30.0, resolution=64, K=K, delta_min=1.0, delta_max=32.0, initial_action=5.0)
    ours = run(ctrl, decisions)
    ref = fig_4_4(decisions, 5.0, 1.0, K, 1.0, 32.0, 64, -20.0, 30.0)
    np.testing.assert_allclose(np.array(ours), np.array(ref), rtol=0, atol=1e-9)
    # the stream must actually reach both bounds and Δmax for this to test the clipping
    values = np.array(ref)
    assert values[:, 0].max() == 30.0 and values[:, 0].min() == -20.0 and values[:, 1].max() == 32.0


def test_integer_and_float_paths_identical_on_long_random_streams():
    rng = np.random.default_rng(0)
    low, high = np.array([-2.0, -0.02, 0.0]), np.array([2.0, 0.02, 10.0])
    kwargs = dict(resolution=256, K=2.0, delta_min=1.0, delta_max=64.0)
    fast = AdaptiveDelta(low, high, **kwargs)
    slow = AdaptiveDelta(low, high, integer_path=False, **kwargs)
    assert fast.integer_path and not slow.integer_path
    fast.reset(16)
    slow.reset(16)
    # Sticky random decisions so Δ really grows, hits Δmax and A hits both bounds.
    e = rng.choice([-1, 1], size=(16, 3))
    for t in range(20000):
        flip = rng.random((16, 3)) < 0.3
        e = np.where(flip, -e, e)
        A_fast, A_slow = fast.step(e), slow.step(e)
        assert np.array_equal(A_fast, A_slow), t
        assert np.array_equal(fast.delta, slow.delta), t
    assert fast._level.dtype.kind == "i" and slow._level.dtype.kind == "f"


def test_integer_path_chosen_only_when_exact():
    assert AdaptiveDelta(-1, 1).integer_path
    assert not AdaptiveDelta(-1, 1, K=1.5).integer_path
    assert not AdaptiveDelta(-1, 1, delta_max=100).integer_path
    assert not AdaptiveDelta(-1, 1, initial_action=0.0).integer_path  # 0 lies between two levels at R=256
    assert not AdaptiveDelta(-1, 1, resolution=257).integer_path  # Δmax = R = 257 is no power of two
    assert AdaptiveDelta(-1, 1, resolution=257, delta_max=256, initial_action=0.0).integer_path  # 0 is a level
    with pytest.raises(ValueError, match="integer_path"):
        AdaptiveDelta(-1, 1, K=1.5, integer_path=True)


def test_rows_are_independent():
    rng = np.random.default_rng(1)
    batch = AdaptiveDelta(-1.0, 1.0, resolution=128)
    batch.reset(5)
    singles = [AdaptiveDelta(-1.0, 1.0, resolution=128) for _ in range(5)]
    for _ in range(500):
        e = rng.choice([-1, 1], size=(5, 1))
        A = batch.step(e)
        for i, s in enumerate(singles):
            assert A[i, 0] == s.step(e[i : i + 1])[0, 0]


def test_reset_rows_resets_only_those_rows():
    ctrl = AdaptiveDelta(-1.0, 1.0)
    ctrl.reset(3)
    for _ in range(5):
        ctrl.step(np.ones((3, 1)))
    before = ctrl.A.copy()
    ctrl.reset_rows(np.array([False, True, False]))
    assert ctrl.A[1, 0] == AdaptiveDelta(-1.0, 1.0).A[0, 0]
    assert ctrl.delta[1, 0] == 1.0 and ctrl.e_prev[1, 0] == 0
    np.testing.assert_array_equal(ctrl.A[[0, 2]], before[[0, 2]])
    assert ctrl.delta[0, 0] == 16.0
    ctrl.reset_rows([2])
    assert ctrl.e_prev[2, 0] == 0 and ctrl.e_prev[0, 0] == 1
    with pytest.raises(ValueError, match="rows"):
        ctrl.reset_rows([3])
    with pytest.raises(ValueError, match="rows"):
        ctrl.reset_rows(np.array([True, False]))


def test_constant_mode_keeps_delta():
    ctrl = AdaptiveDelta(0.0, 255.0, resolution=256, mode="constant", initial_delta=16.0, initial_action=128.0)
    out = run(ctrl, [+1, +1, -1, +1, +1, +1])
    assert [d for _, d in out] == [16] * 6
    assert [a for a, _ in out] == [144, 160, 144, 160, 176, 192]


def test_state_is_read_only():
    ctrl = AdaptiveDelta(-1.0, 1.0)
    for name in ("A", "e_prev", "level"):
        with pytest.raises(ValueError):
            getattr(ctrl, name)[0, 0] = 3
    # the caller reusing its decision array must not change the controller's e_prev
    e = np.ones((1, 1), dtype=np.int64)
    ctrl.step(e)
    e[0, 0] = -1
    assert ctrl.e_prev[0, 0] == 1


def test_unchecked_step_keeps_its_own_copy_and_matches_the_checked_step():
    rng = np.random.default_rng(2)
    for kwargs in (dict(), dict(integer_path=False), dict(mode="constant", initial_delta=4.0)):
        checked, unchecked = AdaptiveDelta(-1.0, 1.0, **kwargs), AdaptiveDelta(-1.0, 1.0, **kwargs)
        checked.reset(4)
        unchecked.reset(4)
        e = np.empty((4, 1), dtype=np.int64)
        for _ in range(300):
            e[:] = rng.choice([-1, 1], size=(4, 1))  # one array, rewritten in place every step
            np.testing.assert_array_equal(checked.step(e), unchecked.step(e, validate=False))
            np.testing.assert_array_equal(unchecked.e_prev, e)
            assert not np.shares_memory(unchecked.e_prev, e)
        np.testing.assert_array_equal(checked.delta, unchecked.delta)


def test_fresh_copy_has_the_settings_and_its_own_rows():
    ctrl = AdaptiveDelta(-2.0, 2.0, resolution=64, K=1.5, mode="adaptive")
    ctrl.reset(2)
    for _ in range(4):
        ctrl.step(np.ones((2, 1)))
    before = ctrl.A.copy(), ctrl.delta
    new = ctrl.fresh(3)
    assert new.n_rows == 3 and repr(new) == repr(ctrl)
    np.testing.assert_array_equal(new.A, np.broadcast_to(AdaptiveDelta(-2.0, 2.0, resolution=64).A, (3, 1)))
    assert np.all(new.delta == new.delta_min) and np.all(new.e_prev == 0)
    for _ in range(3):
        new.step(-np.ones((3, 1)))
    np.testing.assert_array_equal(ctrl.A, before[0])  # stepping the copy leaves the original alone
    np.testing.assert_array_equal(ctrl.delta, before[1])
    assert ctrl.n_rows == 2


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(K=1.0), "K"),
        (dict(K=0.5), "K"),
        (dict(K=math.nan), "K"),
        (dict(resolution=1), "resolution"),
        (dict(resolution=2.5), "resolution"),
        (dict(resolution=True), "resolution"),
        (dict(delta_min=0.0), "delta_min"),
        (dict(delta_min=-1.0), "delta_min"),
        (dict(delta_max=math.inf), "delta_max"),
        (dict(delta_min=8.0, delta_max=4.0), "delta_min"),
        (dict(initial_delta=1000.0), "initial_delta"),
        (dict(initial_action=5.0), "initial_action"),
        (dict(initial_action=math.nan), "initial_action"),
        (dict(mode="skewed"), "mode"),
        (dict(low=1.0, high=1.0), "low"),
        (dict(low=2.0, high=1.0), "low"),
        (dict(low=-math.inf, high=1.0), "finite"),
        (dict(low=[-1.0, -1.0], high=1.0), "shape"),
        (dict(low=[[-1.0]], high=[[1.0]]), "1-D"),
    ],
)
def test_invalid_parameters_raise(kwargs, name):
    args = {"low": -1.0, "high": 1.0, **kwargs}
    with pytest.raises(ValueError, match=name):
        AdaptiveDelta(**args)


@pytest.mark.parametrize("e", [[[0]], [[2]], [[np.nan]], [[0.5]], [[1, 1]], [1], [[True]]])
def test_invalid_decisions_raise(e):
    ctrl = AdaptiveDelta(-1.0, 1.0)
    with pytest.raises(ValueError, match="e must"):
        ctrl.step(np.array(e))


def test_invalid_n_rows_raise():
    with pytest.raises(ValueError, match="n_rows"):
        AdaptiveDelta(-1.0, 1.0).reset(0)


def test_step_row_checks_its_input_and_needs_one_row():
    ctrl = AdaptiveDelta(-1.0, 1.0)
    with pytest.raises(ValueError, match="e must be 1 decisions"):
        ctrl.step_row([0])
    with pytest.raises(ValueError, match="magnitude must be 1 integers"):
        ctrl.step_row([1], magnitude=[1])
    ctrl.reset(2)
    with pytest.raises(ValueError, match="one row"):
        ctrl.step_row([1])


def test_step_row_keeps_the_batched_step_views():
    """A view of A taken before a one-row step keeps its value, as it does across a batched step."""
    rows, batched = AdaptiveDelta([-1.0, 0.0], [1.0, 5.0]), AdaptiveDelta([-1.0, 0.0], [1.0, 5.0])
    before_row, before_batched = rows.A, batched.A
    rows.step_row([1, -1])
    batched.step([[1, -1]])
    assert before_row.tobytes() == before_batched.tobytes()
    assert rows.A.tobytes() == batched.A.tobytes() and rows.e_prev.tolist() == [[1, -1]]


@pytest.mark.parametrize("integer_path", [True, False])
def test_a_handed_over_decision_array_becomes_e_prev_and_steps_as_a_copied_one(integer_path, monkeypatch):
    # the arithmetic path (a step by the transition table keeps no decision array: see test_state_table.py)
    monkeypatch.setattr(controller_module, "TABLE_SIZE", 0)
    rng = np.random.default_rng(3)
    copied, handed = (AdaptiveDelta(-1.0, 1.0, resolution=64, integer_path=integer_path) for _ in range(2))
    copied.reset(5)
    handed.reset(5)
    for _ in range(200):
        e = rng.choice([-1, 1], size=(5, 1))
        np.testing.assert_array_equal(copied.step(e, validate=False), handed.step(e, validate=False, copy=False))
        assert np.shares_memory(handed.e_prev, e) and not np.shares_memory(copied.e_prev, e)
    np.testing.assert_array_equal(copied.delta, handed.delta)


@pytest.mark.parametrize("kwargs", [
    dict(resolution=256), dict(resolution=17, delta_max=4.0, initial_action=[-2.0, 10.0]),
    dict(resolution=65, delta_max=64.0, skew=("power", 2.0)),  # computed, not tabulated
])
def test_the_batched_step_gives_the_grid_formula_of_its_levels(kwargs):
    # A of an integer-path step (looked up in a table) is action_at of the level, on every row
    ctrl = AdaptiveDelta([-2.0, 0.0], [2.0, 10.0], **kwargs)
    ctrl.reset(64)
    rng = np.random.default_rng(4)
    seen = set()
    for t in range(300):
        A = ctrl.step(rng.choice([-1, 1], size=(64, 2)))
        np.testing.assert_array_equal(A, ctrl.action_at(ctrl.level))
        seen.update(ctrl.level[:, 0].tolist())
        if t % 7 == 0:
            ctrl.reset_rows(rng.integers(0, 64, size=5))
    assert {0.0, float(kwargs["resolution"] - 1)} <= {float(x) for x in seen}  # both bounds were reached


def test_unchecked_reset_rows_resets_as_the_checked_one():
    checked, unchecked = AdaptiveDelta(-1.0, 1.0, resolution=64), AdaptiveDelta(-1.0, 1.0, resolution=64)
    rng = np.random.default_rng(5)
    for ctrl in (checked, unchecked):
        ctrl.reset(8)
    for _ in range(100):
        e = rng.choice([-1, 1], size=(8, 1))
        checked.step(e)
        unchecked.step(e)
        rows = rng.permutation(8)[: rng.integers(0, 4)]
        checked.reset_rows(rows)
        unchecked.reset_rows(rows, validate=False)
        np.testing.assert_array_equal(checked.A, unchecked.A)
        np.testing.assert_array_equal(checked.delta, unchecked.delta)
        np.testing.assert_array_equal(checked.e_prev, unchecked.e_prev)
    with pytest.raises(ValueError, match="rows"):
        checked.reset_rows([8])


def test_a_handed_over_strided_decision_array_is_copied_and_rows_still_reset():
    ctrl = AdaptiveDelta(-1.0, 1.0, resolution=64)
    ctrl.reset(4)
    wide = np.array([[1, 7], [-1, 7], [1, 7], [-1, 7]], dtype=np.int64)
    ctrl.step(wide[:, :1], validate=False, copy=False)  # a strided view: the controller keeps a copy
    assert not np.shares_memory(ctrl.e_prev, wide)
    ctrl.reset_rows(np.array([1, 3]))
    np.testing.assert_array_equal(ctrl.e_prev, [[1], [0], [1], [0]])
    np.testing.assert_array_equal(ctrl.A[[1, 3]], np.broadcast_to(AdaptiveDelta(-1.0, 1.0, resolution=64).A, (2, 1)))
