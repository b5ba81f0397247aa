"""The basis arrays the torch features read (dqn_linear), through public read-only accessors."""

import numpy as np

from sb3_adelta.basis import BicycleBasis, PolynomialBasis, RBFBasis


def test_rbf_grid_is_the_scaled_centres_and_a_copy():
    basis = RBFBasis([[-1.0, 0.0, 1.0], [-2.0, 2.0]], scales=[1.0, 2.0])
    grid = basis.grid
    assert grid.shape == (6, 2)
    np.testing.assert_array_equal(grid[:, 1], [-1.0, 1.0] * 3)
    grid[0, 0] = 99.0
    assert basis.grid[0, 0] == -1.0  # a copy: the basis is unchanged


def test_polynomial_pairs_and_factors_rebuild_the_features():
    scales = np.array([1.0, 2.0, 0.5])
    basis = PolynomialBasis.full(3, degree=3, scales=scales)
    obs = np.random.default_rng(0).uniform(-0.1, 0.1, (5, 3))
    z = obs.T / scales[:, None]  # the variables the monomials are built of, (obs_dim, n)
    pairs, factors = basis.pairs, basis.factors
    table = np.vstack([np.ones(len(obs)), z[pairs[:, 0]] ** pairs[:, 1][:, None]])
    np.testing.assert_allclose(np.prod(table[factors], axis=1).T, basis.features(obs), rtol=1e-12, atol=0)
    first = int(factors[0, 0])
    factors[0, 0] = first + 7
    assert basis.factors[0, 0] == first  # a copy: the basis is unchanged
    assert BicycleBasis().factors.shape[0] == BicycleBasis().n_features
