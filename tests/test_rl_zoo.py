"""The real rl-baselines3-zoo trains every shipped entry as sb3-adelta does.

rl_zoo3 runs in a worker process (tests/rl_zoo_worker.py), imported once there: importing it patches
gymnasium's TimeLimit for the whole process, so it is never imported by sb3_adelta or by these tests.
"""

from __future__ import annotations

import json
import select
import subprocess
import sys
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from sb3_adelta import mirror_of, zoo
from sb3_adelta.learners.buffers import MirroredReplayBuffer
from sb3_adelta.rl_zoo import named_class, rl_zoo_spelling

WORKER = Path(__file__).with_name("rl_zoo_worker.py")
SHIPPED = resources.files("sb3_adelta.hyperparams")
PENDULUM = "AdaptiveDeltaPendulum-v0"
STEPS = "200"  # a few hundred steps: every piece is built, filled and trained on, in seconds


def shipped_entries() -> list[tuple[str, str, str]]:
    """(algo, file, env id) of every entry of every shipped file of an algorithm rl_zoo3 has."""
    files = {"dqn": "dqn", "dqn_linear": "dqn", "sac": "sac"}
    return [(algo, name, env_id) for name, algo in files.items()
            for env_id in zoo.load_table(algo, SHIPPED.joinpath(f"{name}.yml"))]


@pytest.fixture(scope="module")
def rl_zoo3(tmp_path_factory):
    """``rl_zoo3(argv)``: run rl_zoo3's train in the worker; fails the test with its output unless it succeeds."""
    folder = tmp_path_factory.mktemp("rl_zoo3")
    worker = subprocess.Popen([sys.executable, str(WORKER)], cwd=folder, stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True)
    jobs = iter(range(1 << 30))

    def run(argv: list[str]) -> None:
        log = folder / f"job{next(jobs)}.log"
        worker.stdin.write(json.dumps({"argv": argv, "log": str(log)}) + "\n")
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
def test_rl_zoo3_trains_every_shipped_entry_as_sb3_adelta_does(algo, name, env_id, rl_zoo3, tmp_path):
    conf = str(SHIPPED.joinpath(f"{name}.yml"))
    logs = tmp_path / "logs"
    # rl_zoo3's own train, as README says, with training from the 50th step on
    rl_zoo3(zoo_argv(algo, env_id, logs, "--gym-packages", "sb3_adelta", "-params", "learning_starts:50", conf=conf))
    theirs = zoo.algo_class(algo).load(logs / algo / f"{env_id}_1" / f"{env_id}.zip")
    entry = zoo.resolve(algo, env_id, conf, params={"learning_starts": 50}, n_timesteps=int(STEPS))
    ours, _, _ = zoo.make_model(algo, env_id, entry, seed=0)
    assert theirs.num_timesteps == int(STEPS) and theirs._n_updates > 0  # it trained on its buffer
    assert type(theirs.policy) is type(ours.policy)
    assert theirs.replay_buffer_class is ours.replay_buffer_class
    assert theirs.replay_buffer_kwargs == ours.replay_buffer_kwargs
    if "replay_buffer_class" in entry:  # a shipped mirrored entry states the mirror, as rl_zoo3 needs
        assert theirs.replay_buffer_class is MirroredReplayBuffer and ours.replay_buffer_kwargs["mirror"] == env_id
    assert theirs.lr_schedule(1.0) == ours.lr_schedule(1.0)  # rl_zoo3 makes the rate a schedule
    for key in set(entry) - {"n_timesteps", "env_kwargs", "policy", "replay_buffer_class", "replay_buffer_kwargs",
                             "learning_rate"}:
        assert repr(getattr(theirs, key)) == repr(getattr(ours, key)), key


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
