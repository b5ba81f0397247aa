"""Q-function objects: one FQI loop for either regressor, safe arrays, and the names that moved."""

import json

import numpy as np
import pytest

from sb3_adelta import FQI
from sb3_adelta.learners.fqi import fitted_q_iteration, fqi_linear
from sb3_adelta.learners.policies import LinearQPolicy, TreeQPolicy
from sb3_adelta.linear.basis import pendulum_basis
from sb3_adelta.linear.features import prepare
from sb3_adelta.linear.modelfile import ModelFileError
from sb3_adelta.linear.qfunctions import Backup, LinearQ, LinearRegression, TreeEnsemble, TreeQ
from sb3_adelta.linear.transitions import Transitions


def random_transitions(n=400, seed=0):
    rng = np.random.default_rng(seed)
    obs = rng.normal(size=(n, 3))
    return Transitions(obs, rng.integers(0, 3, n), rng.normal(size=n), obs + 0.1 * rng.normal(size=(n, 3)),
                       rng.random(n) < 0.05)


def test_linear_q_is_phi_times_w_and_checks_its_weights():
    basis = pendulum_basis(True)
    w = np.random.default_rng(1).normal(size=3 * basis.n_features)
    q = LinearQ(basis, w)
    obs = np.random.default_rng(2).normal(size=(5, 3))
    assert q.n_actions == 3
    np.testing.assert_array_equal(q.q_values(obs), basis.q_values(obs, w))
    with pytest.raises(ValueError, match="weights"):
        LinearQ(basis, w[:-1])
    with pytest.raises(ValueError, match="finite"):
        LinearQ.from_arrays({"weights": np.full_like(w, np.nan)}, basis, 3)
    np.testing.assert_array_equal(LinearQ.from_arrays(q.arrays(), basis, 3).weights, w)


def test_fqi_loop_with_the_linear_regression_is_fqi_linear():
    t, basis = random_transitions(), pendulum_basis(True)
    p = prepare(t, basis, 3)
    w_loop, log_loop = fitted_q_iteration(LinearRegression(p, 1e-3), 0.9, 7)
    w, log = fqi_linear(p, 0.9, 7, ridge=1e-3)
    assert np.array_equal(w_loop, w) and log_loop == log


def test_fqi_loop_does_not_care_which_regression_it_runs():
    class Tabular:  # Q(s, a) = the mean target of (s, a): a regression the loop has never seen
        def __init__(self, t):
            self.rewards, self.terminated, self.t = t.rewards, t.terminated, t

        def fit(self, target, iteration):
            return Backup(target.copy(), np.full(len(target), target.max()), float(iteration), 0)

    t = random_transitions(50)
    fitted, log = fitted_q_iteration(Tabular(t), 0.5, 3)
    target = np.zeros(len(t))
    for _ in range(3):  # Q_{i+1} = r + γ max Q_i, by hand
        target = t.rewards + 0.5 * np.where(t.terminated, 0.0, target.max())
    np.testing.assert_array_equal(fitted, target)
    assert [e.weight_change for e in log] == [1.0, 2.0, 3.0]


@pytest.mark.parametrize("regressor,q_class,policy_class", [("linear", LinearQ, LinearQPolicy),
                                                             ("extra_trees", TreeQ, TreeQPolicy)])
def test_fqi_holds_the_q_function_of_its_regressor(regressor, q_class, policy_class, tmp_path):
    model = FQI(env="DiscretePendulum-v0", seed=0, regressor=regressor, n_estimators=3, n_iterations=2)
    assert isinstance(model.policy, policy_class) and isinstance(model.policy.q, q_class)
    model.learn(0, n_episodes=10)
    obs = np.random.default_rng(0).normal(size=(6, model.observation_space.shape[0]))
    np.testing.assert_array_equal(model.q_values(obs), model.policy.q.q_values(obs))
    model.save(tmp_path / "m.zip")
    loaded = FQI.load(tmp_path / "m.zip")
    assert isinstance(loaded.policy.q, q_class)
    np.testing.assert_array_equal(loaded.q_values(obs), model.q_values(obs))


def test_tree_q_before_fitting_is_zero_and_after_loading_an_ensemble():
    q = TreeQ(None, 3, 2)
    assert np.array_equal(q.q_values(np.zeros((4, 3))), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="nothing to save"):
        q.arrays()
    model = FQI(env="DiscretePendulum-v0", seed=0, regressor="extra_trees", n_estimators=2, n_iterations=1)
    model.learn(0, n_episodes=5)
    rebuilt = TreeQ.from_arrays(model.policy.q.arrays(), model.basis, int(model.action_space.n))
    assert isinstance(rebuilt.ensemble, TreeEnsemble)
    obs = np.random.default_rng(1).normal(size=(8, model.basis.obs_dim))
    np.testing.assert_array_equal(rebuilt.q_values(obs), model.q_values(obs))


def test_a_file_whose_regressor_names_no_q_function_is_refused(tmp_path):
    model = FQI(env="DiscretePendulum-v0", seed=0, n_iterations=1)
    model.learn(0, n_episodes=5)
    model.save(tmp_path / "m.zip")
    with np.load(tmp_path / "m.zip", allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    for bad in ("svm", ["linear"]):
        config = json.loads(str(arrays["config"]))
        config["hyperparameters"]["regressor"] = bad
        with open(tmp_path / "bad.zip", "wb") as f:
            np.savez(f, **{**arrays, "config": np.array(json.dumps(config))})
        with pytest.raises(ModelFileError, match="regressor"):
            FQI.load(tmp_path / "bad.zip")


def test_a_linear_policy_holds_its_weights_in_its_q_function():
    policy = LinearQPolicy(pendulum_basis(True), 3)
    policy.weights = np.ones(3 * policy.basis.n_features)
    assert np.array_equal(policy.q.weights, policy.weights)
