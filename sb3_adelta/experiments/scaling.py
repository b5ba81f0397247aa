"""How the learners scale with the number of action variables: ``sb3-adelta reproduce scaling``.

The task is ``AdaptiveDeltaPendulumArray-v0`` (and its continuous twin ``ContinuousPendulumArray-v0``): n
independent pendulums on carts, so the difficulty per action variable does not change with n and what
changes is only how a learner's decisions grow. Per n ∈ {1, 2, 4, 8, 17}, each scheme is trained from a few
seeds with its shipped ``hyperparams/<algo>.yml`` entry for the array id and tested on the same starts:

- joint decisions: DQN on ``Discrete(2^n)`` (the front end refuses more than 16 variables: that refusal is
  recorded, not assumed);
- one variable at a time: DQN on ``Discrete(2n)``;
- DecQN on ``MultiBinary(n)`` (one head of two decisions per variable), learning from the mean reward, and
  with each head learning from its own pendulum's reward (``head_rewards="rewards"``, the shipped entry);
- gymnasium's ``DiscretizeAction(multidiscrete=True)`` on the continuous twin + DecQN (5 static bins per
  variable, the grid a user would pick instead of the front end);
- SAC on the continuous twin.

Per unit: the fraction of pendulums still up at the end of a test episode (per-pendulum success), the mean
|F| and its total variation per pendulum, the policy's parameters and the seconds one gradient update takes
(timed after training, on the filled buffer). The (scheme, n, seed) triples are the units of a sweep
(:func:`sb3_adelta.experiments.sweep.run_sweep`): on every core, and a killed study resumes.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

from sb3_adelta.files import write_atomic

__all__ = ["SCALING", "Scheme", "ScalingScale", "run_scaling", "scaling_config", "scaling_rows", "scaling_work"]

ARRAY, CONTINUOUS_ARRAY = "AdaptiveDeltaPendulumArray-v0", "ContinuousPendulumArray-v0"
METRICS = ("up_fraction", "success", "mean_abs_action", "action_tv_per_second", "parameters", "update_seconds",
           "train_seconds")
TARGET_SCHEME = "DecQN (a reward per pendulum)"  # the scheme the targets are stated for
UPDATE_REPEATS = 50  # gradient updates timed per unit (their median is the update's cost)


@dataclass(frozen=True)
class Scheme:
    """One way of deciding n action variables: a learner on an env with its kwargs and entry overrides."""

    label: str
    algo: str
    env_id: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    hyperparams: dict[str, Any] = field(default_factory=dict)


class ScalingScale(NamedTuple):
    ns: tuple[int, ...]  # the numbers of pendulums
    seeds: int
    test_episodes: int
    horizon: int  # steps per test episode
    timesteps: dict[str, int]  # per algo: training steps (the entry's n_timesteps where absent)


@dataclass(frozen=True)
class Scaling:
    schemes: tuple[Scheme, ...]
    full: ScalingScale
    quick: ScalingScale


SCALING = Scaling(
    schemes=(
        Scheme("joint decisions (DQN)", "dqn", ARRAY, {"action_space": "discrete"}),
        Scheme("one at a time (DQN)", "dqn", ARRAY, {"action_space": "discrete", "decisions": "one-at-a-time"}),
        Scheme("DecQN (mean reward)", "decqn", ARRAY, {"action_space": "multibinary"}, {"head_rewards": None}),
        Scheme("DecQN (a reward per pendulum)", "decqn", ARRAY, {"action_space": "multibinary"}),
        Scheme("DiscretizeAction + DecQN", "decqn", CONTINUOUS_ARRAY,
               hyperparams={"env_wrapper": [{"gymnasium.wrappers.DiscretizeAction": {"bins": 5,
                                                                                      "multidiscrete": True}}]}),
        Scheme("SAC", "sac", CONTINUOUS_ARRAY),
    ),
    full=ScalingScale(ns=(1, 2, 4, 8, 17), seeds=3, test_episodes=10, horizon=3000, timesteps={}),
    quick=ScalingScale(ns=(1, 2), seeds=1, test_episodes=2, horizon=100,
                       timesteps={"dqn": 600, "decqn": 600, "sac": 300}),
)


def _cells(scale: ScalingScale) -> list[tuple[int, int]]:
    """(scheme index, n) of every cell, numbered from 1 in this order as the sweep's sizes."""
    return [(i, n) for i in range(len(SCALING.schemes)) for n in scale.ns]


def scaling_config(quick: bool) -> dict[str, Any]:
    """The sweep config: per cell its scheme, n and resolved entry (None where the env refuses n), so a resumed
    study refuses to mix results of changed YAML entries."""
    from sb3_adelta import zoo

    scale = SCALING.quick if quick else SCALING.full
    cells = []
    for i, n in _cells(scale):
        s = SCALING.schemes[i]
        params = {**copy.deepcopy(s.hyperparams), **({"learning_starts": 100} if quick else {})}
        try:
            hp = zoo.resolve(s.algo, s.env_id, params=params, env_kwargs={**s.env_kwargs, "n": n},
                             n_timesteps=scale.timesteps.get(s.algo))
            refused = None
        except ValueError as err:  # the joint decisions beyond 16 variables: the failure point, as the env says it
            hp, refused = None, " ".join(str(err).split())
        cells.append({"scheme": s.label, "algo": s.algo, "env_id": s.env_id, "n": n, "hyperparams": hp,
                      "refused": refused})
    return {"study": "scaling", "cells": cells, "n_test": scale.test_episodes, "horizon": scale.horizon}


def _parameters(model: Any) -> int:
    """The parameters of the networks that act and learn (a target network's copy is not counted)."""
    return int(sum(p.numel() for name, p in model.policy.named_parameters() if "_target." not in name))


def _update_seconds(model: Any) -> float:
    """The median seconds of one gradient update on the model's filled buffer (target update included)."""
    import numpy as np

    times = []
    for _ in range(UPDATE_REPEATS):
        started = time.perf_counter()
        model.train(gradient_steps=1, batch_size=model.batch_size)
        times.append(time.perf_counter() - started)
    return float(np.median(times))


def scaling_work(config: dict[str, Any], units: list[Any]) -> list[dict[str, Any]]:
    """Train and test one cell per unit: ``unit.size`` numbers the cell (from 1), ``unit.repeat`` is the
    training seed (test seed ``10000 + repeat``: the same starts for every scheme at one n)."""
    from sb3_adelta import zoo
    from sb3_adelta.evaluation.episodes import acting, evaluate_episodes

    records = []
    for u in units:
        cell = config["cells"][u.size - 1]
        rec: dict[str, Any] = {"size": u.size, "repeat": u.repeat, "seed": u.seed, "scheme": cell["scheme"],
                               "n": cell["n"], "refused": cell["refused"]}
        if cell["refused"] is not None:
            records.append({**rec, **dict.fromkeys(METRICS)})
            continue
        hp = cell["hyperparams"]
        started = time.perf_counter()
        model, n_timesteps, env_kwargs = zoo.make_model(cell["algo"], cell["env_id"], hp, u.repeat)
        model.learn(n_timesteps, progress_bar=False)
        rec["train_seconds"] = time.perf_counter() - started
        rec["parameters"] = _parameters(model)
        rec["update_seconds"] = _update_seconds(model)
        venv = zoo.make_vec(cell["env_id"], config["n_test"], env_kwargs, hp.get("env_wrapper"))
        try:
            r = evaluate_episodes(acting(model), venv, seed=10_000 + u.repeat, horizon=config["horizon"])
        finally:
            venv.close()
        summary = r.summary()
        for metric in ("up_fraction", "success", "mean_abs_action", "action_tv_per_second"):
            rec[metric] = float(summary[metric])
        records.append(rec)
    return records


def scaling_rows(config: dict[str, Any], records: list[dict[str, Any]], n_seeds: int) -> list[dict[str, Any]]:
    """One row per cell: its scheme, n, how many seeds ran, and per metric the mean and 95 % CI over them."""
    from sb3_adelta.evaluation.stats import mean_ci

    rows = []
    for i, cell in enumerate(config["cells"], 1):
        mine = [r for r in records if r["size"] == i and r["repeat"] < n_seeds]
        row: dict[str, Any] = {"scheme": cell["scheme"], "n": cell["n"], "seeds": len(mine), "refused": cell["refused"]}
        for metric in METRICS:
            values = [r[metric] for r in mine if r.get(metric) is not None]
            mean, ci = mean_ci(values) if values else (None, None)
            row[metric], row[f"{metric}_ci"] = mean, ci if len(values) > 1 else None  # no interval from one seed
        rows.append(row)
    return rows


def targets(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """DecQN's cost per update and per-pendulum success at the largest n against n = 1 (None where not run),
    for the shipped entry (a reward per pendulum)."""
    mine = {r["n"]: r for r in rows if r["scheme"] == TARGET_SCHEME and r["seeds"]}
    if len(mine) < 2:
        return {}
    small, large = mine[min(mine)], mine[max(mine)]
    cost = (large["update_seconds"] / small["update_seconds"]
            if large["update_seconds"] and small["update_seconds"] else None)
    drop = (small["up_fraction"] - large["up_fraction"]
            if large["up_fraction"] is not None and small["up_fraction"] is not None else None)
    return {"n": [min(mine), max(mine)], "update_cost_ratio": cost, "update_cost_target": 1.5,
            "up_fraction_drop": drop, "up_fraction_drop_target": 0.10}


def _cell(value: float | None, ci: float | None, fmt: str) -> str:
    if value is None:
        return "—"
    return format(value, fmt) + ("" if ci is None or ci != ci else f" ± {format(ci, fmt)}")


def scaling_report(quick: bool, rows: list[dict[str, Any]], goal: dict[str, Any], elapsed: float) -> str:
    """The text of the study's ``report.md``."""
    scale = SCALING.quick if quick else SCALING.full
    lines = [
        "# scaling: the learners against the number of action variables", "",
        f"`sb3-adelta reproduce scaling{' --quick' if quick else ''}` — n independent pendulums "
        f"(`{ARRAY}` / `{CONTINUOUS_ARRAY}`), each scheme trained from {scale.seeds} seed(s) with its shipped "
        f"hyperparams/<algo>.yml entry for the array id"
        + "".join(f", {algo} {steps} steps" for algo, steps in scale.timesteps.items())
        + f", tested on {scale.test_episodes} episodes of {scale.horizon} steps; ± is the 95 % t-interval over "
        f"seeds. Pendulums up: the fraction still balancing at the end of an episode; |F| and its total variation "
        f"per pendulum; the update is one gradient step on the filled buffer (median of {UPDATE_REPEATS}). "
        f"{elapsed:.0f} s for the units run in this call.", "",
        "| scheme | n | pendulums up | episodes with all up | mean \\|F\\| (N) | TV of F (N/s) | parameters | "
        "update (ms) | training (s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r["refused"] is not None:
            lines.append(f"| {r['scheme']} | {r['n']} | refused: {r['refused']} | | | | | | |")
            continue
        ms = {k: (None if r[k] is None else 1000 * r[k]) for k in ("update_seconds", "update_seconds_ci")}
        lines.append(" | ".join([
            f"| {r['scheme']}", str(r["n"]), _cell(r["up_fraction"], r["up_fraction_ci"], ".2f"),
            _cell(r["success"], r["success_ci"], ".2f"), _cell(r["mean_abs_action"], r["mean_abs_action_ci"], ".2f"),
            _cell(r["action_tv_per_second"], r["action_tv_per_second_ci"], ".0f"),
            "—" if r["parameters"] is None else f"{r['parameters']:.0f}",
            _cell(ms["update_seconds"], ms["update_seconds_ci"], ".2f"),
            _cell(r["train_seconds"], r["train_seconds_ci"], ".0f")]) + " |")
    if goal:
        small, large = goal["n"]
        ratio, drop = goal["update_cost_ratio"], goal["up_fraction_drop"]
        lines += ["", f"DecQN at n = {large} against n = {small}: one update costs "
                  + ("—" if ratio is None else f"{ratio:.2f}×") + f" (target ≤ {goal['update_cost_target']}×); "
                  "the fraction of pendulums up drops by "
                  + ("—" if drop is None else f"{100 * drop:.0f} points")
                  + f" (target ≤ {100 * goal['up_fraction_drop_target']:.0f})."]
    return "\n".join([*lines, ""])


def run_scaling(quick: bool = False, out: str | Any = "reproductions", progress: bool = True,
                workers: int | None = None, backend: str = "process") -> Path:
    """Run (or resume) the scaling study; write ``summary.json`` and ``report.md``; return the report."""
    from sb3_adelta.experiments.reports import write_summary
    from sb3_adelta.experiments.sweep import load_records, run_sweep

    scale = SCALING.quick if quick else SCALING.full
    folder = Path(out) / ("scaling" + ("-quick" if quick else ""))
    config = scaling_config(quick)
    started = time.perf_counter()
    run_sweep(scaling_work, config, list(range(1, len(config["cells"]) + 1)), scale.seeds, folder, workers=workers,
              backend=backend, chunk_size=1, progress=progress)
    elapsed = time.perf_counter() - started
    rows = scaling_rows(config, load_records(folder), scale.seeds)
    goal = targets(rows)
    write_summary(folder, cells=rows, targets=goal, elapsed_s=elapsed)
    return write_atomic(folder / "report.md", scaling_report(quick, rows, goal, elapsed))
