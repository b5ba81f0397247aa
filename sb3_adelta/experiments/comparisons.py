"""Controllers of one plant compared at equal success: ``sb3-adelta reproduce pendulum-comparison``.

A comparison trains each of its controllers (adaptive delta, a fixed action table, SAC's continuous
actions, ...) from a few seeds with the shipped ``hyperparams/<algo>.yml`` entries and tests them
on the same starts and noise. The (controller, seed) pairs are the units of a sweep
(:func:`sb3_adelta.experiments.sweep.run_sweep`: ``unit.size`` numbers the controller from 1, ``unit.repeat``
is its training seed), so a comparison runs on every core and a killed one resumes. Its table is
written by :func:`sb3_adelta.experiments.reports.comparison_report`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

from sb3_adelta.files import write_atomic
from sb3_adelta.registration import env_spec

__all__ = [
    "COMPARISONS", "SMOOTHNESS", "Comparison", "ComparisonScale", "Controller", "Variable",
    "comparison_config", "comparison_rows", "comparison_work", "run_comparison",
]

SMOOTHNESS = ("mean_abs_action", "action_tv_per_second", "switch_rate")  # per action variable, then CAPS


class Controller(NamedTuple):
    label: str  # the row of the table
    algo: str  # a hyperparams/<algo>.yml learner
    env_id: str  # the registered front end it acts through


class Variable(NamedTuple):
    key: str  # suffix of the record's columns ("" for a single action variable)
    label: str  # symbol in the table (F, τ, d)
    unit: str  # physical unit of the action


class ComparisonScale(NamedTuple):
    seeds: int  # training seeds per controller
    test_episodes: int
    horizon: int  # steps per test episode


@dataclass(frozen=True)
class Comparison:
    """Several controllers of one plant, each trained from a few seeds and tested on the same starts."""

    name: str
    title: str
    controllers: tuple[Controller, ...]
    variables: tuple[Variable, ...]  # the plant's action variables
    quick: ComparisonScale
    full: ComparisonScale
    quick_timesteps: dict[str, int]  # per algo, at quick scale (default: the YAML's n_timesteps)
    notes: str

    @property
    def metrics(self) -> tuple[str, ...]:
        """The table's columns, in order: success, crash, the smoothness of each action variable, CAPS."""
        columns = [_column(m, key) for key, _, _ in self.variables for m in SMOOTHNESS]
        return ("success", "crashed", *columns, "caps_smoothness")


def _variables(env_id: str) -> tuple[Variable, ...]:
    """The id's action variables as table columns (no record-key suffix for a single variable)."""
    actions = env_spec(env_id).actions
    return tuple(Variable("" if len(actions) == 1 else v.name, v.symbol, v.unit) for v in actions)


COMPARISONS: dict[str, Comparison] = {c.name: c for c in [
    Comparison(
        name="pendulum-comparison", title="adaptive delta vs 3 actions vs continuous, at equal success",
        controllers=(Controller("adaptive delta (LSPI)", "lspi", "AdaptiveDeltaPendulum-v0"),
                     Controller("3 actions (LSPI)", "lspi", "DiscretePendulum-v0"),
                     Controller("continuous (SAC)", "sac", "ContinuousPendulum-v0")),
        variables=_variables("AdaptiveDeltaPendulum-v0"),
        quick=ComparisonScale(seeds=2, test_episodes=10, horizon=3000),
        full=ComparisonScale(seeds=5, test_episodes=50, horizon=15000),
        quick_timesteps={"sac": 2000},
        notes="±50 N, noise ±10 N. Thesis (single runs): adaptive delta 2.6562 N (Fig. 5.10), 3 actions 8.44 N "
              "(Fig. 5.47); the thesis has no continuous baseline."),
    Comparison(
        name="bicycle-comparison", title="adaptive delta vs 5 actions vs continuous on the bicycle",
        controllers=(Controller("adaptive delta (LSPI)", "lspi", "AdaptiveDeltaBicycle-v0"),
                     Controller("5 actions (LSPI)", "lspi", "DiscreteBicycle-v0"),
                     Controller("continuous (SAC)", "sac", "ContinuousBicycle-v0"),
                     Controller("adaptive delta (DQN)", "dqn", "AdaptiveDeltaBicycle-v0"),
                     Controller("adaptive delta (PPO)", "ppo", "AdaptiveDeltaBicycle-v0"),
                     Controller("adaptive delta (A2C)", "a2c", "AdaptiveDeltaBicycle-v0")),
        variables=_variables("AdaptiveDeltaBicycle-v0"),
        quick=ComparisonScale(seeds=2, test_episodes=4, horizon=3000),
        full=ComparisonScale(seeds=5, test_episodes=50, horizon=72000),
        quick_timesteps={"sac": 2000, "dqn": 2000, "ppo": 2048, "a2c": 2048},
        notes="Noise ±0.02 m on d, starts upright heading north, the goal 1 km east. Success is reaching the "
              "goal; the thesis compares no baselines on the bicycle."),
]}


def _column(metric: str, key: str) -> str:
    """A smoothness metric's record key for one action variable (no suffix for a single variable)."""
    return f"{metric}_{key}" if key else metric


def comparison_work(config: dict[str, Any], units: list[Any]) -> list[dict[str, Any]]:
    """Train and test one controller per unit: ``unit.size`` numbers the controller (from 1) and
    ``unit.repeat`` is its training seed (test seed ``10000 + repeat``, the same starts for every
    controller). The smoothness metrics are means over the test episodes that stayed up for the
    whole horizon (None when none did)."""
    from sb3_adelta import zoo
    from sb3_adelta.evaluation.episodes import acting, evaluate_episodes

    records = []
    for u in units:
        label, algo, env_id = config["controllers"][u.size - 1]
        started = time.perf_counter()
        model, n_timesteps, env_kwargs = zoo.make_model(algo, env_id, config["hyperparams"][u.size - 1], u.repeat)
        model.learn(n_timesteps, progress_bar=False)
        venv = zoo.make_vec(env_id, config["n_test"], env_kwargs, config["hyperparams"][u.size - 1].get("env_wrapper"))
        try:
            # physical units; a model behind VecNormalize acts through its training statistics
            r = evaluate_episodes(acting(model), venv, seed=10_000 + u.repeat, horizon=config["horizon"])
        finally:
            venv.close()
        up = ~r.crashed & (r.balancing_steps >= config["horizon"])  # stayed up for the whole horizon
        rec: dict[str, Any] = {"size": u.size, "repeat": u.repeat, "seed": u.seed, "controller": label,
                               "success": float(r.success.mean()), "crashed": float(r.crashed.mean())}
        any_up = bool(up.any())
        for j, key in enumerate(config["variables"]):
            for metric, values in (("mean_abs_action", r.mean_abs_action),
                                   ("action_tv_per_second", r.action_tv_per_second), ("switch_rate", r.switch_rate)):
                rec[_column(metric, key)] = float(values[up, j].mean()) if any_up else None
        rec["caps_smoothness"] = float(r.caps_smoothness[up].mean()) if any_up else None
        rec["seconds"] = time.perf_counter() - started
        records.append(rec)
    return records


def comparison_config(comp: Comparison, quick: bool) -> dict[str, Any]:
    """The sweep config of a comparison: its controllers with their resolved hyperparameters, so a
    resumed comparison refuses to mix results of changed YAML entries."""
    from sb3_adelta import zoo

    _, n_test, horizon = comp.quick if quick else comp.full
    hyperparams = []
    for _, algo, env_id in comp.controllers:
        hp = zoo.resolve(algo, env_id)
        if quick and algo in comp.quick_timesteps:
            hp["n_timesteps"] = comp.quick_timesteps[algo]
        hyperparams.append(hp)
    return {"comparison": comp.name, "controllers": [list(c) for c in comp.controllers], "hyperparams": hyperparams,
            "variables": [key for key, _, _ in comp.variables], "n_test": n_test, "horizon": horizon}


def comparison_rows(comp: Comparison, records: list[dict[str, Any]], n_seeds: int) -> dict[str, dict[str, float]]:
    """Per controller label, its first ``n_seeds`` seeds as one row in the layout of a per-size aggregate
    (:func:`~sb3_adelta.evaluation.stats.aggregate`): ``"seeds"`` (how many ran) and per metric the mean over
    the seeds that gave a value (``"<m>"``), its 95 % CI (``"<m>_ci"``; the success and crash fractions also
    their Wilson interval, ``"<m>_low"`` and ``"<m>_high"``) and how many seeds gave one (``"<m>_seeds"``):
    the smoothness metrics come from the episodes that stayed up, so a seed none of whose episodes did gives
    none. A metric that no seed gave has its count, 0, only."""
    from sb3_adelta.evaluation.stats import aggregate

    rows = {}
    for i, (label, _, _) in enumerate(comp.controllers, 1):
        mine = [r for r in records if r["size"] == i and r["repeat"] < n_seeds]
        given = [{k: v for k, v in r.items() if v is not None} for r in mine]  # None: no episode stayed up
        row = aggregate(given, comp.metrics)[i] if mine else {}
        rows[label] = {"seeds": len(mine), **{k: v for k, v in row.items() if k != "units"},
                       **{f"{m}_seeds": sum(r[m] is not None for r in mine) for m in comp.metrics}}
    return rows


def run_comparison(quick: bool = False, out: str | Any = "reproductions", progress: bool = True,
                   name: str = "pendulum-comparison", workers: int | None = None, backend: str = "process") -> Path:
    """The controllers of comparison ``name`` on the same plant, compared at equal success.

    Each controller is trained from several seeds and tested on the same starts and noise; the
    smoothness metrics (mean |action| per variable, its total variation and switch rate, CAPS) are
    averaged over the test episodes that stayed up for the whole horizon, so every controller is
    measured doing the same job. The (controller, seed) pairs run as the units of a sweep
    (:func:`sb3_adelta.experiments.sweep.run_sweep`): on every core, and a killed comparison resumes.
    """
    from sb3_adelta.experiments.reports import comparison_report, write_summary
    from sb3_adelta.experiments.sweep import load_records, run_sweep

    comp = COMPARISONS[name]
    scale = comp.quick if quick else comp.full
    folder = Path(out) / (comp.name + ("-quick" if quick else ""))
    started = time.perf_counter()
    run_sweep(comparison_work, comparison_config(comp, quick), list(range(1, len(comp.controllers) + 1)),
              scale.seeds, folder, workers=workers, backend=backend, chunk_size=1, progress=progress)
    elapsed = time.perf_counter() - started
    rows = comparison_rows(comp, load_records(folder), scale.seeds)
    write_summary(folder, controllers=rows)
    return write_atomic(folder / "report.md", comparison_report(comp, quick, rows, elapsed))
