"""Binary Action Search's search over the levels: coverage, search paths and the grid."""

import itertools

import numpy as np
import pytest

from sb3_adelta.control.search import BinarySearch


@pytest.mark.parametrize("resolution", [2, 4, 8, 16, 256])
def test_the_searches_reach_every_level_once_and_only_levels(resolution):
    search = BinarySearch(resolution)
    paths = np.array(list(itertools.product([-1, 1], repeat=search.depth)))
    levels = search.levels(paths)
    assert sorted(levels.tolist()) == list(range(resolution))
    ends = search.candidates(paths)[:, -1]
    np.testing.assert_array_equal(ends, levels)  # the last candidate is the level, a whole number


def test_candidates_start_at_the_centre_and_halve_their_moves():
    search = BinarySearch(16)
    e = np.array([1, -1, -1, 1])
    c = search.candidates(e)
    # by hand: 7.5, +4, −2, −1, +0.5
    np.testing.assert_array_equal(c, [7.5, 11.5, 9.5, 8.5, 9.0])
    assert search.levels(e) == 9 and search.depth == 4
    np.testing.assert_array_equal(search.increments, [4.0, 2.0, 1.0, 0.5])


def test_the_search_path_of_random_actions_leads_back_to_their_level():
    search = BinarySearch(256)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-2.0, 2.0, (50, 3))
    levels = search.level_of(actions, -2.0, 2.0)
    path = search.decisions(levels)
    assert path.shape == (50, 3, 8) and set(np.unique(path)) == {-1, 1}
    np.testing.assert_array_equal(search.levels(path), levels)
    np.testing.assert_array_equal(search.candidates(path)[..., -1], levels)
    step = 4.0 / 255
    assert np.all(np.abs(search.action_at(levels, -2.0, 2.0) - actions) <= step / 2 + 1e-12)
    np.testing.assert_array_equal(search.level_of([-2.0, 2.0], -2.0, 2.0), [0, 255])  # the grid's ends


@pytest.mark.parametrize("resolution", [0, 1, 3, 12, 2.0, True, "8"])
def test_resolution_must_be_a_power_of_two(resolution):
    with pytest.raises(ValueError, match="resolution must be a power of two"):
        BinarySearch(resolution)


def test_bad_decisions_levels_and_actions_are_named():
    search = BinarySearch(8)
    with pytest.raises(ValueError, match="decisions must be ±1 with log2 R = 3"):
        search.levels([1, -1])
    with pytest.raises(ValueError, match="decisions must be ±1"):
        search.candidates([1, 0, -1])
    with pytest.raises(ValueError, match=r"levels must be integers in \[0, 8\)"):
        search.decisions([8])
    with pytest.raises(ValueError, match="levels must be integers"):
        search.decisions([1.0])
    with pytest.raises(ValueError, match=r"action must be finite and lie in \[low, high\] = \[-1.0, 1.0\]"):
        search.level_of([1.5], -1.0, 1.0)
    with pytest.raises(ValueError, match="action must be finite"):
        search.level_of([np.nan], -1.0, 1.0)
    with pytest.raises(ValueError, match="high must be above low"):
        search.level_of([0.0], 1.0, 1.0)
