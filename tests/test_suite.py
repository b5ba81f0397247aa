"""The standard suite: its tasks' entries, one task run end to end at quick scale, its rows and targets."""

import json

import gymnasium as gym
import numpy as np
import pytest

from sb3_adelta.experiments import suite
from sb3_adelta.experiments.reports import read_summary
from sb3_adelta.experiments.sweep import load_records
from sb3_adelta.frontends.wrappers import AdaptiveDeltaWrapper


@pytest.mark.parametrize("task", suite.TASKS, ids=lambda t: t.slug)
def test_every_task_has_an_entry_per_controller_within_the_anchors_budget(task):
    config = suite.suite_config(task, quick=False)
    kinds = [c["kind"] for c in config["cells"]]
    assert kinds == [suite.AD_VALUE, suite.AD_PPO, suite.GRID, *([suite.SAC] if task.sac_here else [])]
    env = gym.make(task.env_id)
    assert env.action_space.shape == (task.n_vars,)  # the task's own Box
    for cell in config["cells"]:
        hp = cell["hyperparams"]
        assert 0 < hp["n_timesteps"] <= task.anchor.steps, cell["controller"]
        if cell["kind"] == suite.SAC:
            continue
        (wrapper,) = hp["env_wrapper"]
        (name, kwargs), = wrapper.items()
        if cell["kind"] == suite.GRID:  # 5 static bins per variable: joint for DQN, one head each for DecQN
            assert name == "gymnasium.wrappers.DiscretizeAction" and kwargs["bins"] == 5
            assert kwargs.get("multidiscrete", False) == (cell["algo"] == "decqn")
            continue
        assert name == "sb3_adelta.AdaptiveDeltaWrapper"
        wrapped = AdaptiveDeltaWrapper(gym.make(task.env_id), **kwargs)
        space = wrapped.action_space
        if cell["algo"] == "dqn":  # joint decisions of 1–2 variables, each one of 2M (M magnitudes)
            m = len(kwargs.get("magnitudes", [1]))
            assert task.n_vars <= 2 and space == gym.spaces.Discrete((2 * m) ** task.n_vars)
        else:  # PPO's Bernoulli bits, DecQN's heads
            assert space == gym.spaces.MultiBinary(task.n_vars)
    # the value learner decides jointly while 2^n stays small, with one head per variable beyond
    assert config["cells"][0]["algo"] == ("dqn" if task.n_vars <= 2 else "decqn")
    json.dumps(config)  # the sweep's manifest holds it


def test_one_task_runs_every_controller_resumes_and_reports(tmp_path):
    task = suite.TASKS_BY_SLUG["pendulum"]
    report = suite.run_suite("suite-pendulum", quick=True, out=tmp_path, progress=False, workers=1, backend="serial",
                             sac=False)
    folder = tmp_path / "suite-quick" / "pendulum"
    assert report == folder / "report.md"
    records = load_records(folder)
    assert sorted(r["controller"] for r in records) == ["DiscretizeAction(5) + DQN", "adaptive delta + DQN",
                                                        "adaptive delta + PPO"]
    for r in records:
        steps = [p[0] for p in r["curve"]]
        assert steps == sorted(steps) and steps[-1] >= 300 and len(steps) >= 2  # every 150 steps, and at the end
        seconds = [p[2] for p in r["curve"]]
        assert seconds == sorted(seconds) and r["cpu_seconds"] > 0
        assert 0 <= r["normalized_tv"] <= 2 and 0 <= r["normalized_effort"] <= 1 and r["caps_sm"] >= 0
        assert r["curve"][-1][1] == pytest.approx(r["episode_return"])  # the test's starts: the last point is the test
        if r["steps_to_anchor"] is not None:  # the first evaluation at the anchor's return
            first = next(p for p in r["curve"] if p[1] >= task.anchor.ret)
            assert (r["steps_to_anchor"], r["seconds_to_anchor"]) == (first[0], first[2])
    summary = read_summary(folder)
    assert [row["controller"] for row in summary["rows"]][:3] == ["adaptive delta + DQN", "adaptive delta + PPO",
                                                                  "DiscretizeAction(5) + DQN"]
    sac = summary["rows"][3]
    assert sac["controller"] == "SAC" and sac["seeds"] == 0  # left out: its row says so
    text = report.read_text()
    assert "| adaptive delta + DQN | 1 |" in text and "| SAC | 0 |" in text and (folder / "curves.png").exists()
    # SAC's unit is added to the same folder later; the others are not run again
    suite.run_suite("suite-pendulum", quick=True, out=tmp_path, progress=False, workers=1, backend="serial")
    again = load_records(folder)
    assert len(again) == 4 and [r for r in again if r["controller"] != "SAC"] == records


def _hand_config() -> dict:
    kinds = [(suite.AD_VALUE, "adaptive delta + DQN"), (suite.GRID, "DiscretizeAction(5) + DQN"), (suite.SAC, "SAC")]
    return {"cells": [{"controller": label, "kind": kind, "hyperparams": {"n_timesteps": 1000}}
                      for kind, label in kinds]}


def _record(size: int, repeat: int, ret: float, tv: float, reached: float | None) -> dict:
    curve = [[500, ret - 50, 1.0], [1000, ret, 2.0]]
    return {"size": size, "repeat": repeat, "curve": curve, "episode_return": ret, "normalized_tv": tv, "caps_sm": 0.01,
            "normalized_effort": 0.3, "steps_to_anchor": None if reached is None else 1000,
            "seconds_to_anchor": reached, "train_seconds": 2.0, "cpu_seconds": 2.5}


def test_rows_average_over_seeds_and_the_targets_compare_with_sac_and_the_grid():
    task = suite.TASKS_BY_SLUG["pendulum"]  # target: −157 − 88.7
    records = [_record(1, 0, -150.0, 0.02, 10.0), _record(1, 1, -170.0, 0.04, None),
               _record(2, 0, -180.0, 0.50, 20.0), _record(2, 1, -160.0, 0.70, 30.0),
               _record(3, 0, -140.0, 0.10, 60.0), _record(3, 1, -150.0, 0.14, 40.0)]
    rows = suite.suite_rows(_hand_config(), records, target=-200.0)
    ad, grid, sac = rows
    # the target read from each curve ([500, ret − 50], [1000, ret]): −200 at 500 steps, −170's at 1000
    assert ad["reached_target"] == 2 and ad["steps_to_target"] == 750.0 and ad["seconds_to_target"] == 1.5
    assert ad["seeds"] == 2 and ad["reached"] == 1 and ad["episode_return"] == pytest.approx(-160.0)
    assert ad["seconds_to_anchor"] == 10.0 and ad["seconds_to_anchor_ci"] is None  # of the one seed that reached it
    assert ad["episode_return_ci"] == pytest.approx(12.706 * 10.0, rel=1e-3)  # t(0.975, 1) × s/√2
    step, mean, ci, seconds = ad["curve"][1]
    assert (step, mean, seconds) == (1000, -160.0, 2.0) and ci > 0
    goal = suite.targets(task, rows)
    g = goal[suite.AD_VALUE]
    assert g["return_met"] and g["tv_vs_sac"] == pytest.approx(0.03 / 0.12)
    assert g["tv_vs_grid"] == pytest.approx(0.03 / 0.6) and g["time_vs_sac"] == pytest.approx(10.0 / 50.0)
    assert g["time_to_target_vs_sac"] == pytest.approx(1.5 / 1.0)  # SAC's curves pass −200 at 500 steps, 1 s
    assert suite.AD_PPO not in goal  # no such cell
    worse = suite.suite_rows(_hand_config(), [{**r, "episode_return": -300.0} if r["size"] == 1 else r
                                              for r in records])
    assert not suite.targets(task, worse)[suite.AD_VALUE]["return_met"]


def test_a_mean_curve_keeps_the_steps_every_seed_evaluated_at():
    a = [[100, 1.0, 0.5], [200, 3.0, 1.0], [300, 5.0, 1.5]]
    b = [[100, 3.0, 1.5], [200, 5.0, 2.0]]
    curve = suite._mean_curve([a, b])
    assert [p[0] for p in curve] == [100, 200]
    np.testing.assert_allclose([p[1] for p in curve], [2.0, 4.0])
    np.testing.assert_allclose([p[3] for p in curve], [1.0, 1.5])
    assert suite._mean_curve([]) == []


def test_unknown_suite_tasks_are_named():
    with pytest.raises(ValueError, match="suite-pendulum"):
        suite.run_suite("suite-walker", quick=True)


def test_the_suite_reads_its_shipped_files_whatever_the_working_directory(tmp_path, monkeypatch):
    (tmp_path / "hyperparams").mkdir()  # an rl-zoo checkout's folder, with a file of the grid's name
    (tmp_path / "hyperparams" / "dqn_discretize.yml").write_text("Pendulum-v1:\n  n_timesteps: 7\n")
    monkeypatch.chdir(tmp_path)
    grid = suite.suite_config(suite.TASKS_BY_SLUG["pendulum"], quick=False)["cells"][2]
    assert grid["kind"] == suite.GRID and grid["hyperparams"]["n_timesteps"] == 20000


def test_the_whole_suite_runs_every_task_and_counts_the_tasks_whose_target_is_met(tmp_path, monkeypatch):
    ran = []

    def one_task(task, quick, out, progress, workers, backend, sac):
        ran.append((task.slug, sac))
        folder = tmp_path / "suite" / task.slug
        folder.mkdir(parents=True)
        met = task.slug in ("pendulum", "hopper")
        rows = [{"controller": "adaptive delta + DQN", "kind": suite.AD_VALUE, "seeds": 1, "n_timesteps": 10,
                 "reached": 0, "reached_target": 0, "curve": [],
                 **{m: None for m in suite.METRICS}, **{f"{m}_ci": None for m in suite.METRICS}}]
        goal = {"floor": task.anchor.floor, suite.AD_VALUE: {"return_met": met, "tv_vs_sac": None, "tv_vs_grid": None,
                                                            "time_vs_sac": None, "time_to_target_vs_sac": None}}
        return folder, rows, goal

    monkeypatch.setattr(suite, "run_suite_task", one_task)
    report = suite.run_suite("suite", out=tmp_path, sac=False)
    assert ran == [(t.slug, False) for t in suite.TASKS]
    text = report.read_text()
    assert report == tmp_path / "suite" / "report.md"
    assert "on 2 of 8 tasks (target: 6)" in text and text.count("## ") == len(suite.TASKS)
