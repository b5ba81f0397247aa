"""The real rl-baselines3-zoo trains every shipped entry, and sb3-adelta reads what it writes.

rl_zoo3 runs in a worker process (tests/rl_zoo_worker.py), imported once there: importing it patches
gymnasium's TimeLimit for the whole process, so it is never imported by sb3_adelta or by these tests.
"""

from __future__ import annotations

import io
import json
import os
import pickle
import select
import subprocess
import sys
from collections import OrderedDict
from importlib import resources
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th
import yaml
from stable_baselines3 import DQN
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
from threadpoolctl import threadpool_limits

from sb3_adelta import mirror_of, zoo
from sb3_adelta.cli import main
from sb3_adelta.evaluation.episodes import NormalizedPredictor, evaluate_episodes
from sb3_adelta.learners.buffers import MirroredReplayBuffer
from sb3_adelta.rl_zoo import load_run_yaml, load_vec_normalize, named_class, rl_zoo_spelling, zoo_algorithm

WORKER = Path(__file__).with_name("rl_zoo_worker.py")
SHIPPED = resources.files("sb3_adelta.hyperparams")
PENDULUM = "AdaptiveDeltaPendulum-v0"
STEPS = "200"  # a few hundred steps: every piece is built, filled and trained on, in seconds


def shipped_entries() -> list[tuple[str, str, str]]:
    """(algo, file, env id) of every entry of every shipped file of an algorithm rl_zoo3 trains (dqn, sac: its
    own train; lspi, fqi, decqn: python -m sb3_adelta.rl_zoo)."""
    files = {"dqn": "dqn", "dqn_linear": "dqn", "dqn_discretize": "dqn", "sac": "sac", "ppo": "ppo", "a2c": "a2c",
             "lspi": "lspi", "fqi": "fqi", "decqn": "decqn", "decqn_discretize": "decqn"}
    return [(algo, name, env_id) for name, algo in files.items()
            for env_id in zoo.load_table(algo, SHIPPED.joinpath(f"{name}.yml"))]


@pytest.fixture(scope="module")
def rl_zoo3(tmp_path_factory):
    """``rl_zoo3(argv, via="rl_zoo3")``: run rl_zoo3's train (or ``python -m sb3_adelta.rl_zoo``) in the worker;
    fails the test with its output unless it succeeds."""
    folder = tmp_path_factory.mktemp("rl_zoo3")
    # one BLAS thread, as the sweep's workers: on shared cores, threads spinning on LSPI's small systems
    # made a 200-sample bicycle fit take 25 s instead of 0.1 s
    one = dict.fromkeys(("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"), "1")
    worker = subprocess.Popen([sys.executable, str(WORKER)], cwd=folder, stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True, env={**os.environ, **one})
    jobs = iter(range(1 << 30))

    def run(argv: list[str], via: str = "rl_zoo3") -> None:
        log = folder / f"job{next(jobs)}.log"
        worker.stdin.write(json.dumps({"via": via, "argv": argv, "log": str(log)}) + "\n")
        worker.stdin.flush()
        ready, _, _ = select.select([worker.stdout], [], [], 600)
        answer = worker.stdout.readline() if ready else ""
        if not (answer and json.loads(answer)["ok"]):
            pytest.fail(f"rl_zoo3 {' '.join(argv)} failed:\n{log.read_text()[-4000:] if log.exists() else ''}")

    yield run
    worker.stdin.close()
    try:
        worker.wait(timeout=60)
    except subprocess.TimeoutExpired:
        worker.kill()


def zoo_argv(algo: str, env_id: str, logs: Path, *extra: str, conf: str | None = None) -> list[str]:
    argv = ["--algo", algo, "--env", env_id, "-n", STEPS, "--eval-freq", "-1", "--seed", "0", "-f", str(logs),
            "--num-threads", "1", *extra]
    return argv + (["-conf", conf] if conf else [])


@pytest.mark.parametrize("algo, name, env_id", shipped_entries())
@pytest.mark.filterwarnings("ignore:LSTDQ. the system is singular")  # 200 bicycle samples span too little
def test_rl_zoo3_trains_every_shipped_entry_as_sb3_adelta_does(algo, name, env_id, rl_zoo3, tmp_path):
    conf = str(SHIPPED.joinpath(f"{name}.yml"))
    logs = tmp_path / "logs"
    if algo in ("dqn", "sac"):  # rl_zoo3's own train, as README says, with training from the 50th step on
        rl_zoo3(zoo_argv(algo, env_id, logs, "--gym-packages", "sb3_adelta", "-params", "learning_starts:50",
                         conf=conf))
        params = {"learning_starts": 50}
    elif algo in ("ppo", "a2c"):  # rollouts of 25 steps in each of 8 envs: one update in 200 steps
        params = {"n_steps": 25, **({"batch_size": 40} if algo == "ppo" else {})}
        rl_zoo3(zoo_argv(algo, env_id, logs, "--gym-packages", "sb3_adelta", "-params",
                         *(f"{k}:{v}" for k, v in params.items()), conf=conf))
    elif algo == "decqn":  # not among rl_zoo3's algorithms: python -m sb3_adelta.rl_zoo adds it
        rl_zoo3(zoo_argv(algo, env_id, logs, "-params", "learning_starts:50", conf=conf), via="sb3_adelta")
        params = {"learning_starts": 50}
    else:
        rl_zoo3(zoo_argv(algo, env_id, logs), via="sb3_adelta")  # the shipped file is its default -conf
        params = {}
    run = logs / algo / f"{env_id}_1"
    config = zoo.run_config(run, env_id)
    theirs = zoo.load_model(algo, run, env_id, config)
    if algo in ("ppo", "a2c"):  # trained behind VecNormalize: it predicts through rl_zoo3's saved statistics
        assert isinstance(theirs, NormalizedPredictor)
        theirs = theirs.model
    entry = zoo.resolve(algo, env_id, conf, params=params, n_timesteps=int(STEPS))
    assert config["env_kwargs"] == entry["env_kwargs"]
    ours, n_timesteps, _ = zoo.make_model(algo, env_id, entry, seed=0)
    if algo in ("lspi", "fqi"):  # the same samples and fit: the same Q, bit for bit
        with threadpool_limits(1):  # as in the worker
            ours.learn(n_timesteps)
        assert theirs.num_timesteps == ours.num_timesteps >= int(STEPS)
        mine, zoos = ours.policy.q.arrays(), theirs.policy.q.arrays()
        assert mine.keys() == zoos.keys() and all(np.array_equal(mine[k], zoos[k]) for k in mine)
        return
    # it trained on its buffer, in whole rollouts of train_freq steps (rl-zoo's MountainCar SAC: 32)
    assert int(STEPS) <= theirs.num_timesteps < int(STEPS) + entry.get("train_freq", 1) and theirs._n_updates > 0
    assert type(theirs.policy) is type(ours.policy)
    if algo in ("ppo", "a2c"):  # the same envs behind the same normalization, rl_zoo3's statistics saved
        assert config["n_envs"] == ours.n_envs == entry["n_envs"] and theirs.action_space == ours.action_space
        # A2C keeps the optimizer use_rms_prop chose, not the flag
        assert type(theirs.policy.optimizer) is type(ours.policy.optimizer)
        for key in set(entry) - {"n_timesteps", "env_kwargs", "policy", "learning_rate", "n_envs", "normalize",
                                 "use_rms_prop", "env_wrapper"}:
            assert repr(getattr(theirs, key)) == repr(getattr(ours, key)), key
        return
    assert theirs.action_space == ours.action_space  # an env_wrapper's (DiscretizeAction's) too
    assert theirs.replay_buffer_class is ours.replay_buffer_class
    assert theirs.replay_buffer_kwargs == ours.replay_buffer_kwargs
    if "replay_buffer_class" in entry:  # a shipped mirrored entry states the mirror, as rl_zoo3 needs
        assert theirs.replay_buffer_class is MirroredReplayBuffer
        assert ours.replay_buffer_kwargs["mirror"] == entry["replay_buffer_kwargs"]["mirror"]
    assert theirs.lr_schedule(1.0) == ours.lr_schedule(1.0)  # rl_zoo3 makes the rate a schedule
    for key in set(entry) - {"n_timesteps", "env_kwargs", "policy", "replay_buffer_class", "replay_buffer_kwargs",
                             "learning_rate", "env_wrapper"}:
        assert repr(getattr(theirs, key)) == repr(getattr(ours, key)), key


def test_evaluate_plot_and_export_read_an_rl_zoo3_run(rl_zoo3, tmp_path, capsys):
    logs = tmp_path / "logs"
    rl_zoo3(zoo_argv("dqn", PENDULUM, logs, "--gym-packages", "sb3_adelta", "--env-kwargs", "noise:5.0",
                     conf=str(SHIPPED.joinpath("dqn.yml"))))
    run = logs / "dqn" / f"{PENDULUM}_1"
    assert "OrderedDict" in (run / PENDULUM / "config.yml").read_text()  # what safe_load cannot read
    assert main(["evaluate", "--algo", "dqn", "--env", PENDULUM, "-f", str(logs), "--n-episodes", "7",
                 "--horizon", "60"]) == 0
    metrics = json.loads((run / "metrics.json").read_text())
    # the run's env has rl_zoo3's --env-kwargs (args.yml): the same numbers as an evaluation made by hand
    model = DQN.load(run / f"{PENDULUM}.zip")
    expected = evaluate_episodes(model, gym.make_vec(PENDULUM, num_envs=7, noise=5.0), seed=0, horizon=60).summary()
    assert metrics["episodes"] == 7 and metrics == pytest.approx(json.loads(json.dumps(dict(expected))))
    capsys.readouterr()
    assert main(["plot", "--algo", "dqn", "--env", PENDULUM, "-f", str(logs), "--horizon", "60"]) == 0
    wrote = [Path(line.split(" ", 1)[1]) for line in capsys.readouterr().out.splitlines() if line.startswith("wrote")]
    assert len(wrote) == 3 and all(p.parent == run / "plots" and p.stat().st_size > 0 for p in wrote)
    # a deep MLP is no linear Q: export refuses, naming what it takes
    assert main(["export", "--algo", "dqn", "--env", PENDULUM, "-f", str(logs), "--out", str(tmp_path / "c")]) == 2
    assert "LinearDQNPolicy" in capsys.readouterr().err
    # a linear Q trained by rl_zoo3 exports
    rl_zoo3(zoo_argv("dqn", PENDULUM, logs, "--gym-packages", "sb3_adelta", conf=str(SHIPPED.joinpath(
        "dqn_linear.yml"))))
    assert main(["export", "--algo", "dqn", "--env", PENDULUM, "-f", str(logs), "--out", str(tmp_path / "c")]) == 0
    assert (tmp_path / "c" / "adelta.c").stat().st_size > 0


def test_a_normalized_rl_zoo3_run_is_evaluated_through_its_saved_statistics(rl_zoo3, tmp_path, capsys):
    conf = tmp_path / "norm.yml"
    conf.write_text(f"{PENDULUM}:\n  n_timesteps: 300\n  policy: MlpPolicy\n  learning_starts: 50\n"
                    "  normalize: true\n  env_kwargs: {noise: 5.0}\n")
    logs = tmp_path / "logs"
    rl_zoo3(zoo_argv("dqn", PENDULUM, logs, "--gym-packages", "sb3_adelta", conf=str(conf)))
    run = logs / "dqn" / f"{PENDULUM}_1"
    assert main(["evaluate", "--algo", "dqn", "--env", PENDULUM, "-f", str(logs), "--n-episodes", "5",
                 "--horizon", "60"]) == 0
    metrics = json.loads((run / "metrics.json").read_text())
    venv = gym.make_vec(PENDULUM, num_envs=5, noise=5.0)
    stats = VecNormalize.load(str(run / PENDULUM / "vecnormalize.pkl"), DummyVecEnv([lambda: gym.make(PENDULUM)]))
    model = DQN.load(run / f"{PENDULUM}.zip")

    class Normalized:  # SB3's own normalization of the observations, as the model saw them in training
        def predict(self, obs, deterministic=False):
            return model.predict(stats.normalize_obs(obs), deterministic=deterministic)

    expected = evaluate_episodes(Normalized(), venv, seed=0, horizon=60).summary()
    assert metrics == pytest.approx(json.loads(json.dumps(dict(expected))))
    raw = evaluate_episodes(model, gym.make_vec(PENDULUM, num_envs=5, noise=5.0), seed=0, horizon=60).summary()
    assert raw["mean_abs_action"] != expected["mean_abs_action"]  # the statistics change what it does
    capsys.readouterr()
    assert main(["export", "--algo", "dqn", "--env", PENDULUM, "-f", str(logs), "--out", str(tmp_path / "c")]) == 2
    assert "normalized observations" in capsys.readouterr().err and not (tmp_path / "c").exists()


@pytest.mark.filterwarnings("ignore:LSTDQ. the system is singular")  # 100 samples span too little
def test_lspi_and_fqi_take_rl_zoo3s_device_and_save_as_themselves(tmp_path):
    from sb3_adelta import FQI, LSPI

    for cls in (LSPI, FQI):
        zoo_cls = zoo_algorithm(cls)
        model = zoo_cls(env=PENDULUM, device="auto", seed=0).learn(100)
        model.save(tmp_path / "model")
        assert zoo_cls.__name__ == cls.__name__ and cls.load(tmp_path / "model").num_timesteps == model.num_timesteps
        with pytest.raises(ValueError, match=f"{cls.__name__} fits on the CPU: device must be 'auto' or 'cpu'"):
            zoo_cls(env=PENDULUM, device="cuda")


# ------------------------------------------------------------------ the class spellings, without rl_zoo3


def test_every_spelling_of_a_known_class_resolves_and_nothing_else_does():
    spelt = "importlib.import_module('sb3_adelta.learners.buffers').MirroredReplayBuffer"
    assert rl_zoo_spelling(MirroredReplayBuffer) == spelt
    for name in ("MirroredReplayBuffer", "sb3_adelta.learners.buffers.MirroredReplayBuffer",
                 "sb3_adelta.MirroredReplayBuffer", spelt, spelt.replace("'", '"')):
        assert named_class("replay_buffer_class", name) is MirroredReplayBuffer
        assert zoo.replay_buffer_class(name) is MirroredReplayBuffer
    for bad in ("os.system", "importlib.import_module('os').system", spelt + " ", spelt.replace(".buffers", ""),
                "__import__('os').system('true')", "importlib.import_module( 'sb3_adelta.learners.buffers').X"):
        with pytest.raises(ValueError, match=r"unknown replay_buffer_class .*valid: ReplayBuffer .*"
                                             r"importlib\.import_module\('sb3_adelta\.learners\.buffers'\)"):
            zoo.replay_buffer_class(bad)
    from sb3_adelta.learners.dqn_linear import LinearDQNPolicy

    assert zoo.policy_class("dqn", "sb3_adelta.learners.dqn_linear.LinearDQNPolicy") is LinearDQNPolicy
    with pytest.raises(ValueError, match=r"unknown dqn policy 'os\.system'; valid: MlpPolicy.*"
                                         r"sb3_adelta\.learners\.dqn_linear\.LinearDQNPolicy"):
        zoo.resolve("dqn", PENDULUM, params={"policy": "os.system"})
    from sb3_adelta.learners.decqn import LinearDecQNPolicy

    assert zoo.policy_class("decqn", "sb3_adelta.learners.decqn.LinearDecQNPolicy") is LinearDecQNPolicy
    assert zoo.policy_class("decqn", "LinearDecQNPolicy") is LinearDecQNPolicy
    with pytest.raises(ValueError, match=r"unknown dqn policy 'LinearDecQNPolicy'; valid: .*LinearDQNPolicy$"):
        zoo.policy_class("dqn", "LinearDecQNPolicy")  # one head per variable is not DQN's network
    with pytest.raises(ValueError, match=r"unknown decqn policy 'LinearDQNPolicy'; valid: MlpPolicy, "
                                         r"sb3_adelta\.learners\.decqn\.LinearDecQNPolicy$"):
        zoo.policy_class("decqn", "LinearDQNPolicy")
    with pytest.raises(ValueError, match="unknown replay_buffer_class 'os.system'"):  # refused before building
        zoo.resolve("dqn", PENDULUM, params={"replay_buffer_class": "os.system"})


def test_the_shipped_mirrored_entries_name_their_mirror_for_both_routes():
    for algo, env_id in (("dqn", "AdaptiveDeltaBicycle-v0"), ("sac", "ContinuousBicycle-v0")):
        entry = zoo.resolve(algo, env_id, params={"buffer_size": 1000})
        assert entry["replay_buffer_class"] == rl_zoo_spelling(MirroredReplayBuffer)
        assert entry["replay_buffer_kwargs"] == {"mirror": env_id}
        model, _, _ = zoo.make_model(algo, env_id, entry, seed=0)
        assert isinstance(model.replay_buffer, MirroredReplayBuffer)
        obs = model.observation_space.sample()
        assert np.array_equal(model.replay_buffer.mirror.observations(obs[None]),
                              mirror_of(env_id).observations(obs[None]))
    # DecQN's decisions are MultiBinary: the entry spells out that front end's mirror (the id names Discrete(4)'s)
    entry = zoo.resolve("decqn", "AdaptiveDeltaBicycle-v0", params={"buffer_size": 1000})
    assert entry["replay_buffer_class"] == rl_zoo_spelling(MirroredReplayBuffer)
    model, _, _ = zoo.make_model("decqn", "AdaptiveDeltaBicycle-v0", entry, seed=0)
    assert model.replay_buffer.mirror == mirror_of(gym.make("AdaptiveDeltaBicycle-v0", action_space="multibinary"))


# ------------------------------------------------------------------ a run's YAML, without rl_zoo3


def test_a_runs_yaml_reads_the_ordered_dict_and_tuple_rl_zoo3_writes():
    written = yaml.dump(OrderedDict([("b", 1), ("a", OrderedDict([("x", (1, "step"))])), ("c", None)]))
    assert "!!python/object/apply:collections.OrderedDict" in written and "!!python/tuple" in written
    assert load_run_yaml(written, "config.yml") == {"b": 1, "a": {"x": (1, "step")}, "c": None}
    assert load_run_yaml("a: 1\n", "config.yml") == {"a": 1}
    # the optimizer class SB3's A2C writes into the policy_kwargs rl_zoo3 saves: its name, not the class
    written = yaml.dump({"policy_kwargs": {"optimizer_class": th.optim.RMSprop}})
    assert load_run_yaml(written, "config.yml") == {"policy_kwargs": {"optimizer_class": "torch.optim.rmsprop.RMSprop"}}


@pytest.mark.parametrize(
    "text, message",
    [
        ("a: 1\nb: !!python/object/apply:os.system [touch {marker}]\n", "line 2: the tag tag:yaml.org,2002:python/"
                                                                       "object/apply:os.system is not read"),
        ("a: !!python/name:os.system 'x'\n", "line 1: a !!python/name must name a class and hold nothing else"),
        ("a: !!python/name:os.system() ''\n", "line 1: a !!python/name must name a class"),
        ("!!python/object/apply:collections.OrderedDict\nargs: [[[a, 1]]]\n", "line 1: an OrderedDict must be"),
        ("!!python/object/apply:collections.OrderedDict\n- [a, 1]\n", "each item of an OrderedDict must be"),
        ("!!python/object/apply:collections.OrderedDict\n- [[a, 1], [a, 2]]\n", "without repeats, got 'a'"),
        ("!!python/object/apply:collections.OrderedDict\n- [[[x], 1]]\n", "key must be a text"),
        ("a: [1, 2\n", "config.yml, line 2"),
    ],
)
def test_a_runs_yaml_refuses_every_other_tag_naming_the_line(text, message, tmp_path):
    marker = tmp_path / "ran"
    with pytest.raises(ValueError, match="^config.yml") as err:
        load_run_yaml(text.format(marker=marker), "config.yml")
    assert message in str(err.value) and not marker.exists()


def write_rl_zoo3_run(logs: Path, config: dict, args: dict, algo: str = "dqn", env_id: str = PENDULUM) -> Path:
    """A run folder laid out as rl_zoo3 lays it out, written as it writes it (yaml.dump of OrderedDicts)."""
    meta = logs / algo / f"{env_id}_1" / env_id
    meta.mkdir(parents=True)
    (meta / "config.yml").write_text(yaml.dump(OrderedDict(sorted(config.items()))))
    (meta / "args.yml").write_text(yaml.dump(OrderedDict(sorted({"algo": algo, "env": env_id, **args}.items()))))
    return meta.parent


def test_run_config_takes_env_kwargs_from_args_then_config_as_rl_zoo3_does(tmp_path):
    run = write_rl_zoo3_run(tmp_path / "a", {"policy": "MlpPolicy", "env_kwargs": {"noise": 1.0}},
                            {"env_kwargs": {"noise": 5.0}})
    assert zoo.run_config(run, PENDULUM)["env_kwargs"] == {"noise": 5.0}
    run = write_rl_zoo3_run(tmp_path / "b", {"policy": "MlpPolicy", "env_kwargs": {"noise": 1.0}}, {"env_kwargs": None})
    assert zoo.run_config(run, PENDULUM)["env_kwargs"] == {"noise": 1.0}
    run = write_rl_zoo3_run(tmp_path / "c", {"policy": "MlpPolicy", "env_wrapper": "gymnasium.wrappers.FlattenObs"},
                            {"env_kwargs": None})
    with pytest.raises(ValueError, match="config.yml: env_wrapper must be .* got 'gymnasium.wrappers.FlattenObs'"):
        zoo.run_config(run, PENDULUM)  # a wrapper not in the table is not rebuilt (nor imported)
    run = write_rl_zoo3_run(tmp_path / "e", {"policy": "MlpPolicy", "frame_stack": 4}, {"env_kwargs": None})
    with pytest.raises(ValueError, match="trained with frame_stack 4; sb3-adelta rebuilds a run's env_wrapper only"):
        zoo.run_config(run, PENDULUM)
    run = write_rl_zoo3_run(tmp_path / "d", {"policy": "MlpPolicy", "normalize": True}, {"env_kwargs": None})
    DQN("MlpPolicy", PENDULUM).save(run / f"{PENDULUM}.zip")
    with pytest.raises(ValueError, match="normalize: True but has no .*vecnormalize.pkl"):
        zoo.load_model("dqn", run, PENDULUM, zoo.run_config(run, PENDULUM))


# ------------------------------------------------------------------ a saved VecNormalize, without rl_zoo3


@pytest.fixture
def vec_normalize():
    """A VecNormalize of the pendulum that has seen 50 steps, and its statistics."""
    stats = VecNormalize(DummyVecEnv([lambda: gym.make(PENDULUM)]), clip_obs=3.0)
    stats.reset()
    for _ in range(50):
        stats.step(np.array([stats.action_space.sample()]))
    return stats


@pytest.mark.parametrize("protocol", [3, 4, 5])
def test_a_saved_vec_normalize_normalizes_as_sb3_does(vec_normalize, protocol, tmp_path):
    path = tmp_path / "vecnormalize.pkl"
    if protocol == pickle.DEFAULT_PROTOCOL:
        vec_normalize.save(str(path))  # SB3's own writer
    else:
        path.write_bytes(pickle.dumps(vec_normalize, protocol=protocol))
    normalizer = load_vec_normalize(path, (3,))
    obs = np.random.default_rng(0).normal(scale=5.0, size=(100, 3)).astype(np.float32)
    assert np.array_equal(normalizer(obs), vec_normalize.normalize_obs(obs))
    vec_normalize.norm_obs = False
    path.write_bytes(pickle.dumps(vec_normalize))
    assert load_vec_normalize(path, (3,)) is None  # it normalizes rewards only


class _Reduce:
    """Pickles as ``call(*args)``: what a hostile pickle can ask the loader to run."""

    def __init__(self, call, *args):
        self.call, self.args = call, args

    def __reduce__(self):
        return self.call, self.args


def test_a_vec_normalize_pickle_that_names_anything_else_runs_nothing(vec_normalize, tmp_path):
    marker = tmp_path / "ran"
    path = tmp_path / "vecnormalize.pkl"
    path.write_bytes(pickle.dumps(_Reduce(os.system, f"touch {marker}")))
    with pytest.raises(ValueError, match="names posix.system, which a VecNormalize file does not hold"):
        load_vec_normalize(path, (3,))
    vec_normalize.obs_rms = _Reduce(RunningMeanStd, 1e-4, (1 << 20, 1 << 20))  # 8 TB if it were built
    path.write_bytes(pickle.dumps(vec_normalize))
    with pytest.raises(ValueError, match="obs_rms must be one RunningMeanStd"):
        load_vec_normalize(path, (3,))
    path.write_bytes(pickle.dumps(_Reduce(np.ndarray, (1 << 40,), "O")))  # numpy's class is no callable here
    with pytest.raises(ValueError, match="is not a VecNormalize file"):
        load_vec_normalize(path, (3,))
    assert not marker.exists()


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda v: setattr(v.obs_rms, "mean", np.zeros(4)), r"obs_rms.mean must be a finite float array of the "
                                                            r"observation's shape \(3,\), got float64 array of shape"),
        (lambda v: setattr(v.obs_rms, "var", np.array([1.0, np.nan, 1.0])), "obs_rms.var must be"),
        (lambda v: setattr(v.obs_rms, "var", np.array([1.0, -1.0, 1.0])), "and >= 0"),
        (lambda v: setattr(v, "clip_obs", float("inf")), "clip_obs must be a finite number > 0, got inf"),
        (lambda v: setattr(v, "epsilon", 0.0), "epsilon must be a finite number > 0"),
        (lambda v: setattr(v, "norm_obs", "yes"), "norm_obs must be True or False"),
        (lambda v: setattr(v.obs_rms, "mean", np.zeros(3, dtype=object)), "numpy.dtype"),
    ],
)
def test_a_vec_normalize_with_bad_statistics_is_refused_naming_the_field(vec_normalize, change, message, tmp_path):
    change(vec_normalize)
    path = tmp_path / "vecnormalize.pkl"
    path.write_bytes(pickle.dumps(vec_normalize))
    with pytest.raises(ValueError, match=message):
        load_vec_normalize(path, (3,))


def test_a_vec_normalize_file_is_bounded_and_whole(vec_normalize, tmp_path):
    path = tmp_path / "vecnormalize.pkl"
    data = pickle.dumps(vec_normalize)
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="is not a VecNormalize file that SB3 wrote"):
        load_vec_normalize(path, (3,))
    path.write_bytes(pickle.dumps(io.BytesIO()))  # a class of the standard library is no exception
    with pytest.raises(ValueError, match="names _io.BytesIO"):
        load_vec_normalize(path, (3,))
    path.write_bytes(b"\x80\x04" + b"N" * (1 << 21))
    with pytest.raises(ValueError, match="more than the 1048576 bytes a VecNormalize file may have"):
        load_vec_normalize(path, (3,))
