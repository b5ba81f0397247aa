"""DecQN: decoupled heads that are exact on a separable reward, DQN itself with one head, SB3's interface."""

from __future__ import annotations

import csv

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3 import DQN
from stable_baselines3.common.buffers import NStepReplayBuffer
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import configure
from stable_baselines3.common.type_aliases import ReplayBufferSamples

import sb3_adelta
from sb3_adelta import mirror_of
from sb3_adelta.learners.buffers import HeadRewardReplayBuffer, MirroredReplayBuffer
from sb3_adelta.learners.decqn import DecQN, DecQNPolicy, LinearDecQNPolicy


@pytest.fixture(autouse=True)
def one_torch_thread():
    """Small networks: threads spinning on shared cores only slow them down."""
    before = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(before)


W = np.array([1.0, -1.0, 2.0])  # variable j's best bit is 1 where W_j s_j > 0


class SeparableEnv(gym.Env):
    """One-step episodes on s uniform in [-1, 1]^3 with a reward that is a sum over the action variables.

    ``MultiBinary(3)``: r = Σ_j (2 a_j − 1) W_j s_j, so a_j = [W_j s_j > 0] is optimal for each j on its own.
    ``MultiDiscrete([3, 2, 4])``: r = −Σ_j |a_j − t_j(s)|, t_j(s) the bin of s_j among k_j equal bins of [−1, 1].
    """

    def __init__(self, action_space: spaces.Space) -> None:
        self.observation_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.action_space = action_space
        self._s = np.zeros(3, np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._s = self.np_random.uniform(-1.0, 1.0, 3).astype(np.float32)
        return self._s, {}

    def step(self, action):
        r = float(reward(self._s[None], np.asarray(action)[None], self.action_space)[0])
        info = {"rewards": head_rewards(self._s, np.asarray(action))} if isinstance(self.action_space,
                                                                                     spaces.MultiBinary) else {}
        return self._s, r, True, False, info


def best_choices(s: np.ndarray, space: spaces.Space) -> np.ndarray:
    if isinstance(space, spaces.MultiBinary):
        return (W * s > 0).astype(np.int64)
    return np.minimum(((s + 1.0) / 2.0 * space.nvec).astype(np.int64), space.nvec - 1)


def head_rewards(s: np.ndarray, a: np.ndarray) -> np.ndarray:
    """MultiBinary(3)'s reward per variable, (2 a_j − 1) W_j s_j: the reward is their sum."""
    return ((2 * a - 1) * W * s).astype(np.float32)


def reward(s: np.ndarray, a: np.ndarray, space: spaces.Space) -> np.ndarray:
    if isinstance(space, spaces.MultiBinary):
        return ((2 * a - 1) * W * s).sum(axis=1)
    return -np.abs(a - best_choices(s, space)).sum(axis=1)


class ActionSpaceEnv(gym.Env):
    """An env with a given action space (for the refusals)."""

    def __init__(self, action_space: spaces.Space) -> None:
        self.observation_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.action_space = action_space

    def reset(self, *, seed=None, options=None):
        return np.zeros(2, np.float32), {}

    def step(self, action):
        return np.zeros(2, np.float32), 0.0, True, False, {}


class OneVariable(gym.ActionWrapper):
    """A Discrete(k) env as MultiDiscrete([k]): the same env with one decoupled head."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.action_space = spaces.MultiDiscrete([env.action_space.n])

    def action(self, action):
        return int(action[0])


@pytest.mark.parametrize("space", [spaces.MultiBinary(3), spaces.MultiDiscrete([3, 2, 4])], ids=str)
def test_each_head_learns_its_own_best_choice_on_a_separable_reward(space):
    model = DecQN("MlpPolicy", SeparableEnv(space), learning_rate=5e-3, learning_starts=200, batch_size=64,
                  train_freq=1, target_update_interval=100, exploration_fraction=0.3, seed=0,
                  policy_kwargs={"net_arch": [64]}).learn(1500)
    grid = np.stack(np.meshgrid(*[np.linspace(-0.95, 0.95, 8)] * 3, indexing="ij"), -1).reshape(-1, 3)
    s = grid.astype(np.float32)
    if isinstance(space, spaces.MultiBinary):  # away from the boundaries W_j s_j = 0
        s = s[np.all(np.abs(s) > 0.25, axis=1)]
    else:  # away from the bin edges
        edges = [np.linspace(-1, 1, k + 1) for k in space.nvec]
        far = [np.min(np.abs(s[:, j, None] - e[None]), axis=1) > 0.12 for j, e in enumerate(edges)]
        s = s[np.all(far, axis=0)]
    actions, _ = model.predict(s, deterministic=True)
    np.testing.assert_array_equal(actions, best_choices(s, space))
    with th.no_grad():
        q = model.q_net(th.as_tensor(s)).numpy()  # (batch, n, max k)
    if isinstance(space, spaces.MultiBinary):  # Q_j(s, 1) − Q_j(s, 0) has the sign of W_j s_j
        assert np.all(np.sign(q[:, :, 1] - q[:, :, 0]) == np.sign(W * s))
    else:  # the padding of the short heads is −inf and never chosen
        assert np.all(np.isneginf(q[:, 1, 2:])) and np.all(np.isneginf(q[:, 0, 3:]))


def dqn_kwargs(seed: int = 3) -> dict:
    return dict(learning_starts=50, batch_size=16, train_freq=1, target_update_interval=50, seed=seed,
                learning_rate=1e-3, exploration_fraction=0.5, policy_kwargs={"net_arch": [16, 16]})


@pytest.mark.parametrize("discrete, decoupled", [
    (lambda: gym.make("AdaptiveDeltaPendulum-v0"), lambda: gym.make("AdaptiveDeltaPendulum-v0",
                                                                      action_space="multibinary")),
    (lambda: gym.make("DiscretePendulum-v0"), lambda: OneVariable(gym.make("DiscretePendulum-v0"))),
], ids=["MultiBinary(1)", "MultiDiscrete([3])"])
def test_one_head_is_dqn_draw_for_draw(discrete, decoupled):
    """With one head DecQN is DQN: the same warm-up and ε draws, minibatches, updates and greedy actions."""
    dqn = DQN("MlpPolicy", discrete(), **dqn_kwargs()).learn(300)
    decqn = DecQN("MlpPolicy", decoupled(), **dqn_kwargs()).learn(300)
    assert dqn._n_updates == decqn._n_updates == 250
    np.testing.assert_array_equal(dqn.replay_buffer.actions[:300, :, 0], decqn.replay_buffer.actions[:300, :, 0])
    start = DQN("MlpPolicy", discrete(), **dqn_kwargs())
    mine, theirs = dict(decqn.policy.named_parameters()), dict(dqn.policy.named_parameters())
    assert mine.keys() == theirs.keys()
    for name, p in theirs.items():
        np.testing.assert_allclose(mine[name].detach().numpy(), p.detach().numpy(), rtol=0, atol=1e-6, err_msg=name)
    assert not th.equal(start.policy.q_net.q_net[0].weight, dqn.policy.q_net.q_net[0].weight)  # it did learn
    obs = np.random.default_rng(0).normal(size=(64, dqn.observation_space.shape[0])).astype(np.float32)
    np.testing.assert_allclose(heads(decqn.q_net, obs)[:, 0], heads(dqn.q_net, obs), rtol=0, atol=1e-5)
    np.testing.assert_array_equal(decqn.predict(obs, deterministic=True)[0][:, 0],
                                  dqn.predict(obs, deterministic=True)[0])


@pytest.mark.filterwarnings("error:`n_steps=3` is ignored")  # SB3 warns so when a DQN with n_steps loads
def test_save_load_round_trip_and_continued_learning(tmp_path):
    env = gym.make("AdaptiveDeltaBicycle-v0", action_space="multibinary")
    model = DecQN("MlpPolicy", env, aggregation="sum", double_q=True, n_steps=3, **dqn_kwargs()).learn(150)
    model.save(tmp_path / "decqn")
    loaded = DecQN.load(tmp_path / "decqn", env=env)
    assert (loaded.aggregation, loaded.double_q, loaded.n_steps) == ("sum", True, 3)
    assert type(loaded.policy) is DecQNPolicy and isinstance(loaded.replay_buffer, NStepReplayBuffer)
    obs = np.random.default_rng(1).normal(size=(50, 8)).astype(np.float32)
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    assert loaded.predict(obs[0], deterministic=True)[0].shape == (2,)
    loaded.learn(100, reset_num_timesteps=False)
    assert loaded.num_timesteps == 250 and loaded._n_updates > model._n_updates


@pytest.mark.parametrize("make_env", [
    lambda: gym.make("AdaptiveDeltaBicycle-v0", action_space="multibinary"),
    lambda: gym.wrappers.DiscretizeAction(gym.make("ContinuousBicycle-v0"), (3, 5), multidiscrete=True),
], ids=["MultiBinary", "MultiDiscrete"])
def test_mirrored_replay_buffer_pairs_each_decision_with_its_image(make_env):
    """On MultiBinary each reflected variable's bit flips, on MultiDiscrete its bins reverse."""
    env = make_env()
    mirror = mirror_of(env)
    model = DecQN(LinearDecQNPolicy, env, replay_buffer_class=MirroredReplayBuffer,
                  replay_buffer_kwargs={"mirror": mirror.config()}, policy_kwargs={"zero_init": True},
                  learning_starts=60, batch_size=8, seed=0).learn(120)
    batch = model.replay_buffer.sample(40)
    obs, actions = batch.observations.numpy(), batch.actions.numpy().astype(np.int64)
    np.testing.assert_array_equal(obs[20:], mirror.observations(obs[:20]))
    np.testing.assert_array_equal(actions[20:], mirror.actions(actions[:20]))
    if isinstance(env.action_space, spaces.MultiBinary):
        np.testing.assert_array_equal(actions[20:], 1 - actions[:20])  # both of the bicycle's variables reflect
    else:
        np.testing.assert_array_equal(actions[20:], [2, 4] - actions[:20])
    assert model.q_net.q_net[-1].out_features == (4 if isinstance(env.action_space, spaces.MultiBinary) else 8)


def test_two_envs_train_and_log_dqns_keys(tmp_path):
    venv = make_vec_env("AdaptiveDeltaBicycle-v0", n_envs=2, env_kwargs={"action_space": "multibinary"}, seed=0)
    model = DecQN("MlpPolicy", venv, **dqn_kwargs())
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(400, log_interval=1)
    assert model.num_timesteps == 400 and model.replay_buffer.pos == 200 and model._n_updates > 0
    stored = model.replay_buffer.actions[:200]  # (steps, envs, heads): both envs' own decisions
    assert stored.shape == (200, 2, 2) and not np.array_equal(stored[:, 0], stored[:, 1])
    actions, _ = model.predict(venv.reset(), deterministic=False)
    assert actions.shape == (2, 2) and venv.action_space.contains(actions[0].astype(np.int8))
    with open(tmp_path / "progress.csv") as f:
        keys = set(next(csv.reader(f)))
    assert {"train/loss", "train/learning_rate", "train/n_updates", "rollout/exploration_rate"} <= keys


def test_exploration_is_per_head():
    """With ε = 1 every head of every row draws on its own: the rows are not one joint draw repeated."""
    model = DecQN("MlpPolicy", SeparableEnv(spaces.MultiBinary(3)), seed=0)
    model.exploration_rate = 1.0
    obs = np.zeros((4000, 3), np.float32)
    actions, _ = model.predict(obs)
    assert actions.shape == (4000, 3)
    np.testing.assert_allclose(actions.mean(axis=0), 0.5, atol=0.04)
    np.testing.assert_allclose(np.corrcoef(actions.T.astype(float))[np.triu_indices(3, 1)], 0.0, atol=0.06)
    model.exploration_rate = 0.0
    greedy = model.predict(obs[:10], deterministic=True)[0]
    np.testing.assert_array_equal(model.predict(obs[:10])[0], greedy)


@pytest.mark.parametrize("space, message", [
    (spaces.Box(-1, 1, (2,)), r"MultiBinary\(n\) or MultiDiscrete\(nvec\) action space, got Box"),
    (spaces.Discrete(4), r"got Discrete\(4\): for a Discrete action space use DQN"),
    (spaces.MultiBinary([2, 2]), r"1-D MultiBinary action space .* of shape \(2, 2\)"),
    (spaces.MultiDiscrete([[2, 2], [2, 2]]), r"(?s)1-D MultiDiscrete action space .* nvec of shape \(2, 2\)"),
])
def test_bad_action_spaces_are_refused_naming_the_space(space, message):
    with pytest.raises(ValueError, match=message):
        DecQN("MlpPolicy", ActionSpaceEnv(space))


def test_a_multidiscrete_start_is_kept_out_of_the_heads():
    """Heads count choices from 0; the env gets (and the buffer stores) the space's own values."""
    space = spaces.MultiDiscrete([3, 2], start=[1, -1])
    model = DecQN("MlpPolicy", ActionSpaceEnv(space), learning_starts=20, batch_size=8, train_freq=1,
                  exploration_fraction=1.0, seed=0).learn(60)
    stored = model.replay_buffer.actions[:60, 0]
    assert all(space.contains(a.astype(np.int64)) for a in stored) and set(stored[:, 1]) == {-1, 0}
    with th.no_grad():  # the loss takes head j's unit a_j − start_j of each stored action
        obs = th.as_tensor(model.replay_buffer.observations[:60, 0])
        chosen = model.q_net.chosen_values(model.q_net.unit_values(obs), model.q_net.choices(th.as_tensor(stored)))
        q = model.q_net(obs).numpy()
    np.testing.assert_array_equal(chosen.numpy(), np.take_along_axis(q, (stored - [1, -1])[:, :, None], 2)[:, :, 0])
    actions, _ = model.predict(np.zeros((5, 2), np.float32), deterministic=True)
    assert all(space.contains(a) for a in actions)
    with th.no_grad():
        q = model.q_net(th.zeros(1, 2)).numpy()[0]
    np.testing.assert_array_equal(actions[0], q.argmax(axis=1) + [1, -1])


def test_bad_options_are_refused():
    env = SeparableEnv(spaces.MultiBinary(3))
    with pytest.raises(ValueError, match="aggregation must be one of 'mean', 'sum', got 'max'"):
        DecQN("MlpPolicy", env, aggregation="max")
    with pytest.raises(TypeError, match="double_q must be True or False"):
        DecQN("MlpPolicy", env, double_q="yes")
    with pytest.raises(ValueError, match="n_steps=3 takes SB3's NStepReplayBuffer, which replay_buffer_class "
                                         "MirroredReplayBuffer is not"):
        DecQN("MlpPolicy", env, n_steps=3, replay_buffer_class=MirroredReplayBuffer)


def perturbed(model: DecQN) -> DecQN:
    """The target network moved away from the online one, so double Q and plain targets differ."""
    with th.no_grad():
        for p in model.q_net_target.parameters():
            p.add_(th.randn_like(p))
    return model


def heads(net, obs: np.ndarray) -> np.ndarray:
    with th.no_grad():
        return net(th.as_tensor(obs)).numpy().astype(np.float64)


@pytest.mark.parametrize("aggregation, double_q", [("mean", False), ("sum", False), ("mean", True), ("sum", True)])
def test_the_target_is_the_aggregate_of_each_heads_next_value(aggregation, double_q):
    th.manual_seed(0)
    space = spaces.MultiDiscrete([3, 2, 4])
    model = perturbed(DecQN("MlpPolicy", SeparableEnv(space), gamma=0.9, aggregation=aggregation,
                            double_q=double_q, seed=0))
    rng = np.random.default_rng(2)
    next_obs = rng.uniform(-1, 1, (6, 3)).astype(np.float32)
    rewards, dones = rng.normal(size=(6, 1)).astype(np.float32), np.array([[0], [1], [0], [0], [1], [0]], np.float32)
    batch = ReplayBufferSamples(th.zeros(6, 3), th.zeros(6, 3), th.as_tensor(next_obs), th.as_tensor(dones),
                                th.as_tensor(rewards))
    target, online = heads(model.q_net_target, next_obs), heads(model.q_net, next_obs)
    expected = np.empty(6)
    for i in range(6):  # row by row, head by head, as the definition reads
        values = []
        for j, k in enumerate(space.nvec):
            b = int(np.argmax(online[i, j, :k])) if double_q else int(np.argmax(target[i, j, :k]))
            values.append(target[i, j, b])
        agg = np.mean(values) if aggregation == "mean" else np.sum(values)
        expected[i] = rewards[i, 0] + 0.9 * (1 - dones[i, 0]) * agg
    got = model.target_q_values(batch).numpy()[:, 0]
    np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-5)
    if double_q:  # the online argmax is not the target's on these rows, so the option changes the target
        model.double_q = False
        assert not np.allclose(model.target_q_values(batch).numpy()[:, 0], got)


def test_n_step_targets_use_sb3s_n_step_returns():
    """n_steps=3: the target of step t is r_t + γ r_t+1 + γ² r_t+2 + γ³ · aggregate max Q_target(s_t+3), cut at the
    episode's end (there γ^h stops counting and nothing is bootstrapped)."""
    env = SeparableEnv(spaces.MultiBinary(3))
    model = perturbed(DecQN("MlpPolicy", env, gamma=0.8, n_steps=3, seed=0))
    buffer = model.replay_buffer
    assert isinstance(buffer, NStepReplayBuffer) and buffer.n_steps == 3 and buffer.gamma == 0.8
    rng = np.random.default_rng(3)
    obs = rng.uniform(-1, 1, (7, 3)).astype(np.float32)
    ends = [False, False, False, False, True, False]  # an episode of 5 steps, then one more
    for t in range(6):
        buffer.add(obs[t][None], obs[t + 1][None], np.array([[1, 0, 1]]), np.array([t + 1.0]), np.array([ends[t]]),
                   [{}])
    batch = buffer._get_samples(np.array([0, 2, 3]))
    q = heads(model.q_net_target, obs).max(axis=2).mean(axis=1)  # aggregate max Q_target at each s
    expected = [1 + 0.8 * 2 + 0.64 * 3 + 0.8**3 * q[3],  # s_0 → s_3
                3 + 0.8 * 4 + 0.64 * 5,  # s_2: the episode ends at step 4, nothing bootstrapped
                4 + 0.8 * 5]
    np.testing.assert_allclose(model.target_q_values(batch).numpy()[:, 0], expected, rtol=1e-5)


def test_head_rewards_give_each_head_its_own_variables_value():
    """One-step episodes with a reward per variable: each head's Q_j(s, b) converges to that variable's own
    reward (2b − 1) W_j s_j, not only to the right argmax (the joint loss pins the heads' sum alone)."""
    model = DecQN("MlpPolicy", SeparableEnv(spaces.MultiBinary(3)), head_rewards="rewards", aggregation="sum",
                  learning_rate=5e-3, learning_starts=200, batch_size=64, train_freq=1, target_update_interval=100,
                  exploration_fraction=0.3, seed=0, policy_kwargs={"net_arch": [64]}).learn(2000)
    assert isinstance(model.replay_buffer, HeadRewardReplayBuffer)
    s = np.random.default_rng(0).uniform(-0.9, 0.9, (200, 3)).astype(np.float32)
    with th.no_grad():
        q = model.q_net(th.as_tensor(s)).numpy()
    expected = np.stack([-W * s, W * s], axis=2)  # (batch, head, b)
    assert np.abs(q - expected).mean() < 0.1, np.abs(q - expected).mean()
    far = np.all(np.abs(s) > 0.25, axis=1)
    np.testing.assert_array_equal(model.predict(s[far], deterministic=True)[0], best_choices(s[far],
                                                                                           spaces.MultiBinary(3)))


def test_head_reward_targets_are_each_heads_own():
    th.manual_seed(0)
    model = perturbed(DecQN("MlpPolicy", SeparableEnv(spaces.MultiBinary(3)), gamma=0.9, head_rewards="rewards",
                            seed=0))
    rng = np.random.default_rng(2)
    next_obs = rng.uniform(-1, 1, (6, 3)).astype(np.float32)
    rewards, dones = rng.normal(size=(6, 3)).astype(np.float32), np.array([[0], [1], [0], [0], [1], [0]], np.float32)
    batch = ReplayBufferSamples(th.zeros(6, 3), th.zeros(6, 3), th.as_tensor(next_obs), th.as_tensor(dones),
                                th.as_tensor(rewards))
    expected = rewards + 0.9 * (1 - dones) * heads(model.q_net_target, next_obs).max(axis=2)
    np.testing.assert_allclose(model.target_q_values(batch).numpy(), expected, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("n_steps", [1, 3])
def test_head_reward_returns_are_sb3s_n_step_returns_per_head(n_steps):
    """Two envs, episodes ending by termination and by time limit: each head's return is cut where SB3's is,
    and where the reward is the heads' mean so is SB3's return."""
    space = spaces.MultiBinary(3)
    buffer = HeadRewardReplayBuffer(80, spaces.Box(-1, 1, (2,)), space, device="cpu", n_envs=2, n_steps=n_steps,
                                    gamma=0.8)
    rng = np.random.default_rng(5)
    ends = rng.random((25, 2)) < 0.2
    timeouts = ends & (rng.random((25, 2)) < 0.5)
    r = rng.normal(size=(25, 2, 3)).astype(np.float32)
    for t in range(25):
        infos = [{"rewards": r[t, e], "TimeLimit.truncated": bool(timeouts[t, e])} for e in range(2)]
        obs = np.array([[t, e] for e in range(2)], dtype=np.float32)
        buffer.add(obs, obs + 0.5, rng.integers(0, 2, (2, 3)), r[t].mean(axis=1), ends[t], infos)
    inds = np.arange(25)
    np.random.seed(1)  # noqa: NPY002
    samples = buffer._get_samples(inds)
    np.random.seed(1)  # noqa: NPY002
    envs = np.random.randint(0, 2, size=25)  # noqa: NPY002  (the env each sample was drawn from)
    plain = NStepReplayBuffer(80, spaces.Box(-1, 1, (2,)), space, device="cpu", n_envs=2, n_steps=n_steps, gamma=0.8)
    for name in ("observations", "next_observations", "actions", "rewards", "dones", "timeouts"):
        getattr(plain, name)[:] = getattr(buffer, name)
    plain.pos = 25
    np.random.seed(1)  # noqa: NPY002
    scalar = plain._get_samples(inds)
    got = samples.rewards.numpy()
    np.testing.assert_allclose(got.mean(axis=1), scalar.rewards.numpy()[:, 0], rtol=1e-5, atol=1e-6)
    for name in ("observations", "actions", "next_observations", "dones", "discounts"):  # all but rewards: SB3's
        np.testing.assert_array_equal(getattr(samples, name).numpy(), getattr(scalar, name).numpy(), err_msg=name)
    for i in range(25):  # the definition, step by step
        e, total = envs[i], np.zeros(3)
        for k in range(n_steps):
            t = i + k
            total += 0.8**k * r[t, e]
            if ends[t, e] or t == 24:
                break
        np.testing.assert_allclose(got[i], total, rtol=1e-5, atol=1e-6)


def test_head_rewards_are_refused_without_their_info_or_with_another_buffer():
    env = SeparableEnv(spaces.MultiBinary(3))
    with pytest.raises(ValueError, match="head_rewards must be an info key"):
        DecQN("MlpPolicy", env, head_rewards="")
    with pytest.raises(ValueError, match="replay_buffer_class MirroredReplayBuffer cannot be used with it"):
        DecQN("MlpPolicy", env, head_rewards="rewards", replay_buffer_class=MirroredReplayBuffer)
    with pytest.raises(ValueError, match=r"from info\['per_variable'\], which the env does not give"):
        DecQN("MlpPolicy", env, head_rewards="per_variable", learning_starts=5).learn(10)
    with pytest.raises(ValueError, match=r"info\['force'\] must hold one reward per action variable \(1\) .* "
                                         r"got shape \(\)"):
        DecQN("MlpPolicy", gym.make("AdaptiveDeltaPendulum-v0", action_space="multibinary"), head_rewards="force",
              learning_starts=5).learn(10)


def test_head_rewards_survive_save_and_load(tmp_path):
    env = gym.make("AdaptiveDeltaPendulumArray-v0", n=3, action_space="multibinary")
    model = DecQN("MlpPolicy", env, head_rewards="rewards", n_steps=3, **dqn_kwargs()).learn(120)
    model.save(tmp_path / "decqn")
    loaded = DecQN.load(tmp_path / "decqn", env=env)
    assert loaded.head_rewards == "rewards" and isinstance(loaded.replay_buffer, HeadRewardReplayBuffer)
    assert loaded.replay_buffer.n_steps == 3 and loaded.replay_buffer.reward_key == "rewards"
    loaded.learn(60, reset_num_timesteps=False)
    assert loaded.replay_buffer.head_rewards[:60].any()


def test_decqn_is_a_public_name():
    assert sb3_adelta.DecQN is DecQN and sb3_adelta.LinearDecQNPolicy is LinearDecQNPolicy
    assert DecQN.policy_aliases["MlpPolicy"] is DecQNPolicy
