"""The thesis's experiments by name: ``sb3-adelta reproduce NAME`` runs a sweep at the thesis's scale
(or ``--quick``), then writes figures and a ``report.md`` with our numbers beside the thesis's.

Every reproduction fits each sample set together with its mirror image (:mod:`sb3_adelta.symmetry`)
unless asked not to (``symmetry=False``, ``--no-symmetry``: the thesis's own protocol), and reports
the distribution over policies — median, quartiles, best — of success, mean |F| and lean, not only
means, because the thesis shows one controller and a mean hides how its peers spread. A *study*
runs several reproductions and compares them (the K study: K ∈ {1.5, 2, 3} at ±50 N).
"""

from __future__ import annotations

import copy
import json
import time
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from .experiments import sweep_config, sweep_work
from .reports import force_curve, our_numbers, policy_spreads, write_report


@dataclass(frozen=True)
class Scale:
    sizes: tuple[int, ...]
    repeats: int
    eval_episodes: int
    horizon: int | None = None  # None: the env's limit (15000 pendulum, 72000 bicycle)


@dataclass(frozen=True)
class Reproduction:
    """One thesis experiment: what to train, how to test, and what the thesis reported."""

    name: str
    title: str
    algo: str
    env_id: str
    full: Scale
    quick: Scale
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    eval_env_kwargs: dict[str, Any] = field(default_factory=dict)
    eval_options: dict[str, Any] = field(default_factory=dict)  # e.g. every test episode from (0, 0)
    hyperparams: dict[str, Any] = field(default_factory=dict)
    thesis: dict[str, Any] = field(default_factory=dict)  # metric → the thesis's number (and where)
    reference: bool = False  # also test the same policies on the training env (the transfer's yardstick)

    @cached_property
    def bicycle(self) -> bool:
        """A bicycle experiment (success is reaching the goal; 72000-step episodes)."""
        from .envs.bicycle import BicycleVectorEnv

        return isinstance(gym.make_vec(self.env_id, num_envs=1, vectorization_mode="vector_entry_point").unwrapped,
                          BicycleVectorEnv)

    def config(self, scale: Scale, symmetry: bool = True, reference: bool = False) -> dict[str, Any]:
        """The sweep config; ``reference``: tested on the training env instead of ``eval_env_kwargs``.

        Without symmetry it is the thesis's protocol: the samples alone, with the settings the shipped
        YAML tuned for the mirrored fit undone (ridge back to 0, Δ0 back to the registered 32 levels),
        for those help only with the mirror (measured at ±50 N: median |F| 7.7 N and a 78 mrad lean).
        """
        hyperparams, env_kwargs = {**self.hyperparams, "symmetry": "mirror" if symmetry else None}, self.env_kwargs
        if not symmetry:
            hyperparams, env_kwargs = _thesis_protocol(self.algo, self.env_id, hyperparams, env_kwargs)
        return sweep_config(self.algo, self.env_id, scale.eval_episodes, scale.horizon, hyperparams,
                            env_kwargs, {} if reference else self.eval_env_kwargs, self.eval_options or None)


def _thesis_protocol(algo: str, env_id: str, hyperparams: dict[str, Any],
                     env_kwargs: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Undo what the YAML entry tunes beyond the thesis: a ridge, and a Δ0 other than the registered one."""
    from .registration import INITIAL_DELTA
    from .zoo import resolve

    entry = resolve("lspi" if algo == "dqn" else algo, env_id)  # the sweeps' Q-learning/ER takes LSPI's env
    if algo != "dqn" and entry.get("ridge"):
        hyperparams = {**hyperparams, "ridge": 0.0}
    if "initial_delta" in entry["env_kwargs"]:
        env_kwargs = {**env_kwargs, "initial_delta": INITIAL_DELTA}
    return hyperparams, env_kwargs


@dataclass(frozen=True)
class Study:
    """Several reproductions compared side by side (one curve each)."""

    name: str
    title: str
    members: tuple[tuple[str, str], ...]  # (label, reproduction name)


PENDULUM_SIZES = (50, 100, 150, 200, 250, 300, 400, 600, 800, 1000)
_PQ = Scale((100, 800), repeats=3, eval_episodes=10, horizon=3000)
_AD100 = {"max_force": 100.0}
_TRANSFER = {"max_force": 25600.0, "resolution": 65536}
_ONE = Scale((1000,), 3, 10, 3000)


def _pendulum(name: str, title: str, algo: str, thesis: dict[str, Any], env_id: str = "AdaptiveDeltaPendulum-v0",
              sizes: tuple[int, ...] = PENDULUM_SIZES, quick: Scale = _PQ, **kwargs: Any) -> Reproduction:
    return Reproduction(name, title, algo, env_id, Scale(sizes, 100, 100), quick, thesis=thesis, **kwargs)


REPRODUCTIONS: dict[str, Reproduction] = {r.name: r for r in [
    _pendulum("pendulum-lspi-50", "LSPI, adaptive delta, ±50 N (Figs 5.8–5.10, 5.23–5.24)", "lspi",
              {"mean_abs_action": (2.6562, "Fig. 5.10"), "success_size": (800, "§5.1.5")}),
    _pendulum("pendulum-lspi-100", "LSPI, adaptive delta, ±100 N (Figs 5.11–5.13, 5.25–5.26)", "lspi",
              {"mean_abs_action": (3.2352, "Fig. 5.13"), "success_size": (800, "§5.1.5")}, env_kwargs=_AD100),
    _pendulum("pendulum-fqi-50", "Fitted Q iteration (N = 20), adaptive delta, ±50 N (§5.1.7)", "fqi",
              {"mean_abs_action": (4.4526, "Fig. 5.34"), "success_size": (350, "§5.1.7")}),
    _pendulum("pendulum-fqi-100", "Fitted Q iteration (N = 20), adaptive delta, ±100 N (§5.1.7)", "fqi",
              {"mean_abs_action": (4.8124, "Fig. 5.37"), "success_size": (150, "§5.1.7")}, env_kwargs=_AD100),
    _pendulum("pendulum-qer-50", "Q-learning/ER, adaptive delta, ±50 N (§5.1.6)", "dqn", {}),
    _pendulum("pendulum-qer-100", "Q-learning/ER, adaptive delta, ±100 N (Figs 5.27–5.31)", "dqn",
              {"mean_abs_action": (3.2352, "Fig. 5.29")}, env_kwargs=_AD100),
    _pendulum("pendulum-3action-50", "LSPI, the 3-action controller, ±50 N (Figs 5.45–5.47)", "lspi",
              {"mean_abs_action": (8.44, "Fig. 5.47")}, env_id="DiscretePendulum-v0"),
    _pendulum("pendulum-3action-100", "LSPI, the 3-action controller, ±100 N (Figs 5.48–5.50)", "lspi",
              {"mean_abs_action": (51.0133, "Fig. 5.50")}, env_id="DiscretePendulum-v0", env_kwargs=_AD100),
    _pendulum("pendulum-transfer-25600", "LSPI trained at ±100 N / 2^8, run at ±25600 N / 2^16 from (0, 0) "
              "(Figs 5.14–5.16)", "lspi", {"mean_abs_action": (3.1367, "Fig. 5.16")}, sizes=(1000,), quick=_ONE,
              env_kwargs=_AD100, eval_env_kwargs=_TRANSFER, eval_options={"state": [0.0, 0.0]}, reference=True),
    _pendulum("pendulum-transfer-25600-random", "LSPI trained at ±100 N / 2^8, run at ±25600 N / 2^16 from random "
              "starts", "lspi", {"mean_abs_action": (3.1367, "Fig. 5.16")}, sizes=(1000,), quick=_ONE,
              env_kwargs=_AD100, eval_env_kwargs=_TRANSFER, reference=True),
    *[_pendulum(f"pendulum-noise-{noise}", f"LSPI ±100 N controller under noise ±{noise} N (Figs 5.17–5.22)", "lspi",
                {"mean_abs_action": (value, fig)}, sizes=(1000,), quick=_ONE,
                env_kwargs=_AD100, eval_env_kwargs={"noise": float(noise)})
      for noise, value, fig in ((20, 6.0767, "Fig. 5.18"), (50, 14.6652, "Fig. 5.20"), (100, 31.0365, "Fig. 5.22"))],
    *[_pendulum(f"pendulum-lspi-50-k{k:g}", f"LSPI, adaptive delta, ±50 N, K = {k:g} (§5.1: K ≈ 1.5 did slightly "
                "better than 2)", "lspi", {"mean_abs_action": (2.6562, "Fig. 5.10, K = 2")}, env_kwargs={"K": k})
      for k in (1.5, 3.0)],
    Reproduction("bicycle-lspi", "LSPI, adaptive delta bicycle (Figs 5.51–5.57)", "lspi", "AdaptiveDeltaBicycle-v0",
                 Scale((1000, 3000, 6000, 9000, 12000, 15000), 100, 100), Scale((15000,), 2, 4),
                 thesis={"success_rate": (0.9756, "§5.2.1, 15000 episodes"),
                         "crash_rate": (0.0138, "§5.2.1, 15000 episodes"),
                         "balancing_steps": (71231, "§5.2.1, 15000 episodes")}),
    Reproduction("bicycle-fqi", "Fitted Q iteration (N = 50), adaptive delta bicycle (Figs 5.58–5.63)", "fqi",
                 "AdaptiveDeltaBicycle-v0", Scale((1000, 3000, 6000, 9000, 12000, 15000), 100, 100),
                 Scale((15000,), 2, 4), thesis={}),
]}

STUDIES: dict[str, Study] = {s.name: s for s in [
    Study("pendulum-k-study", "LSPI at ±50 N with K = 1.5, 2 and 3 (symmetry on)",
          (("K = 1.5", "pendulum-lspi-50-k1.5"), ("K = 2", "pendulum-lspi-50"), ("K = 3", "pendulum-lspi-50-k3"))),
]}


def scale_of(reproduction: Reproduction, quick: bool) -> Scale:
    return reproduction.quick if quick else reproduction.full


def _get(name: str) -> Reproduction:
    if name not in REPRODUCTIONS:
        raise ValueError(f"unknown reproduction {name!r}; valid: {', '.join(NAMES)}")
    return REPRODUCTIONS[name]


def folder_of(name: str, quick: bool, symmetry: bool, out: str | Path) -> Path:
    """Where a reproduction keeps its sweep: ``out/NAME[-nosym][-quick]``."""
    return Path(out) / (name + ("" if symmetry else "-nosym") + ("-quick" if quick else ""))


# ---------------------------------------------------------------------------- reproductions
def _sweep(rep: Reproduction, scale: Scale, folder: Path, symmetry: bool, reference: bool, workers: int | None,
           backend: str, progress: bool, base_seed: int) -> list[dict[str, Any]]:
    from .sweep import load_records, run_sweep

    run_sweep(sweep_work, rep.config(scale, symmetry, reference), scale.sizes, scale.repeats, folder,
              base_seed=base_seed, workers=workers, backend=backend, progress=progress)
    return load_records(folder)


def run_reproduction(name: str, quick: bool = False, out: str | Any = "reproductions", workers: int | None = None,
                     backend: str = "process", progress: bool = True, base_seed: int = 0,
                     symmetry: bool = True) -> Path:
    """Run (or resume) one named reproduction or study; write figures and ``report.md``; return the report.

    :param symmetry: fit each sample set with its mirror image (False: the thesis's protocol, see
        :meth:`Reproduction.config`); the results go to ``out/NAME`` or ``out/NAME-nosym`` (``-quick``
        appended at quick scale).
    """
    from . import plots
    from .sweep import aggregate, success_distribution

    if name in COMPARISONS:
        return run_comparison(quick, out, progress, name, workers, backend)
    if name in STUDIES:
        return run_study(STUDIES[name], quick, out, workers, backend, progress, base_seed)
    rep = _get(name)
    scale = scale_of(rep, quick)
    folder = folder_of(name, quick, symmetry, out)
    started = time.perf_counter()
    records = _sweep(rep, scale, folder, symmetry, False, workers, backend, progress, base_seed)
    reference = (_sweep(rep, scale, folder / "reference", symmetry, True, workers, backend, progress, base_seed)
                 if rep.reference else None)
    elapsed = time.perf_counter() - started
    agg = aggregate(records)
    bicycle = rep.bicycle
    horizon = scale.horizon or (72000 if bicycle else 15000)
    metrics = (["success", "crashed", "balancing_steps", "steps_to_goal", "closest_distance", "discounted_return"]
               if bicycle else ["success", "balancing_steps"])
    title = f"{rep.title}{'' if symmetry else ', no symmetry'}"
    figures = [plots.plot_sweep(agg, m, folder / f"{m}.png", title, horizon=horizon) for m in metrics]
    if not bicycle:
        figures.append(plots.plot_curves([force_curve(records)], folder / "mean_abs_action.png",
                                         f"{title}: median over the policies that succeeded in every episode",
                                         "mean |F| (N)", band="quartiles over policies"))
    near = 6000 if bicycle else 250  # the sizes of the thesis's Figs 5.42–5.44 and 5.57
    size = min(agg, key=lambda s: abs(s - near))
    counts, edges = success_distribution(records, size)
    figures.append(plots.plot_success_distribution(counts, edges, folder / "success_distribution.png",
                                                   f"{title}: policy success rate at {size} episodes"))
    ours = our_numbers(rep, records, agg)
    largest = max(agg)
    spreads = policy_spreads(records, largest)
    summary = {"aggregate": {str(k): v for k, v in agg.items()}, "ours": ours, "elapsed_s": elapsed,
               "symmetry": symmetry, "policies": {k: vars(v) for k, v in spreads.items() if v is not None}}
    if reference is not None:
        summary["reference"] = {k: vars(v) for k, v in policy_spreads(reference, largest).items() if v is not None}
    (folder / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    report = folder / "report.md"
    report.write_text(write_report(rep, scale, quick, symmetry, records, agg, ours, figures, elapsed, reference))
    return report


# ---------------------------------------------------------------------------- studies
def run_study(study: Study, quick: bool = False, out: str | Any = "reproductions", workers: int | None = None,
              backend: str = "process", progress: bool = True, base_seed: int = 0) -> Path:
    """Run every member reproduction (reusing their folders), then compare them in one report."""
    from . import plots
    from .sweep import aggregate, load_records

    started = time.perf_counter()
    members = []
    for label, name in study.members:
        run_reproduction(name, quick, out, workers, backend, progress, base_seed)
        records = load_records(folder_of(name, quick, True, out))
        members.append((label, name, records, aggregate(records)))
    elapsed = time.perf_counter() - started
    folder = Path(out) / (study.name + ("-quick" if quick else ""))
    folder.mkdir(parents=True, exist_ok=True)
    success = [plots.sweep_curve(agg, "success", label, (0.0, 1.0)) for label, _, _, agg in members]
    forces = [force_curve(records, label) for label, _, records, _ in members]
    figures = [
        plots.plot_curves(success, folder / "success.png", f"{study.title}: probability of success",
                          plots.METRIC_LABELS["success"], ylim=(-0.02, 1.02)),
        plots.plot_curves(forces, folder / "mean_abs_action.png",
                          f"{study.title}: mean |F| of the policies that succeeded in every episode",
                          "mean |F| (N), median", band="quartiles"),
    ]
    lines = [f"# {study.name}: {study.title}", "",
             f"`sb3-adelta reproduce {study.name}{' --quick' if quick else ''}` runs "
             f"{', '.join(f'`{n}`' for _, n, _, _ in members)} (each resumable on its own) and compares them; "
             f"{elapsed:.0f} s for the units run in this call.", "",
             "| episodes | " + " | ".join(f"{label}: success | {label}: median \\|F\\| (N)" for label, *_ in members)
             + " |", "|---|" + "---|---|" * len(members)]
    for size in sorted(members[0][3]):
        cells = [str(size)]
        for _, _, records, agg in members:
            ok = policy_spreads(records, size)["mean_abs_action"] if size in agg else None
            cells += [f"{agg[size]['success']:.4g} ± {agg[size]['success_ci']:.2g}" if size in agg else "n/a",
                      f"{ok.median:.4g}" if ok else "n/a"]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Success: mean over sample sets ± 95 % CI; \\|F\\|: median over the policies that succeeded in every "
              "test episode.", "", *[f"![{p.stem}]({p.name})" for p in figures]]
    report = folder / "report.md"
    report.write_text("\n".join(lines) + "\n")
    return report


# ---------------------------------------------------------------------------- front ends compared
@dataclass(frozen=True)
class Comparison:
    """Several controllers of one plant, each trained from a few seeds and tested on the same starts."""

    name: str
    title: str
    controllers: tuple[tuple[str, str, str], ...]  # (label, algo, env id)
    variables: tuple[tuple[str, str, str], ...]  # per action variable: (key, label, unit)
    quick: tuple[int, int, int]  # seeds, test episodes, horizon
    full: tuple[int, int, int]
    quick_timesteps: dict[str, int]  # per algo, at quick scale (default: the YAML's n_timesteps)
    notes: str


COMPARISONS: dict[str, Comparison] = {c.name: c for c in [
    Comparison(
        "pendulum-comparison", "adaptive delta vs 3 actions vs continuous, at equal success",
        (("adaptive delta (LSPI)", "lspi", "AdaptiveDeltaPendulum-v0"),
         ("3 actions (LSPI)", "lspi", "DiscretePendulum-v0"),
         ("continuous (SAC)", "sac", "ContinuousPendulum-v0")),
        (("", "F", "N"),), (2, 10, 3000), (5, 50, 15000), {"sac": 2000},
        "±50 N, noise ±10 N. Thesis (single runs): adaptive delta 2.6562 N (Fig. 5.10), 3 actions 8.44 N "
        "(Fig. 5.47); the thesis has no continuous baseline."),
    Comparison(
        "bicycle-comparison", "adaptive delta vs 5 actions vs continuous on the bicycle",
        (("adaptive delta (LSPI)", "lspi", "AdaptiveDeltaBicycle-v0"),
         ("5 actions (LSPI)", "lspi", "DiscreteBicycle-v0"),
         ("continuous (SAC)", "sac", "ContinuousBicycle-v0"),
         ("adaptive delta (DQN)", "dqn", "AdaptiveDeltaBicycle-v0")),
        (("tau", "τ", "N·m"), ("d", "d", "m")), (2, 4, 3000), (5, 50, 72000), {"sac": 2000, "dqn": 2000},
        "Noise ±0.02 m on d, starts upright heading north, the goal 1 km east. Success is reaching the "
        "goal; the thesis compares no baselines on the bicycle."),
]}
COMPARISON = "pendulum-comparison"  # the first comparison, kept under its old constant
NAMES = (*REPRODUCTIONS, *STUDIES, *COMPARISONS)
SMOOTHNESS = ("mean_abs_action", "action_tv", "switch_rate")  # per action variable, then CAPS


def _physical_scale(venv: gym.vector.VectorEnv) -> np.ndarray:
    """Physical units per unit of the base env's action (SAC acts in [-1, 1]; the others physically)."""
    cfg = venv.unwrapped.config
    return np.atleast_1d(np.asarray(getattr(cfg, "force_scale", None) or cfg.scale, dtype=np.float64))


def _column(metric: str, key: str) -> str:
    """A smoothness metric's record key for one action variable (no suffix for a single variable)."""
    return f"{metric}_{key}" if key else metric


def comparison_work(config: dict[str, Any], units: list[Any]) -> list[dict[str, Any]]:
    """Train and test one controller per unit: ``unit.size`` numbers the controller (from 1) and
    ``unit.repeat`` is its training seed (test seed ``10000 + repeat``, the same starts for every
    controller). The smoothness metrics are means over the test episodes that stayed up for the
    whole horizon (None when none did)."""
    from . import zoo
    from .evaluation import evaluate_episodes

    records = []
    for u in units:
        label, algo, env_id = config["controllers"][u.size - 1]
        started = time.perf_counter()
        # a deep copy: SB3 writes into policy_kwargs, and the config is shared by the units of a chunk
        hyperparams = copy.deepcopy(config["hyperparams"][u.size - 1])
        model, n_timesteps, env_kwargs = zoo.make_model(algo, env_id, hyperparams, u.repeat)
        model.learn(n_timesteps, progress_bar=False)
        venv = gym.make_vec(env_id, num_envs=config["n_test"], vectorization_mode="vector_entry_point", **env_kwargs)
        try:
            r = evaluate_episodes(model, venv, seed=10_000 + u.repeat, horizon=config["horizon"])
            scale = _physical_scale(venv)
        finally:
            venv.close()
        up = ~r.crashed & (r.balancing_steps >= config["horizon"])  # stayed up for the whole horizon
        rec: dict[str, Any] = {"size": u.size, "repeat": u.repeat, "seed": u.seed, "controller": label,
                               "success_rate": float(r.success.mean()), "crash_rate": float(r.crashed.mean())}
        any_up = bool(up.any())
        for j, key in enumerate(config["variables"]):
            for metric, values, unit in (("mean_abs_action", r.mean_abs_action, scale[j]),
                                         ("action_tv", r.action_tv_per_second, scale[j]),
                                         ("switch_rate", r.switch_rate, 1.0)):
                rec[_column(metric, key)] = float(values[up, j].mean()) * unit if any_up else None
        rec["caps_smoothness"] = float(r.caps_smoothness[up].mean()) if any_up else None
        rec["seconds"] = time.perf_counter() - started
        records.append(rec)
    return records


def comparison_config(comp: Comparison, quick: bool) -> dict[str, Any]:
    """The sweep config of a comparison: its controllers with their resolved hyperparameters, so a
    resumed comparison refuses to mix results of changed YAML entries."""
    from . import zoo

    _, n_test, horizon = comp.quick if quick else comp.full
    hyperparams = []
    for _, algo, env_id in comp.controllers:
        hp = zoo.resolve(algo, env_id)
        if quick and algo in comp.quick_timesteps:
            hp["n_timesteps"] = comp.quick_timesteps[algo]
        hyperparams.append(hp)
    return {"comparison": comp.name, "controllers": [list(c) for c in comp.controllers], "hyperparams": hyperparams,
            "variables": [key for key, _, _ in comp.variables], "n_test": n_test, "horizon": horizon}


def run_comparison(quick: bool = False, out: str | Any = "reproductions", progress: bool = True,
                   name: str = COMPARISON, workers: int | None = None, backend: str = "process") -> Path:
    """The controllers of comparison ``name`` on the same plant, compared at equal success.

    Each controller is trained from several seeds and tested on the same starts and noise; the
    smoothness metrics (mean |action| per variable, its total variation and switch rate, CAPS) are
    averaged over the test episodes that stayed up for the whole horizon, so every controller is
    measured doing the same job. The (controller, seed) pairs run as the units of a sweep
    (:func:`sb3_adelta.sweep.run_sweep`): on every core, and a killed comparison resumes.
    """
    from .evaluation import mean_ci
    from .sweep import load_records, run_sweep

    comp = COMPARISONS[name]
    n_seeds, n_test, horizon = comp.quick if quick else comp.full
    folder = Path(out) / (comp.name + ("-quick" if quick else ""))
    columns = [_column(m, key) for key, _, _ in comp.variables for m in SMOOTHNESS]
    metrics = ("success_rate", "crash_rate", *columns, "caps_smoothness")
    started = time.perf_counter()
    run_sweep(comparison_work, comparison_config(comp, quick), list(range(1, len(comp.controllers) + 1)), n_seeds,
              folder, workers=workers, backend=backend, chunk_size=1, progress=progress)
    elapsed = time.perf_counter() - started
    records = load_records(folder)
    rows = []
    for i, (label, _, env_id) in enumerate(comp.controllers, 1):
        mine = [r for r in records if r["size"] == i and r["repeat"] < n_seeds]
        values = {m: [r[m] for r in mine if r[m] is not None] for m in metrics}
        rows.append((label, env_id, {m: mean_ci(v) if v else (float("nan"), float("nan")) for m, v in values.items()}))
    (folder / "summary.json").write_text(json.dumps({label: v for label, _, v in rows}, indent=2) + "\n")
    header = ["controller", "success", "crash"]
    for _, var, unit in comp.variables:
        header += [f"mean \\|{var}\\| ({unit})", f"total variation of {var} ({unit}/s)", f"switch rate of {var}"]
    header.append("CAPS")
    lines = [
        f"# {comp.name}: {comp.title}", "",
        f"`sb3-adelta reproduce {comp.name}{' --quick' if quick else ''}` — each controller trained from "
        f"{n_seeds} seeds with the shipped hyperparams/<algo>.yml"
        + "".join(f", {algo} {steps} steps" for algo, steps in comp.quick_timesteps.items() if quick)
        + f", tested on {n_test} episodes of {horizon} steps. Smoothness is averaged over the episodes that stayed "
        f"up for the whole horizon; ± is the 95 % CI over seeds. {elapsed:.0f} s for the units run in this call.",
        "",
        "| " + " | ".join(header) + " |", "|" + "---|" * len(header),
    ]
    for label, _, v in rows:
        cells = [f"{v[m][0]:.4g} ± {v[m][1]:.2g}" for m in metrics]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += ["", comp.notes, ""]
    report = folder / "report.md"
    report.write_text("\n".join(lines))
    return report
