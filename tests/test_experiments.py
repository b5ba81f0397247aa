"""Sweeps of real learners and the named reproductions, end to end."""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time

import gymnasium as gym
import numpy as np
import pytest

from sb3_adelta.cli import main
from sb3_adelta.evaluation.rollout import evaluate_linear_policies
from sb3_adelta.experiments.reproduce import COMPARISONS, REPRODUCTIONS, STUDIES, run_reproduction
from sb3_adelta.experiments.sweep import Unit, load_records, make_units
from sb3_adelta.experiments.units import sweep_config, sweep_work, train_unit

SMALL = ["--episodes", "60,120", "--repeats", "3", "--eval-episodes", "4", "--horizon", "400", "--backend", "serial",
         "--no-progress"]


def test_sweep_work_is_per_unit_and_independent_of_chunking():
    config = sweep_config("lspi", "AdaptiveDeltaPendulum-v0", 4, 300)
    units = make_units([40, 80], 2, base_seed=3)
    together = sweep_work(config, units)
    apart = [r for u in units for r in sweep_work(config, [u])]
    assert together == apart
    # a record is that unit's policy evaluated on its own seed
    basis, w, b = train_unit(config, units[1].size, units[1].seed)
    alone = evaluate_linear_policies("AdaptiveDeltaPendulum-v0", w[None], basis, 4, seed=units[1].seed, horizon=300,
                                     bias=b[None], env_kwargs=config["eval_env_kwargs"])
    assert together[1]["balancing_steps"] == alone.balancing_steps[0].tolist()
    assert together[1]["size"] == 40 and together[1]["repeat"] == 1 and together[1]["seed"] == units[1].seed


def test_tree_fqi_units_are_evaluated_by_their_trees():
    config = sweep_config("fqi", "AdaptiveDeltaPendulum-v0", 3, 300,
                          hyperparams={"regressor": "extra_trees", "n_estimators": 4, "n_iterations": 5})
    units = make_units([30, 60], 1, base_seed=2)
    records = sweep_work(config, units)
    assert records == [r for u in units for r in sweep_work(config, [u])]
    from sb3_adelta.evaluation.rollout import evaluate_q_policies

    policy = train_unit(config, units[1].size, units[1].seed)
    alone = evaluate_q_policies("AdaptiveDeltaPendulum-v0", [policy.q_values], 3, seed=units[1].seed, horizon=300,
                                env_kwargs=config["eval_env_kwargs"])
    assert records[1]["balancing_steps"] == alone.balancing_steps[0].tolist()
    assert records[1]["mean_abs_action"] == alone.mean_abs_action[0].tolist()


def test_q_learning_er_units_learn_from_the_samples_lspi_collects(monkeypatch):
    # on the bicycle that is 15-step episodes from random starts, not falls from the standard start
    import sb3_adelta.learners.qlearning as qlearning
    from sb3_adelta import LSPI

    config = sweep_config("dqn", "AdaptiveDeltaBicycle-v0", 2, 50, hyperparams={"n_updates": 20})
    seen = []
    real = qlearning.linear_q_learning
    monkeypatch.setattr(qlearning, "linear_q_learning", lambda samples, *a, **k: seen.extend(samples) or real(
        samples, *a, **k))
    unit = make_units([40], 1, base_seed=1)[0]
    sweep_work(config, [unit])
    lspi = LSPI(env="AdaptiveDeltaBicycle-v0", seed=unit.seed, symmetry="mirror", collection_envs=1024)
    expected = lspi.collect(n_episodes=40).augmented(lspi.mirror)
    assert len(seen) == 1 and len(seen[0]) == len(expected) == 2 * 40 * 15
    np.testing.assert_array_equal(seen[0].obs, expected.obs)
    np.testing.assert_array_equal(seen[0].actions, expected.actions)


def test_more_training_episodes_give_better_policies():
    config = sweep_config("lspi", "AdaptiveDeltaPendulum-v0", 5, 1500)
    small = sweep_work(config, make_units([30], 4))
    large = sweep_work(config, make_units([600], 4))
    assert np.mean([r["success"] for r in large]) > np.mean([r["success"] for r in small])
    assert np.mean([r["success"] for r in large]) >= 0.75


def test_q_learning_er_units_train_a_linear_dqn():
    config = sweep_config("dqn", "AdaptiveDeltaPendulum-v0", 3, 200, hyperparams={"n_updates": 200})
    records = sweep_work(config, make_units([20], 1))
    assert len(records[0]["balancing_steps"]) == 3 and np.all(np.array(records[0]["mean_abs_action"]) >= 0)


@pytest.mark.parametrize(
    "args, message",
    [
        (("ppo", "AdaptiveDeltaPendulum-v0", 5), "unknown sweep algorithm 'ppo'; valid: lspi, fqi, dqn"),
        (("lspi", "ContinuousPendulum-v0", 5), "env must be one of"),
        (("lspi", "AdaptiveDeltaPendulum-v0", 0), "eval_episodes"),
    ],
)
def test_sweep_config_refuses_bad_input(args, message):
    with pytest.raises(ValueError, match=message):
        sweep_config(*args)
    with pytest.raises(ValueError, match="unknown dqn sweep hyperparameters"):
        sweep_config("dqn", "AdaptiveDeltaPendulum-v0", 5, hyperparams={"lr": 1})
    with pytest.raises(ValueError, match="unknown lspi hyperparameters"):
        sweep_config("lspi", "AdaptiveDeltaPendulum-v0", 5, hyperparams={"lr": 1})


def test_cli_sweep_resumes_and_extends(tmp_path, capsys):
    out = tmp_path / "sweep"
    argv = ["sweep", "--algo", "lspi", "--env", "DiscretePendulum-v0", "--out", str(out), *SMALL]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "success" in printed and "±" in printed
    from sb3_adelta.evaluation.stats import wilson_interval

    for size, row in json.loads((out / "summary.json").read_text())["aggregate"].items():
        low, high = wilson_interval(row["success"], row["units"])  # a fraction: never beyond [0, 1]
        assert (row["success_low"], row["success_high"]) == (low, high)
        assert f"{row['success']:.4g} [{low:.3g}, {high:.3g}]" in printed, (size, printed)
    first = (out / "results.jsonl").read_text()
    assert len(first.splitlines()) == 6
    assert main(argv) == 0  # nothing left to do: the file is unchanged
    assert (out / "results.jsonl").read_text() == first
    argv[argv.index("--repeats") + 1] = "4"
    assert main(argv) == 0
    records = load_records(out)
    assert sorted((r["size"], r["repeat"]) for r in records) == [(s, r) for s in (60, 120) for r in range(4)]
    summary = json.loads((out / "summary.json").read_text())["aggregate"]  # the layout reproduce writes too
    assert set(summary) == {"60", "120"} and 0 <= summary["120"]["success"] <= 1
    assert (out / "success.png").read_bytes()[:4] == b"\x89PNG"


def test_no_output_of_a_sweep_or_a_run_is_written_through_a_symlink(tmp_path, capsys, monkeypatch):
    """A symlink planted at any output name: what is read or appended is refused, what is written whole
    replaces the link; the link's target is never touched."""
    import shutil

    from sb3_adelta import zoo

    target = tmp_path / "precious.txt"
    target.write_bytes(b"keep me\n")

    def plant(path):
        if path.exists() or path.is_symlink():
            path.unlink()
        path.symlink_to(target)

    base = tmp_path / "sweep"
    argv = ["sweep", "--algo", "lspi", "--env", "DiscretePendulum-v0", *SMALL]
    assert main([*argv, "--out", str(base)]) == 0
    for name, refused in (("sweep.json", True), ("results.jsonl", True), (".sweep.lock", True),
                          ("summary.json", False), ("success.png", False), ("balancing_steps.png", False)):
        out = tmp_path / f"sweep-{name}"
        shutil.copytree(base, out)
        plant(out / name)
        capsys.readouterr()
        code = main([*argv, "--repeats", "4", "--out", str(out)])  # a grown grid: records would be appended
        err = capsys.readouterr().err
        assert target.read_bytes() == b"keep me\n", name
        if refused:
            assert code == 2 and f"{out / name} is a symbolic link" in err, (name, err)
            assert (out / name).is_symlink()
        else:
            assert code == 0, (name, err)
            assert not (out / name).is_symlink() and (out / name).stat().st_size > 0, name

    logs, env_id = tmp_path / "logs", "DiscretePendulum-v0"
    names = [f"{env_id}.zip", "evaluations.json", f"{env_id}/config.yml", f"{env_id}/args.yml", f"{env_id}/command"]
    new_run = zoo._next_run

    def next_run_with_links(folder, env):  # as if someone planted links in the new run folder at once
        run = new_run(folder, env)
        (run / env_id).mkdir()
        for name in names:
            plant(run / name)
        return run

    train = ["train", "--algo", "lspi", "--env", env_id, "-f", str(logs), "-params", "n_episodes:20"]
    with monkeypatch.context() as m:
        m.setattr(zoo, "_next_run", next_run_with_links)
        assert main(train) == 0, capsys.readouterr().err
    run = logs / "lspi" / f"{env_id}_1"
    for name in names:
        assert not (run / name).is_symlink() and (run / name).stat().st_size > 0, name
    assert target.read_bytes() == b"keep me\n"
    plant(run / "metrics.json")
    assert main(["evaluate", "--algo", "lspi", "--env", env_id, "-f", str(logs), "--n-episodes", "2",
                 "--horizon", "50"]) == 0
    assert not (run / "metrics.json").is_symlink() and json.loads((run / "metrics.json").read_text())["episodes"] == 2
    assert target.read_bytes() == b"keep me\n"

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()

    def next_run_with_a_linked_folder(folder, env):
        run = new_run(folder, env)
        (run / env_id).symlink_to(elsewhere, target_is_directory=True)
        return run

    capsys.readouterr()
    with monkeypatch.context() as m:
        m.setattr(zoo, "_next_run", next_run_with_a_linked_folder)
        assert main(train) == 2
    assert f"{logs / 'lspi' / (env_id + '_2') / env_id} is a symbolic link" in capsys.readouterr().err
    assert list(elsewhere.iterdir()) == []


def test_a_folder_the_code_names_is_never_written_through_a_symlink(tmp_path, capsys):
    """logs/<algo>/, a run's plots/, a sweep's folder: a link there would take the files elsewhere."""
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env_id = "DiscretePendulum-v0"
    logs = tmp_path / "logs"
    logs.mkdir()
    (logs / "lspi").symlink_to(elsewhere, target_is_directory=True)
    train = ["train", "--algo", "lspi", "--env", env_id, "-f", str(logs), "-params", "n_episodes:10", "--no-eval"]
    capsys.readouterr()
    assert main(train) == 2 and f"{logs / 'lspi'} is a symbolic link" in capsys.readouterr().err
    (logs / "lspi").unlink()
    assert main(train) == 0
    (logs / "lspi" / f"{env_id}_1" / "plots").symlink_to(elsewhere, target_is_directory=True)
    capsys.readouterr()
    assert main(["plot", "--algo", "lspi", "--env", env_id, "-f", str(logs), "--horizon", "20"]) == 2
    assert "plots is a symbolic link" in capsys.readouterr().err
    (tmp_path / "sweep").symlink_to(elsewhere, target_is_directory=True)
    assert main(["sweep", "--algo", "lspi", "--env", env_id, *SMALL, "--out", str(tmp_path / "sweep")]) == 2
    assert "sweep is a symbolic link" in capsys.readouterr().err
    assert list(elsewhere.iterdir()) == []


def test_killed_cli_sweep_resumes_losing_and_duplicating_nothing(tmp_path):
    args = ["sweep", "--algo", "lspi", "--env", "AdaptiveDeltaPendulum-v0", "--episodes", "40,80,...,240",
            "--repeats", "2", "--eval-episodes", "3", "--horizon", "1500", "--backend", "serial", "--no-progress"]
    killed = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "sb3_adelta.cli", *args, "--out", str(killed)],
                            start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    results = killed / "results.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if results.exists() and len(results.read_text().splitlines()) >= 2:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the sweep finished before it could be killed: " + proc.stderr.read().decode()[-500:]
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done_before = len(results.read_text().splitlines())
    assert 2 <= done_before < 12
    assert main([*args, "--out", str(killed)]) == 0
    assert main([*args, "--out", str(tmp_path / "whole")]) == 0
    resumed, whole = load_records(killed), load_records(tmp_path / "whole")
    assert len(resumed) == 12 and len({(r["size"], r["repeat"]) for r in resumed}) == 12
    assert resumed == whole


def test_reproduce_list_and_bad_names(capsys):
    assert main(["reproduce", "--list"]) == 0
    listed = capsys.readouterr().out
    assert all(name in listed for name in [*REPRODUCTIONS, *STUDIES, *COMPARISONS])
    assert main(["reproduce", "pendulum-nope"]) == 2
    assert "unknown reproduction(s) pendulum-nope; valid: all" in capsys.readouterr().err


# One of each kind in the default run (learner, force range, transfer, noise, bicycle; the K study and the
# tests below run more of them); the others differ from these only in their numbers and run with -m slow.
_QUICK_DEFAULT = ("pendulum-lspi-100", "pendulum-fqi-50", "pendulum-qer-100", "pendulum-3action-50",
                  "pendulum-transfer-25600-random", "pendulum-noise-50", "bicycle-lspi")


@pytest.mark.parametrize("name", [n if n in _QUICK_DEFAULT else pytest.param(n, marks=pytest.mark.slow)
                                  for n in sorted(REPRODUCTIONS)])
def test_every_reproduction_runs_at_quick_scale(name, tmp_path, monkeypatch):
    rep = REPRODUCTIONS[name]
    if rep.bicycle:  # its quick policies ride all 72000 steps (minutes); the report is the same code at 3000
        rep = dataclasses.replace(rep, quick=dataclasses.replace(rep.quick, sizes=(3000,), horizon=3000))
        monkeypatch.setitem(REPRODUCTIONS, name, rep)
    report = run_reproduction(name, quick=True, out=tmp_path, backend="serial", progress=False)
    text = report.read_text()
    for metric, (value, _) in rep.thesis.items():
        assert f"| {metric} |" in text and str(value) in text  # ours beside the thesis's
    for line in text.splitlines():
        if line.startswith("!["):
            image = report.parent / line.split("(")[1].rstrip(")")
            assert image.read_bytes()[:4] == b"\x89PNG", image
    summary = json.loads((report.parent / "summary.json").read_text())
    scale = rep.quick
    assert sorted(int(s) for s in summary["aggregate"]) == sorted(scale.sizes)
    for row in summary["aggregate"].values():
        assert row["units"] == scale.repeats and 0 <= row["success"] <= 1
        assert 0 < row["balancing_steps"] <= (scale.horizon or 72000)
    records = load_records(report.parent)
    assert len(records) == len(scale.sizes) * scale.repeats
    assert all(len(r["success"]) == scale.eval_episodes for r in records)


def test_without_symmetry_a_reproduction_keeps_its_own_folder_and_says_so(tmp_path, capsys):
    argv = ["reproduce", "pendulum-noise-20", "--quick", "--out", str(tmp_path), "--backend", "serial", "--no-progress"]
    assert main(argv) == 0 and main([*argv, "--no-symmetry"]) == 0
    on = (tmp_path / "pendulum-noise-20-quick" / "report.md").read_text()
    off = (tmp_path / "pendulum-noise-20-nosym-quick" / "report.md").read_text()
    assert "its mirror image): on" in on and "its mirror image): off" in off and "--no-symmetry --quick" in off
    stored = [json.loads((tmp_path / f / "sweep.json").read_text())["config"]
              for f in ("pendulum-noise-20-quick", "pendulum-noise-20-nosym-quick")]
    assert [c["hyperparams"]["symmetry"] for c in stored] == ["mirror", None]
    # without the mirror, the thesis's protocol: the YAML's ridge and Δ0 (tuned for the mirror) left out,
    # so the learner's ridge (0) and the id's Δ0 (32 levels) hold
    assert stored[0]["hyperparams"]["ridge"] > 0 and "ridge" not in stored[1]["hyperparams"]
    assert [_controller(c["env_kwargs"]).initial_delta for c in stored] == [16.0, 32.0]
    assert stored[1]["env_kwargs"]["max_force"] == 100 and stored[1]["eval_env_kwargs"]["noise"] == 20
    for text in (on, off):  # the distribution over policies, beside the thesis's single number
        assert "| mean \\|F\\| (N), policies that succeeded in every episode |" in text
        assert "| lean: mean angle (mrad), policies that succeeded in every episode |" in text


def test_the_k_study_compares_its_members(tmp_path):
    report = run_reproduction("pendulum-k-study", quick=True, out=tmp_path, backend="serial", progress=False)
    text = report.read_text()
    assert all(f"K = {k}: success" in text for k in ("1.5", "2", "3"))
    for member in ("pendulum-lspi-50-k1.5-quick", "pendulum-lspi-50-quick", "pendulum-lspi-50-k3-quick"):
        assert (tmp_path / member / "results.jsonl").exists()
    assert (report.parent / "mean_abs_action.png").read_bytes()[:4] == b"\x89PNG"
    ks = [_controller(json.loads((tmp_path / m / "sweep.json").read_text())["config"]["eval_env_kwargs"]).K
          for m in ("pendulum-lspi-50-k1.5-quick", "pendulum-lspi-50-quick", "pendulum-lspi-50-k3-quick")]
    assert ks == [1.5, 2.0, 3.0]


def test_every_variant_is_a_reproduction_against_fig_4_4_at_the_same_sizes():
    from sb3_adelta.experiments.reproduce import BICYCLE_VARIANTS, PENDULUM_VARIANTS

    for domain, variants in (("pendulum", PENDULUM_VARIANTS), ("bicycle", BICYCLE_VARIANTS)):
        study = STUDIES[f"{domain}-variants"]
        assert study.variants and study.members[0] == ("Fig. 4.4", f"{domain}-variant-fig4.4")
        reps = [REPRODUCTIONS[m.name] for m in study.members]
        assert len({r.full for r in reps}) == 1 and reps[0].env_kwargs == {}  # equal training episodes
        for v, rep in zip(variants, reps, strict=True):
            config = rep.config(rep.full)  # checked: each builds its env and its learner
            assert {k: config["env_kwargs"][k] for k in v.env_kwargs} == v.env_kwargs
            assert config["eval_env_kwargs"] == config["env_kwargs"] and config["hyperparams"]["symmetry"] == "mirror"
    assert STUDIES["variants"].members == STUDIES["pendulum-variants"].members + STUDIES["bicycle-variants"].members
    constant = REPRODUCTIONS["pendulum-variant-constant-1-4-16"]  # the thesis's protocol keeps a variant's own Δ
    assert _controller(constant.config(constant.full, symmetry=False)["env_kwargs"]).initial_delta == 1.0
    cvsd = REPRODUCTIONS["pendulum-variant-cvsd-3"]
    assert _controller(cvsd.config(constant.full, symmetry=False)["env_kwargs"]).initial_delta == 32.0
    fig44, lspi50 = REPRODUCTIONS["pendulum-variant-fig4.4"], REPRODUCTIONS["pendulum-lspi-50"]
    assert fig44.config(fig44.full) == lspi50.config(fig44.full)  # the ±50 N reproduction's setting


def test_a_variants_study_reports_each_env_against_its_first_member(tmp_path, monkeypatch):
    from sb3_adelta.experiments.reproduce import Member, Scale, Study, run_study

    members = (Member("Fig. 4.4", "pendulum-variant-fig4.4"), Member("CVSD", "pendulum-variant-cvsd-3"),
               Member("Fig. 4.4", "bicycle-variant-fig4.4"), Member("one at a time", "bicycle-variant-one-at-a-time"))
    tiny = Scale(sizes=(50, 100), repeats=2, eval_episodes=2, horizon=200)
    for m in members:
        monkeypatch.setitem(REPRODUCTIONS, m.name, dataclasses.replace(REPRODUCTIONS[m.name], quick=tiny))
    report = run_study(Study("variants", "t", members, variants=True), quick=True, out=tmp_path, backend="serial",
                       progress=False)
    text = report.read_text()
    assert "## AdaptiveDeltaPendulum-v0" in text and "## AdaptiveDeltaBicycle-v0" in text
    assert text.count("| CVSD | ") == 3 and text.count("| one at a time | ") == 3  # success, values, differences
    assert "total variation of τ (N·m/s)" in text and "total variation of F (N/s)" in text
    summary = json.loads((report.parent / "summary.json").read_text())["variants"]
    assert {e: s["size"] for e, s in summary.items()} == {"AdaptiveDeltaPendulum-v0": 100,
                                                          "AdaptiveDeltaBicycle-v0": 100}
    bicycle = summary["AdaptiveDeltaBicycle-v0"]["metrics"]
    assert list(bicycle) == ["Fig. 4.4", "one at a time"] and bicycle["Fig. 4.4"]["policies"] == 2
    for name in ("pendulum_success", "pendulum_mean_abs_action", "bicycle_success"):
        assert (report.parent / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    assert not (report.parent / "bicycle_mean_abs_action.png").exists()  # |τ| and |d| do not share an axis
    stored = json.loads((tmp_path / "bicycle-variant-one-at-a-time-quick" / "sweep.json").read_text())["config"]
    assert stored["env_kwargs"]["decisions"] == stored["eval_env_kwargs"]["decisions"] == "one-at-a-time"


def test_transfer_runs_the_100_newton_policy_at_25600_newtons(tmp_path):
    rep = REPRODUCTIONS["pendulum-transfer-25600"]
    config = rep.config(rep.quick)
    assert config["env_kwargs"]["max_force"] == 100.0 and config["eval_env_kwargs"]["max_force"] == 25600.0
    assert config["eval_env_kwargs"]["resolution"] == 65536
    assert config["eval_options"] == {"state": [0.0, 0.0]}  # Lagoudakis & Parr's evaluation start
    assert rep.config(rep.quick, reference=True)["eval_env_kwargs"]["max_force"] == 100.0  # the yardstick
    records = sweep_work(config, [Unit(600, 0, 5)])
    # a controller that balances uses a tiny part of the ±25600 N range, as in the thesis
    if all(records[0]["success"]):
        assert np.mean(records[0]["mean_abs_action"]) < 100
    report = run_reproduction("pendulum-transfer-25600", quick=True, out=tmp_path, backend="serial", progress=False)
    assert "## The same policies on the training env" in report.read_text()
    assert (report.parent / "reference" / "results.jsonl").exists()


def test_comparison_at_quick_scale(tmp_path, monkeypatch):
    report = run_reproduction("pendulum-comparison", quick=True, out=tmp_path, progress=False)
    text = report.read_text()
    for label in ("adaptive delta (LSPI)", "3 actions (LSPI)", "continuous (SAC)"):
        assert label in text
    summary = json.loads((report.parent / "summary.json").read_text())
    ad, three = summary["controllers"]["adaptive delta (LSPI)"], summary["controllers"]["3 actions (LSPI)"]
    assert ad["success"] > 0.5 and three["success"] > 0.5
    # the point of the thesis: the adaptive-delta controller uses far less force, far more smoothly
    assert ad["mean_abs_action"] < three["mean_abs_action"]
    assert ad["action_tv_per_second"] < three["action_tv_per_second"]
    sac = summary["controllers"]["continuous (SAC)"]
    assert sac.get("mean_abs_action") is None or 0 < sac["mean_abs_action"] <= 50  # N, within ±50 N

    # the (controller, seed) pairs are sweep units: a killed comparison reruns only what is missing
    results = report.parent / "results.jsonl"
    lines = results.read_text().splitlines(keepends=True)
    assert len(lines) == 3 * 2  # 3 controllers × 2 seeds at quick scale
    kept = [line for line in lines if json.loads(line)["size"] != 1 or json.loads(line)["repeat"] != 1]
    results.write_text("".join(kept))
    run_reproduction("pendulum-comparison", quick=True, out=tmp_path, backend="serial", progress=False)
    assert json.loads((report.parent / "summary.json").read_text()) == summary
    assert len(results.read_text().splitlines()) == 6

    # a resumed comparison refuses to mix in results of changed hyperparameters
    from sb3_adelta import zoo

    resolve = zoo.resolve
    monkeypatch.setattr(zoo, "resolve", lambda algo, env_id: {**resolve(algo, env_id), "gamma": 0.9})
    with pytest.raises(ValueError, match="belongs to a different sweep"):
        run_reproduction("pendulum-comparison", quick=True, out=tmp_path, backend="serial", progress=False)


@pytest.mark.slow
def test_bicycle_comparison_at_quick_scale(tmp_path):
    report = run_reproduction("bicycle-comparison", quick=True, out=tmp_path, progress=False)
    text = report.read_text()
    for label in ("adaptive delta (LSPI)", "5 actions (LSPI)", "continuous (SAC)", "adaptive delta (DQN)"):
        assert label in text
    assert "mean \\|τ\\| (N·m)" in text and "switch rate of d" in text
    summary = json.loads((report.parent / "summary.json").read_text())["controllers"]
    ad = summary["adaptive delta (LSPI)"]
    assert ad["crashed"] < 0.5  # LSPI with the mirror rides the 3000 steps
    assert 0 < ad["mean_abs_action_tau"] < 2 and 0 < ad["mean_abs_action_d"] < 0.02  # physical units
    five = summary["5 actions (LSPI)"]
    assert five["crashed"] < 0.5  # with Lagoudakis & Parr's reward and the mirror it stays up too
    assert five["mean_abs_action_tau"] < ad["mean_abs_action_tau"]  # it steers by d: τ is 0 or ±2, mostly 0


def test_a_comparison_tests_a_normalized_model_through_its_training_statistics(monkeypatch):
    """PPO's bicycle entry trains behind VecNormalize: its test episodes must see what training saw."""
    from sb3_adelta.evaluation import episodes
    from sb3_adelta.experiments.comparisons import COMPARISONS, comparison_config, comparison_work

    config = comparison_config(COMPARISONS["bicycle-comparison"], quick=True)
    ppo = next(i for i, (_, algo, _) in enumerate(config["controllers"], 1) if algo == "ppo")
    assert config["hyperparams"][ppo - 1]["normalize"]
    seen = []
    evaluate = episodes.evaluate_episodes

    def spy(model, venv, **kwargs):
        seen.append(model)
        return evaluate(model, venv, **kwargs)

    monkeypatch.setattr(episodes, "evaluate_episodes", spy)
    config = {**config, "n_test": 2, "horizon": 50}
    rec, = comparison_work(config, [Unit(ppo, 0, 3)])
    assert isinstance(seen[0], episodes.NormalizedPredictor) and 0 <= rec["crashed"] <= 1
    trained = seen[0].model
    obs = np.random.default_rng(0).normal(size=(64, 8)).astype(np.float32)
    stats = trained.get_vec_normalize_env()
    np.testing.assert_array_equal(seen[0].predict(obs, deterministic=True)[0],
                                  trained.predict(stats.normalize_obs(obs), deterministic=True)[0])
    assert episodes.acting(seen[0]) is seen[0]  # a model without VecNormalize acts as it is


def test_episode_lists_on_the_command_line(capsys):
    import argparse

    from sb3_adelta.cli import parse_sizes

    assert parse_sizes("50,100,...,1000") == list(range(50, 1001, 50))
    assert parse_sizes("10,100,200,...,400") == [10, 100, 200, 300, 400]
    assert parse_sizes("100,800") == [100, 800]
    for bad in ("50,...,1000", "50,100,...,975", "a,b", "100,50,...,0", "50,100,...,1000,2000"):
        with pytest.raises(argparse.ArgumentTypeError, match="expected sizes like"):
            parse_sizes(bad)
    assert main(["sweep", "--algo", "lspi", "--env", "DiscretePendulum-v0", "--episodes", "0,5", "--out", "x",
                 "--backend", "serial"]) == 2
    assert "sizes" in capsys.readouterr().err


def _controller(env_kwargs, env_id="AdaptiveDeltaPendulum-v0"):
    """The controller of the env a sweep config's kwargs make (what a unit trains or is tested on)."""
    return gym.make(env_id, **env_kwargs).get_wrapper_attr("controller")
