"""The real rl-baselines3-zoo trains on our ids with our YAML (in a subprocess: importing rl_zoo3
changes gymnasium globally, so it must never be imported by sb3_adelta or these tests)."""

import subprocess
import sys
from importlib import resources

import numpy as np
import pytest
from stable_baselines3 import DQN, SAC

# rl_zoo3 (in the test extra) is deliberately not imported here: it patches gymnasium's TimeLimit
# for the whole process, which would change what the other tests see.


@pytest.mark.parametrize(
    "algo, env_id, cls, extra",
    [
        ("dqn", "AdaptiveDeltaPendulum-v0", DQN, ["-params", "learning_starts:100"]),
        ("sac", "ContinuousPendulum-v0", SAC, ["-params", "learning_starts:50"]),
    ],
)
def test_rl_zoo3_train_uses_our_envs_and_hyperparams(algo, env_id, cls, extra, tmp_path):
    conf = resources.files("sb3_adelta.hyperparams").joinpath(f"{algo}.yml")
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", algo, "--env", env_id, "--gym-packages", "sb3_adelta",
           "-conf", str(conf), "-n", "300", "-f", str(tmp_path / "logs"), "--eval-freq", "-1", "--seed", "0", *extra]
    result = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    run = tmp_path / "logs" / algo / f"{env_id}_1"
    model = cls.load(run / f"{env_id}.zip")
    obs = model.observation_space.sample()
    action, _ = model.predict(obs, deterministic=True)
    assert model.action_space.contains(np.asarray(action, dtype=model.action_space.dtype))
    assert (run / env_id / "config.yml").exists()
