"""The same eval/ tags reach TensorBoard from LSPI, DQN and SAC runs."""

import gymnasium as gym
import pytest
from stable_baselines3 import DQN, SAC
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from sb3_adelta import LSPI
from sb3_adelta.evaluation.callbacks import EpisodeMetricsCallback

COMMON = {"eval/success", "eval/balancing_steps", "eval/mean_abs_action", "eval/action_tv_per_second",
          "eval/switch_rate", "eval/caps_smoothness", "eval/mean_action", "eval/mean_angle"}


def _tags(log_dir):
    (run,) = [p for p in log_dir.iterdir() if p.is_dir()]
    acc = EventAccumulator(str(run), size_guidance={"histograms": 0, "scalars": 0})
    acc.Reload()
    return set(acc.Tags()["scalars"]), set(acc.Tags()["histograms"]), acc


@pytest.mark.parametrize(
    "make_model, env_id, steps",
    [
        (lambda env, log: LSPI(env=env, tensorboard_log=log, seed=0), "AdaptiveDeltaPendulum-v0", 3000),
        (lambda env, log: DQN("MlpPolicy", env, learning_starts=50, tensorboard_log=log, seed=0),
         "AdaptiveDeltaPendulum-v0", 300),
        (lambda env, log: DQN("MlpPolicy", env, learning_starts=50, tensorboard_log=log, seed=0),
         "DiscretePendulum-v0", 300),
        (lambda env, log: SAC("MlpPolicy", env, learning_starts=50, tensorboard_log=log, seed=0),
         "ContinuousPendulum-v0", 150),
    ],
)
def test_every_algorithm_logs_the_same_eval_tags(make_model, env_id, steps, tmp_path):
    model = make_model(env_id, str(tmp_path))
    callback = EpisodeMetricsCallback(gym.make_vec(env_id, num_envs=3), eval_freq=100, horizon=50)
    model.learn(steps, callback=callback)
    scalars, histograms, acc = _tags(tmp_path)
    assert COMMON <= scalars
    assert "eval/action_values" in histograms
    assert ("eval/delta" in histograms) == env_id.startswith("AdaptiveDelta")
    assert acc.Scalars("eval/balancing_steps")[-1].value == pytest.approx(callback.last_results.balancing_steps.mean())
    assert acc.Scalars("eval/mean_angle")[-1].value == pytest.approx(callback.last_results.mean_angle.mean(), abs=1e-7)


def test_bad_arguments():
    with pytest.raises(TypeError, match="VectorEnv"):
        EpisodeMetricsCallback(gym.make("AdaptiveDeltaPendulum-v0"))
    with pytest.raises(ValueError, match="eval_freq"):
        EpisodeMetricsCallback(gym.make_vec("AdaptiveDeltaPendulum-v0", num_envs=1), eval_freq=0)


@pytest.mark.parametrize("algo, env_id, extra", [
    ("lspi", "DiscretePendulum-v0", ["-params", "n_episodes:300"]),
    ("dqn", "DiscretePendulum-v0", ["-n", "600", "-params", "learning_starts:100", "--eval-freq", "300"]),
])
def test_train_evaluates_by_default_and_logs_distinct_points(algo, env_id, extra, tmp_path, capsys):
    from sb3_adelta.cli import main

    assert main(["train", "--algo", algo, "--env", env_id, "-f", str(tmp_path / "logs"), "-tb", str(tmp_path / "tb"),
                 "--env-kwargs", "max_episode_steps:200", "--no-progress", *extra]) == 0
    out = capsys.readouterr().out
    assert "evaluated at the end (10 episodes, logged as eval/*): success rate" in out
    _, _, acc = _tags(tmp_path / "tb")
    steps = [e.step for e in acc.Scalars("eval/success")]
    assert len(steps) == len(set(steps)) >= 1
    if algo == "lspi":  # every eval/ and train/ point on the fitting iteration
        iterations = [e.step for e in acc.Scalars("train/weight_change")]
        assert steps == [iterations[-1]] and iterations == list(range(1, len(iterations) + 1))
    else:  # every 300 env steps, then at the end
        assert steps == [300, 600]
