"""The basis arrays the torch features (dqn_linear) and the C export read, through public read-only accessors."""

import numpy as np

from sb3_adelta.linear.basis import BicycleBasis, PolynomialBasis, RBFBasis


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


def test_rbf_flat_pairs_rebuild_the_features():
    import itertools

    from sb3_adelta.linear.basis import pendulum_basis

    b = pendulum_basis(True, 50.0)
    dims, scales, centres = b.flat_pairs
    x = np.random.default_rng(0).uniform(-2, 2, size=(5, 3))
    e = np.exp(-0.5 * (x[:, dims] / scales - centres) ** 2 / b.sigma2)  # one exponential per pair
    starts = np.cumsum([0] + [len(c) for c in b.centers])
    grid = [np.prod([e[:, starts[d] + i] for d, i in enumerate(idx)], axis=0)
            for idx in itertools.product(*[range(len(c)) for c in b.centers])]
    np.testing.assert_allclose(b.features(x)[:, 1:], np.stack(grid, axis=1), rtol=1e-12)


def test_bicycle_variable_sources_name_the_observation_entries_of_the_linear_terms():
    from sb3_adelta.linear.basis import BICYCLE_SCALES, BicycleBasis

    x = np.random.default_rng(1).uniform(-1, 1, size=(4, 8))
    for terms, obs_dim in (("thesis", 8), ("lspi", 6)):
        b = BicycleBasis(terms)
        phi = b.features(x[:, :obs_dim])
        for j, (name, source) in enumerate(zip(("t", "td", "w", "wd", "psi"), b.variable_sources[:5], strict=True)):
            np.testing.assert_allclose(phi[:, b.term_names.index(name)], x[:, source] / BICYCLE_SCALES[j])
        assert b.variable_sources[5] == 5 and (b.variable_sources[6:] == (6, 7)) == (obs_dim == 8)
