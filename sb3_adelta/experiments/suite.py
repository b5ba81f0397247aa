"""The standard suite: the front end on gymnasium's own continuous-control tasks, against SAC and a static grid.

``sb3-adelta reproduce suite`` (and ``suite-<task>`` for one task) trains, per task of :data:`TASKS`, every
controller of :data:`CONTROLLERS` from its shipped YAML entry for the task's gymnasium id:

- adaptive delta + a value learner: DQN on the joint ``Discrete(2^n)`` decisions for one or two action
  variables, DecQN on ``MultiBinary(n)`` (one head per variable) for three or more (``hyperparams/dqn.yml``,
  ``decqn.yml``: the front end is the entry's ``env_wrapper``);
- adaptive delta + PPO on ``MultiBinary(n)`` (``ppo.yml``);
- gymnasium's ``DiscretizeAction`` with 5 bins per variable + DQN or DecQN, the static grid a user would pick
  instead (``dqn_discretize.yml``, ``decqn_discretize.yml``);
- SAC with rl-zoo's settings (``sac.yml``), run here only where the task's :attr:`Task.sac_here` says it is
  affordable (SAC trained about 50 env steps per second on one core here); elsewhere its published anchor is
  quoted.

Each (task, controller, seed) is one unit of a resumable sweep (:func:`sb3_adelta.experiments.sweep.run_sweep`,
on every core, Ray on a cluster). A unit evaluates every :attr:`Task.eval_every` env steps on
:data:`EVAL_EPISODES` episodes (the learning curve: return against steps and against training seconds, the
evaluations' own time left out) and at the end on the test starts; it records the return, the action's total
variation per step and effort on [−1, 1], CAPS's spectral smoothness Sm (:mod:`sb3_adelta.evaluation.episodes`),
and the steps and seconds until an evaluation first reaches the task's SAC anchor.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from sb3_adelta.files import write_atomic

__all__ = ["CONTROLLERS", "TASKS", "Anchor", "Controller", "Task", "run_suite", "suite_config", "suite_rows",
           "suite_work"]

EVAL_EPISODES = 20  # episodes per evaluation of the curve and of the test
TEST_SEED = 10_000  # + the training seed: the starts of the curve and of the test
METRICS = ("episode_return", "normalized_tv", "caps_sm", "normalized_effort", "steps_to_anchor",
           "seconds_to_anchor", "steps_to_target", "seconds_to_target", "train_seconds", "cpu_seconds")
AD_VALUE, AD_PPO, GRID, SAC = "adaptive delta + value", "adaptive delta + PPO", "DiscretizeAction", "SAC"


@dataclass(frozen=True)
class Anchor:
    """A published SAC result on the task: its mean return ± standard deviation after ``steps`` env steps,
    and SB3's SAC's CAPS smoothness Sm where published."""

    ret: float
    std: float
    steps: int
    source: str
    sm: float | None = None

    @property
    def floor(self) -> float:
        """The return target: the anchor minus one standard deviation."""
        return self.ret - self.std


@dataclass(frozen=True)
class Task:
    """One gymnasium task of the suite: its id, its number of action variables, the extra that brings its
    the seeds per controller, the SAC anchor, whether SAC runs here and how often a unit evaluates (the extra that
    brings its simulator is :func:`sb3_adelta.registration.extra_of`'s)."""

    env_id: str
    slug: str  # the reproduction's name: suite-<slug>
    n_vars: int
    seeds: int
    anchor: Anchor
    sac_here: bool
    eval_every: int  # env steps between the curve's evaluations


_ZOO = "rl-baselines3-zoo benchmark.md (SB3 SAC, one seed)"
_TIANSHOU = "Tianshou MuJoCo benchmark (SAC, 10 seeds)"
TASKS: tuple[Task, ...] = (
    Task("Pendulum-v1", "pendulum", 1, 5, Anchor(-157.0, 88.7, 20_000, _ZOO, sm=0.421), True, 2_000),
    Task("MountainCarContinuous-v0", "mountaincar", 1, 5, Anchor(94.7, 1.1, 50_000, _ZOO), True, 5_000),
    Task("LunarLanderContinuous-v3", "lunarlander", 2, 3, Anchor(260.4, 65.5, 500_000, _ZOO, sm=0.289), False,
         20_000),
    Task("InvertedPendulum-v5", "invertedpendulum", 1, 5, Anchor(1000.0, 0.0, 1_000_000, _TIANSHOU), True, 5_000),
    Task("InvertedDoublePendulum-v5", "inverteddoublependulum", 1, 3, Anchor(9359.5, 0.4, 1_000_000, _TIANSHOU),
         False, 10_000),
    Task("Reacher-v5", "reacher", 2, 3, Anchor(-2.6, 0.2, 1_000_000, _TIANSHOU, sm=0.051), False, 10_000),
    Task("Hopper-v5", "hopper", 3, 3, Anchor(2325.5, 1129.7, 1_000_000, _ZOO + ", Hopper-v3", sm=0.856), False,
         30_000),
    Task("HalfCheetah-v5", "halfcheetah", 6, 3, Anchor(9535.5, 100.5, 1_000_000, _ZOO + ", HalfCheetah-v3"), False,
         30_000),
)
TASKS_BY_SLUG = {t.slug: t for t in TASKS}


@dataclass(frozen=True)
class Controller:
    """A learner and its front end, as the shipped YAML file that holds its entry per task."""

    kind: str  # one of AD_VALUE, AD_PPO, GRID, SAC

    def algo(self, task: Task) -> str:
        if self.kind == AD_PPO:
            return "ppo"
        if self.kind == SAC:
            return "sac"
        return "dqn" if task.n_vars <= 2 else "decqn"  # joint decisions while 2^n (5^n bins) stay few

    def conf(self, task: Task) -> str | None:
        """The shipped file with the entry: the algorithm's own, or its DiscretizeAction file."""
        return f"hyperparams/{self.algo(task)}_discretize.yml" if self.kind == GRID else None

    def label(self, task: Task) -> str:
        learner = {"dqn": "DQN", "decqn": "DecQN"}.get(self.algo(task))
        if self.kind == AD_VALUE:
            return f"adaptive delta + {learner}"
        if self.kind == GRID:
            return f"DiscretizeAction(5) + {learner}"
        return self.kind

    def runs_on(self, task: Task) -> bool:
        return self.kind != SAC or task.sac_here


CONTROLLERS = tuple(Controller(kind) for kind in (AD_VALUE, AD_PPO, GRID, SAC))


@dataclass(frozen=True)
class SuiteScale:
    quick: bool

    def seeds(self, task: Task) -> int:
        return 1 if self.quick else task.seeds

    def overrides(self, algo: str) -> dict[str, Any]:
        """Entry overrides at this scale: a few hundred steps, learning from the first hundred."""
        if not self.quick:
            return {}
        steps = {"ppo": {"n_steps": 32, "batch_size": 32}}.get(algo, {"learning_starts": 100})
        return {"n_timesteps": 300, **steps}

    def eval_every(self, task: Task) -> int:
        return 150 if self.quick else task.eval_every

    @property
    def episodes(self) -> int:
        return 2 if self.quick else EVAL_EPISODES

    @property
    def horizon(self) -> int | None:
        return 20 if self.quick else None  # the task's own time limit


def _task(name: str) -> Task:
    slug = name.removeprefix("suite-")
    if slug not in TASKS_BY_SLUG:
        raise ValueError(f"unknown suite task {name!r}; valid: {', '.join('suite-' + s for s in TASKS_BY_SLUG)}")
    return TASKS_BY_SLUG[slug]


def suite_config(task: Task, quick: bool) -> dict[str, Any]:
    """The sweep config of one task: per cell (a controller that runs here) its algorithm, conf and resolved
    entry, so a resumed suite refuses to mix results of changed YAML entries."""
    from sb3_adelta import zoo

    scale = SuiteScale(quick)
    cells = []
    for c in CONTROLLERS:
        if not c.runs_on(task):
            continue
        algo = c.algo(task)
        params = dict(scale.overrides(algo))
        n_timesteps = params.pop("n_timesteps", None)
        # the shipped file itself, not a file of that name under the working directory (an rl-zoo checkout's)
        conf = None if c.conf(task) is None else resources.files("sb3_adelta.hyperparams").joinpath(
            Path(c.conf(task)).name)
        hp = zoo.resolve(algo, task.env_id, conf, params=params, n_timesteps=n_timesteps)
        cells.append({"controller": c.label(task), "kind": c.kind, "algo": algo, "conf": c.conf(task),
                      "hyperparams": hp})
    return {"study": "suite", "env_id": task.env_id, "cells": cells, "eval_every": scale.eval_every(task),
            "episodes": scale.episodes, "horizon": scale.horizon, "anchor": task.anchor.ret}


def suite_work(config: dict[str, Any], units: list[Any]) -> list[dict[str, Any]]:
    """Train and test one (controller, seed) of a task per unit: ``unit.size`` numbers the cell (from 1),
    ``unit.repeat`` is the training seed. The curve and the test evaluate on the starts of seed
    ``10000 + repeat`` (the same for every controller), so the curve's last point is the test and the steps to the
    anchor are read on the starts the final return is."""
    from sb3_adelta import zoo
    from sb3_adelta.evaluation.callbacks import EpisodeMetricsCallback
    from sb3_adelta.evaluation.episodes import acting, evaluate_episodes

    env_id = config["env_id"]
    records = []
    for u in units:
        cell = config["cells"][u.size - 1]
        hp = cell["hyperparams"]
        model, n_timesteps, env_kwargs = zoo.make_model(cell["algo"], env_id, hp, u.repeat)
        curve_env = zoo.make_vec(env_id, config["episodes"], env_kwargs, hp.get("env_wrapper"))
        callback = EpisodeMetricsCallback(curve_env, eval_freq=max(config["eval_every"] // model.n_envs, 1),
                                          horizon=config["horizon"], seed=TEST_SEED + u.repeat)
        cpu, wall = time.process_time(), time.perf_counter()
        model.learn(n_timesteps, callback=callback, progress_bar=False)
        cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
        curve_env.close()
        venv = zoo.make_vec(env_id, config["episodes"], env_kwargs, hp.get("env_wrapper"))
        try:
            test = evaluate_episodes(acting(model), venv, seed=TEST_SEED + u.repeat, horizon=config["horizon"])
            summary = test.summary()
        finally:
            venv.close()
        curve = [[step, float(s["episode_return"]), seconds]
                 for (step, s), seconds in zip(callback.evaluations, callback.training_seconds, strict=True)]
        # the last point is the trained model's test: an evaluation at the last step came before its last update
        if curve and curve[-1][0] == model.num_timesteps:
            curve.pop()
        curve.append([int(model.num_timesteps), float(summary["episode_return"]), wall - callback.evaluation_seconds])
        steps_to_anchor, seconds_to_anchor = _first_at(curve, config["anchor"])
        records.append({
            "size": u.size, "repeat": u.repeat, "seed": u.seed, "controller": cell["controller"],
            "n_timesteps": n_timesteps, "curve": curve, "train_seconds": curve[-1][2], "cpu_seconds": cpu,
            "steps_to_anchor": steps_to_anchor, "seconds_to_anchor": seconds_to_anchor,
            **{m: float(summary[m]) for m in ("episode_return", "normalized_tv", "caps_sm", "normalized_effort")
               if m in summary},
        })
    return records


def _first_at(curve: list[list[float]], level: float | None) -> tuple[Any, Any]:
    """(steps, training seconds) of a curve's first point at or above ``level``; (None, None) if none is."""
    first = next((p for p in curve if level is not None and p[1] >= level), None)
    return (None, None) if first is None else (first[0], first[2])


def suite_rows(config: dict[str, Any], records: list[dict[str, Any]], target: float | None = None,
               ) -> list[dict[str, Any]]:
    """One row per cell: its controller, the seeds run, per metric the mean and 95 % CI over them (the steps and
    seconds to the anchor, and to ``target`` read from each curve, over the seeds that reached it, with how many
    did), and the mean learning curve."""
    from sb3_adelta.evaluation.stats import mean_ci

    rows = []
    for i, cell in enumerate(config["cells"], 1):
        mine = [{**r, **dict(zip(("steps_to_target", "seconds_to_target"), _first_at(r["curve"], target),
                                  strict=True))}
                for r in sorted((r for r in records if r["size"] == i), key=lambda r: r["repeat"])]
        row: dict[str, Any] = {"controller": cell["controller"], "kind": cell["kind"], "seeds": len(mine),
                               "n_timesteps": cell["hyperparams"]["n_timesteps"],
                               "reached": sum(r.get("steps_to_anchor") is not None for r in mine),
                               "reached_target": sum(r["steps_to_target"] is not None for r in mine)}
        for metric in METRICS:
            values = [r[metric] for r in mine if r.get(metric) is not None]
            mean, ci = mean_ci(values) if values else (None, None)
            row[metric], row[f"{metric}_ci"] = mean, ci if len(values) > 1 else None
        row["curve"] = _mean_curve([r["curve"] for r in mine])
        rows.append(row)
    return rows


def _mean_curve(curves: list[list[list[float]]]) -> list[list[float]]:
    """[step, mean return, 95 % CI, mean training seconds] at the steps every seed evaluated at."""
    from sb3_adelta.evaluation.stats import mean_ci

    if not curves:
        return []
    steps = sorted(set.intersection(*({p[0] for p in c} for c in curves)))
    out = []
    for step in steps:
        points = [next(p for p in c if p[0] == step) for c in curves]
        mean, ci = mean_ci([p[1] for p in points])
        out.append([step, mean, ci if len(points) > 1 else None, float(np.mean([p[2] for p in points]))])
    return out


def targets(task: Task, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The suite's targets on one task: the adaptive-delta controllers' return against the anchor minus one
    standard deviation, their total variation against SAC's (where it ran here) and DiscretizeAction's, and
    their training seconds to the anchor's return against SAC's."""
    by_kind = {r["kind"]: r for r in rows if r["seeds"]}

    def ratio(a: Any, b: Any) -> float | None:
        return a / b if a is not None and b else None

    out: dict[str, Any] = {"floor": task.anchor.floor}
    for kind in (AD_VALUE, AD_PPO):
        r = by_kind.get(kind)
        if r is None:
            continue
        sac, grid = by_kind.get(SAC), by_kind.get(GRID)
        out[kind] = {
            "return_met": r["episode_return"] is not None and r["episode_return"] >= task.anchor.floor,
            "tv_vs_sac": ratio(r["normalized_tv"], sac and sac["normalized_tv"]),
            "tv_vs_grid": ratio(r["normalized_tv"], grid and grid["normalized_tv"]),
            "time_vs_sac": ratio(r["seconds_to_anchor"], sac and sac["seconds_to_anchor"]),
            "time_to_target_vs_sac": ratio(r["seconds_to_target"], sac and sac["seconds_to_target"]),
        }
    return out


def _cell(value: float | None, ci: float | None, fmt: str) -> str:
    if value is None:
        return "—"
    return format(value, fmt) + ("" if ci is None or not math.isfinite(ci) else f" ± {format(ci, fmt)}")


def _reached(row: dict[str, Any], count: str, what: str) -> str:
    """``k of n: steps, seconds`` to the anchor or the target (over the k seeds that reached it)."""
    text = f"{row[count]} of {row['seeds']}"
    if not row[count]:
        return text
    steps, seconds = f"steps_to_{what}", f"seconds_to_{what}"
    return (f"{text}: {_cell(row[steps], row[steps + '_ci'], ',.0f')}, "
            f"{_cell(row[seconds], row[seconds + '_ci'], '.0f')} s")


def _ratio(x: float | None) -> str:
    return "—" if x is None else f"{x:.2f}×"


def task_section(task: Task, rows: list[dict[str, Any]], goal: dict[str, Any], figure: str | None) -> list[str]:
    """The report's section of one task: its table, the targets and the curve."""
    a = task.anchor
    lines = [f"## {task.env_id}", "",
             f"Anchor: SAC {a.ret:g} ± {a.std:g} at {a.steps:,} steps ({a.source})"
             + (f"; SB3 SAC's CAPS Sm {a.sm:g} (ASAP, AAAI 2026, Table 3)" if a.sm is not None else "")
             + f". Target: return ≥ {a.floor:g}." + ("" if task.sac_here else " SAC does not run here (the anchor "
                                                     "is quoted)."), "",
             "| controller | seeds | steps | return | TV per step | CAPS Sm | effort \\|a\\| | reached the anchor: "
             "seeds, steps, training s | reached the target: seeds, steps, training s | training s | CPU s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(" | ".join([
            f"| {r['controller']}", str(r["seeds"]), f"{r['n_timesteps']:,}",
            _cell(r["episode_return"], r["episode_return_ci"], ".1f"),
            _cell(r["normalized_tv"], r["normalized_tv_ci"], ".3f"), _cell(r["caps_sm"], r["caps_sm_ci"], ".3f"),
            _cell(r["normalized_effort"], r["normalized_effort_ci"], ".2f"),
            _reached(r, "reached", "anchor"), _reached(r, "reached_target", "target"),
            _cell(r["train_seconds"], r["train_seconds_ci"], ".0f"),
            _cell(r["cpu_seconds"], r["cpu_seconds_ci"], ".0f"),
        ]) + " |")
    lines.append("")
    for kind in (AD_VALUE, AD_PPO):
        g = goal.get(kind)
        if g is None:
            continue
        label = next(r["controller"] for r in rows if r["kind"] == kind)
        lines.append(f"- {label}: return target {'met' if g['return_met'] else 'missed'}; total variation "
                     f"{_ratio(g['tv_vs_sac'])} SAC's (target ≤ 0.33×), {_ratio(g['tv_vs_grid'])} "
                     f"DiscretizeAction's (target ≤ 0.20×); training seconds to the anchor {_ratio(g['time_vs_sac'])} "
                     f"SAC's (target ≤ 0.33×), to the target {_ratio(g['time_to_target_vs_sac'])}.")
    if figure:
        lines += ["", f"![learning curves]({figure})"]
    return [*lines, ""]


def _figure(task: Task, rows: list[dict[str, Any]], folder: Path) -> Path | None:
    from sb3_adelta.experiments.plots import Curve, plot_curves

    curves = []
    for r in rows:
        if not r["curve"]:
            continue
        steps, mean, ci = (np.array([p[i] if p[i] is not None else np.nan for p in r["curve"]], dtype=np.float64)
                           for i in range(3))
        ci = np.nan_to_num(ci)
        curves.append(Curve(r["controller"], steps, mean, mean - ci, mean + ci))
    if not curves:
        return None
    a = task.anchor
    return plot_curves(curves, folder / "curves.png", f"{task.env_id}: return of {EVAL_EPISODES} evaluation "
                       f"episodes, mean over seeds", "return", xlabel="env steps",
                       hlines=[(a.ret, f"SAC anchor {a.ret:g}"), (a.floor, f"target {a.floor:g}")])


def run_suite_task(task: Task, quick: bool = False, out: str | Any = "reproductions", progress: bool = True,
                   workers: int | None = None, backend: str = "process", sac: bool = True,
                   ) -> tuple[Path, list[dict[str, Any]], dict]:
    """Run (or resume) one task's units (``sac``: SAC's too, where it runs here); write its ``summary.json``,
    ``curves.png`` and ``report.md`` from every unit in the folder."""
    from sb3_adelta.experiments.reports import write_summary
    from sb3_adelta.experiments.sweep import load_records, run_sweep

    scale = SuiteScale(quick)
    folder = Path(out) / ("suite" + ("-quick" if quick else "")) / task.slug
    config = suite_config(task, quick)
    started = time.perf_counter()
    sizes = [i for i, cell in enumerate(config["cells"], 1) if sac or cell["kind"] != SAC]
    run_sweep(suite_work, config, sizes, scale.seeds(task), folder,
              workers=workers, backend=backend, chunk_size=1, progress=progress)
    elapsed = time.perf_counter() - started
    rows = suite_rows(config, load_records(folder), task.anchor.floor)
    goal = targets(task, rows)
    figure = _figure(task, rows, folder)
    write_summary(folder, rows=rows, targets=goal, elapsed_s=elapsed)
    text = "\n".join([f"# suite: {task.env_id}", "", _protocol(quick, elapsed), "",
                      *task_section(task, rows, goal, figure and figure.name)])
    write_atomic(folder / "report.md", text)
    return folder, rows, goal


def _protocol(quick: bool, elapsed: float) -> str:
    scale = "quick scale: 300 steps, one seed, 2 episodes of 20 steps" if quick else (
        f"each controller from its shipped YAML entry, {EVAL_EPISODES} evaluation episodes every fixed number of "
        "steps (the curve) and at the end on the test starts")
    return (f"{scale}; ± is the 95 % t-interval over seeds. TV per step, CAPS Sm and effort are of the action on "
            "[−1, 1], averaged over its variables; training seconds leave the evaluations out, CPU seconds are the "
            f"unit's own (one torch thread). {elapsed:.0f} s for the units run in this call.")


def run_suite(name: str = "suite", quick: bool = False, out: str | Any = "reproductions", progress: bool = True,
              workers: int | None = None, backend: str = "process", sac: bool = True) -> Path:
    """``suite`` (every task, then the combined report) or ``suite-<task>`` (one); returns the report written."""
    if name != "suite":
        folder, _, _ = run_suite_task(_task(name), quick, out, progress, workers, backend, sac)
        return folder / "report.md"
    started = time.perf_counter()
    sections, summary = [], []
    for task in TASKS:
        folder, rows, goal = run_suite_task(task, quick, out, progress, workers, backend, sac)
        sections += task_section(task, rows, goal, f"{task.slug}/curves.png" if (folder / "curves.png").exists()
                                 else None)
        summary.append({"task": task.env_id, "targets": goal})
    met = sum(any(g["targets"].get(k, {}).get("return_met") for k in (AD_VALUE, AD_PPO)) for g in summary)
    text = "\n".join(["# suite: the front end on gymnasium's continuous-control tasks", "",
                      _protocol(quick, time.perf_counter() - started), "",
                      f"Adaptive-delta return ≥ the SAC anchor minus one standard deviation on {met} of {len(TASKS)} "
                      "tasks (target: 6).", "", *sections])
    return write_atomic(Path(out) / ("suite" + ("-quick" if quick else "")) / "report.md", text)
