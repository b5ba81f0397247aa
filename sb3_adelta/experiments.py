"""The thesis's statistical experiments (§5.1.5–5.1.9, §5.2.1–5.2.2) as sweeps and named reproductions.

A sweep trains one policy per unit (training-set size × independent sample set) and evaluates it
on many episodes. :func:`sweep_work` is the unit of work :func:`sb3_adelta.sweep.run_sweep`
schedules: it trains every unit of a chunk (LSPI, FQI or linear Q-learning with experience replay on
the same random episodes) and evaluates all of their policies together in one batched rollout
(:func:`sb3_adelta.rollout.evaluate_linear_policies`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

SWEEP_ALGOS = ("lspi", "fqi", "dqn")
COMPARISON = "pendulum-comparison"

# Q-learning/ER (thesis §5.1.6) on a fixed set of random episodes: SB3 DQN's gradient steps
# (Huber loss, Adam, gradient clipping, a target copy every interval) on a replay buffer holding
# exactly those samples — and, with symmetry, their mirror images — with the linear Q of
# LinearDQNPolicy on the thesis basis.
QER_DEFAULTS: dict[str, Any] = {
    "learning_rate": 0.001, "batch_size": 32, "n_updates": 10000, "target_update_interval": 250, "gamma": 0.95,
    "symmetry": "mirror",
}


def sweep_config(algo: str, env_id: str, eval_episodes: int, horizon: int | None = None,
                 hyperparams: dict[str, Any] | None = None, env_kwargs: dict[str, Any] | None = None,
                 eval_env_kwargs: dict[str, Any] | None = None, eval_options: dict[str, Any] | None = None,
                 gamma_eval: float | None = None) -> dict[str, Any]:
    """The JSON-able description of a sweep (stored with its results; a resume must match it).

    Training hyperparameters and env kwargs start from the shipped ``hyperparams/<algo>.yml``
    entry (``dqn``: the Q-learning/ER defaults, with the LSPI entry's env kwargs) and
    ``hyperparams``/``env_kwargs`` override them; ``eval_env_kwargs`` and ``eval_options`` change the
    test env and its starts only (the noise and transfer experiments).
    """
    from . import zoo

    if algo not in SWEEP_ALGOS:
        raise ValueError(f"unknown sweep algorithm {algo!r}; valid: {', '.join(SWEEP_ALGOS)}")
    if env_id not in zoo.ENV_IDS or env_id.startswith("Continuous"):
        valid = [e for e in zoo.ENV_IDS if not e.startswith("Continuous")]
        raise ValueError(f"env must be one of {', '.join(valid)} (a Discrete front end), got {env_id!r}")
    if isinstance(eval_episodes, bool) or not isinstance(eval_episodes, int) or eval_episodes < 1:
        raise ValueError(f"eval_episodes must be an integer >= 1, got {eval_episodes!r}")
    if horizon is not None and (isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 1):
        raise ValueError(f"horizon must be an integer >= 1, got {horizon!r}")
    if algo == "dqn":
        unknown = set(hyperparams or {}) - set(QER_DEFAULTS)
        if unknown:
            raise ValueError(f"unknown dqn sweep hyperparameters {sorted(unknown)}; valid: {', '.join(QER_DEFAULTS)}")
        hp = {**QER_DEFAULTS, **(hyperparams or {})}
        base_kwargs = zoo.resolve("lspi", env_id)["env_kwargs"]
    else:
        hp = zoo.resolve(algo, env_id, params=hyperparams)
        base_kwargs = hp.pop("env_kwargs")
        for key in ("n_timesteps", "policy", "n_episodes"):
            hp.pop(key, None)
    train_kwargs = {**base_kwargs, **(env_kwargs or {})}
    gamma = float(hp["gamma"]) if gamma_eval is None else float(gamma_eval)
    return {
        "algo": algo, "env_id": env_id, "hyperparams": hp, "env_kwargs": train_kwargs,
        "eval_env_kwargs": {**train_kwargs, **(eval_env_kwargs or {})}, "eval_options": eval_options or {},
        "eval_episodes": int(eval_episodes), "horizon": horizon, "gamma": gamma,
    }


def train_units(config: dict[str, Any], units: list[Any]) -> list[tuple[Any, NDArray, NDArray]]:
    """One policy per unit, each from ``unit.size`` random episodes drawn with ``unit.seed``:
    (basis, weights (A, k), bias (A,)) per unit, as a unit trained alone would give."""
    from .rollout import linear_weights

    algo, env_id, hp = config["algo"], config["env_id"], dict(config["hyperparams"])
    env = gym.make(env_id, **config["env_kwargs"])
    if algo == "dqn":
        return _q_learning_er(env, config, units, hp)
    from .fqi import FQI
    from .lspi import LSPI

    trained = []
    for u in units:  # a fit is whole-matrix work already; one sample set at a time
        model = (LSPI if algo == "lspi" else FQI)("LinearQPolicy", env, seed=u.seed, **hp)
        model.learn(0, n_episodes=u.size)
        trained.append(linear_weights(model))
    return trained


def train_unit(config: dict[str, Any], size: int, seed: int) -> tuple[Any, NDArray, NDArray]:
    """One policy from ``size`` random episodes: (basis, weights (A, k), bias (A,))."""
    from .sweep import Unit

    return train_units(config, [Unit(size, 0, seed)])[0]


def _q_learning_er(env: gym.Env, config: dict[str, Any], units: list[Any],
                   hp: dict[str, Any]) -> list[tuple[Any, NDArray, NDArray]]:
    """Linear Q-learning/ER (thesis §5.1.6) on each unit's random episodes, all units at once.

    The samples are those LSPI collects for the same unit (same vector env, same seed); with
    ``symmetry`` each set is augmented with its mirror image, as :class:`~sb3_adelta.buffers.MirroredReplayBuffer`
    augments SB3's buffer.
    """
    from .basis import make_basis
    from .qlearning import linear_q_learning
    from .symmetry import Mirror, mirror_of
    from .transitions import collect_random

    symmetry = hp.get("symmetry")
    mirror = None if symmetry in (None, False) else mirror_of(env) if symmetry in (True, "mirror") else (
        Mirror.from_config(symmetry).check(env.observation_space, env.action_space))
    collect = gym.make_vec(config["env_id"], num_envs=64, vectorization_mode="vector_entry_point",
                           **config["env_kwargs"])
    samples = []
    for u in units:
        t = collect_random(collect, n_episodes=u.size, seed=u.seed)
        samples.append(t if mirror is None else t.augmented(mirror))
    collect.close()
    basis = make_basis(None, env)
    weights, bias = linear_q_learning(
        samples, basis, int(env.action_space.n), gamma=float(hp["gamma"]), learning_rate=float(hp["learning_rate"]),
        batch_size=int(hp["batch_size"]), n_updates=int(hp["n_updates"]),
        target_update_interval=int(hp["target_update_interval"]), seeds=[u.seed for u in units],
    )
    return [(basis, w, b) for w, b in zip(weights, bias, strict=True)]


def sweep_work(config: dict[str, Any], units: list[Any]) -> list[dict[str, Any]]:
    """Train every unit of a chunk, then evaluate all their policies in one batched rollout."""
    from .rollout import evaluate_linear_policies

    trained = train_units(config, units)
    basis = trained[0][0]
    results = evaluate_linear_policies(
        config["env_id"], np.stack([w for _, w, _ in trained]), basis, config["eval_episodes"],
        seed=[u.seed for u in units], horizon=config["horizon"], gamma=config["gamma"],
        bias=np.stack([b for _, _, b in trained]), env_kwargs=config["eval_env_kwargs"],
        options=config["eval_options"] or None,
    )
    records = []
    for i, u in enumerate(units):
        per_episode = results.policy(i)
        records.append({"size": u.size, "repeat": u.repeat, "seed": u.seed,
                        **{k: v.tolist() for k, v in per_episode.items()}})
    return records


# ---------------------------------------------------------------------------- reproductions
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
    hyperparams: dict[str, Any] = field(default_factory=dict)
    thesis: dict[str, Any] = field(default_factory=dict)  # metric → the thesis's number (and where)

    def config(self, scale: Scale) -> dict[str, Any]:
        return sweep_config(self.algo, self.env_id, scale.eval_episodes, scale.horizon, self.hyperparams,
                            self.env_kwargs, self.eval_env_kwargs)


PENDULUM_SIZES = (50, 100, 150, 200, 250, 300, 400, 600, 800, 1000)
_PQ = Scale((100, 800), repeats=3, eval_episodes=10, horizon=3000)
_AD100 = {"max_force": 100.0}


def _pendulum(name: str, title: str, algo: str, thesis: dict[str, Any], env_id: str = "AdaptiveDeltaPendulum-v0",
              sizes: tuple[int, ...] = PENDULUM_SIZES, quick: Scale = _PQ, **kwargs: Any) -> Reproduction:
    return Reproduction(name, title, algo, env_id, Scale(sizes, 100, 100), quick, thesis=thesis, **kwargs)


REPRODUCTIONS: dict[str, Reproduction] = {r.name: r for r in [
    _pendulum("pendulum-lspi-50", "LSPI, adaptive delta, ±50 N (Figs 5.8–5.10, 5.23–5.24)", "lspi",
              {"mean_abs_action": (2.6562, "Fig. 5.10"), "success_size": (800, "§5.1.5")}),
    _pendulum("pendulum-lspi-100", "LSPI, adaptive delta, ±100 N (Figs 5.11–5.13, 5.25–5.26)", "lspi",
              {"mean_abs_action": (3.2352, "Fig. 5.13"), "success_size": (800, "§5.1.5")}, env_kwargs=_AD100),
    _pendulum("pendulum-fqi-50", "Fitted Q iteration (N = 20), adaptive delta, ±50 N (§5.1.7)", "fqi",
              {"success_size": (350, "§5.1.7")}),
    _pendulum("pendulum-fqi-100", "Fitted Q iteration (N = 20), adaptive delta, ±100 N (§5.1.7)", "fqi",
              {"success_size": (150, "§5.1.7")}, env_kwargs=_AD100),
    _pendulum("pendulum-qer-50", "Q-learning/ER, adaptive delta, ±50 N (§5.1.6)", "dqn", {},
              quick=Scale((100, 800), 2, 5, 3000), hyperparams={"n_updates": 3000}),
    _pendulum("pendulum-qer-100", "Q-learning/ER, adaptive delta, ±100 N (Figs 5.27–5.31)", "dqn",
              {"mean_abs_action": (3.2352, "Fig. 5.29")}, env_kwargs=_AD100,
              quick=Scale((100, 800), 2, 5, 3000), hyperparams={"n_updates": 3000}),
    _pendulum("pendulum-3action-50", "LSPI, the 3-action controller, ±50 N (Figs 5.45–5.47)", "lspi",
              {"mean_abs_action": (8.44, "Fig. 5.47")}, env_id="DiscretePendulum-v0"),
    _pendulum("pendulum-3action-100", "LSPI, the 3-action controller, ±100 N (Figs 5.48–5.50)", "lspi",
              {"mean_abs_action": (51.0133, "Fig. 5.50")}, env_id="DiscretePendulum-v0", env_kwargs=_AD100),
    _pendulum("pendulum-transfer-25600", "LSPI trained at ±100 N / 2^8, run at ±25600 N / 2^16 (Figs 5.14–5.16)",
              "lspi", {"mean_abs_action": (3.1367, "Fig. 5.16")}, sizes=(1000,),
              quick=Scale((1000,), 3, 10, 3000), env_kwargs=_AD100,
              eval_env_kwargs={"max_force": 25600.0, "resolution": 65536}),
    *[_pendulum(f"pendulum-noise-{noise}", f"LSPI ±100 N controller under noise ±{noise} N (Figs 5.17–5.22)", "lspi",
                {"mean_abs_action": (value, fig)}, sizes=(1000,), quick=Scale((1000,), 3, 10, 3000),
                env_kwargs=_AD100, eval_env_kwargs={"noise": float(noise)})
      for noise, value, fig in ((20, 6.0767, "Fig. 5.18"), (50, 14.6652, "Fig. 5.20"), (100, 31.0365, "Fig. 5.22"))],
    Reproduction("bicycle-lspi", "LSPI, adaptive delta bicycle (Figs 5.51–5.57)", "lspi", "AdaptiveDeltaBicycle-v0",
                 Scale((1000, 3000, 6000, 9000, 12000, 15000), 100, 100), Scale((15000,), 2, 4),
                 thesis={"success_rate": (0.9756, "§5.2.1, 15000 episodes"),
                         "crash_rate": (0.0138, "§5.2.1, 15000 episodes"),
                         "balancing_steps": (71231, "§5.2.1, 15000 episodes")}),
    Reproduction("bicycle-fqi", "Fitted Q iteration (N = 50), adaptive delta bicycle (Figs 5.58–5.63)", "fqi",
                 "AdaptiveDeltaBicycle-v0", Scale((1000, 3000, 6000, 9000, 12000, 15000), 100, 100),
                 Scale((15000,), 2, 4), thesis={}),
]}


def scale_of(reproduction: Reproduction, quick: bool) -> Scale:
    return reproduction.quick if quick else reproduction.full


def _get(name: str) -> Reproduction:
    if name not in REPRODUCTIONS:
        raise ValueError(f"unknown reproduction {name!r}; valid: {', '.join([*REPRODUCTIONS, COMPARISON])}")
    return REPRODUCTIONS[name]


def our_numbers(reproduction: Reproduction, records: list[dict[str, Any]], agg: dict[int, dict[str, float]],
                confidence: float = 0.95) -> dict[str, tuple[str, str]]:
    """Per thesis metric: (our number as text, how it was measured)."""
    from .evaluation import mean_ci

    largest = max(agg)
    out: dict[str, tuple[str, str]] = {}
    for metric in reproduction.thesis:
        if metric == "mean_abs_action":
            # the thesis shows one successful controller; ours: every policy at the largest size that
            # balanced in all its test episodes, mean ± CI over those policies
            rows = [r for r in records if r["size"] == largest and all(r["success"])]
            values = [float(np.mean(r["mean_abs_action"])) for r in rows]
            if values:
                m, ci = mean_ci(values, confidence)
                out[metric] = (f"{m:.4f} ± {ci:.4f}", f"{len(values)} always-successful policies at {largest} episodes")
            else:
                out[metric] = ("n/a", f"no policy at {largest} episodes succeeded in every test episode")
        elif metric == "success_size":
            reached = [s for s in sorted(agg) if agg[s]["success"] >= 0.95]
            out[metric] = (str(reached[0]) if reached else f"> {largest}",
                           "smallest size with mean success ≥ 95 %")
        else:
            key = {"success_rate": "success", "crash_rate": "crashed"}.get(metric, metric)
            size = 15000 if 15000 in agg else largest
            m, ci = agg[size][key], agg[size][f"{key}_ci"]
            out[metric] = (f"{m:.4f} ± {ci:.4f}", f"at {size} episodes")
    return out


METRIC_LABELS = {
    "success": "probability of success", "balancing_steps": "balancing steps", "crashed": "probability of crash",
    "steps_to_goal": "steps to the goal", "closest_distance": "closest distance to the goal (m)",
    "discounted_return": "discounted reward", "mean_abs_action": "mean |action|",
}


def run_reproduction(name: str, quick: bool = False, out: str | Any = "reproductions", workers: int | None = None,
                     backend: str = "process", progress: bool = True, base_seed: int = 0) -> Path:
    """Run (or resume) one named reproduction; write figures and ``report.md``; return the report."""
    import json
    import time

    from . import plots
    from .sweep import aggregate, load_records, run_sweep, success_distribution

    if name == COMPARISON:
        return run_comparison(quick, out, progress)
    rep = _get(name)
    scale = scale_of(rep, quick)
    folder = Path(out) / (name + ("-quick" if quick else ""))
    started = time.perf_counter()
    run_sweep(sweep_work, rep.config(scale), scale.sizes, scale.repeats, folder, base_seed=base_seed,
              workers=workers, backend=backend, progress=progress)
    elapsed = time.perf_counter() - started
    records = load_records(folder)
    agg = aggregate(records)
    bicycle = "Bicycle" in rep.env_id
    metrics = (["success", "crashed", "balancing_steps", "steps_to_goal", "closest_distance", "discounted_return"]
               if bicycle else ["success", "balancing_steps", "mean_abs_action"])
    figures = [plots.plot_sweep(agg, m, folder / f"{m}.png", f"{rep.title}", METRIC_LABELS[m]) for m in metrics]
    near = 6000 if bicycle else 250  # the sizes of the thesis's Figs 5.42–5.44 and 5.57
    size = min(agg, key=lambda s: abs(s - near))
    counts, edges = success_distribution(records, size)
    figures.append(plots.plot_success_distribution(counts, edges, folder / "success_distribution.png",
                                                   f"{rep.title}: policy success rate at {size} episodes"))
    ours = our_numbers(rep, records, agg)
    (folder / "summary.json").write_text(json.dumps({"aggregate": {str(k): v for k, v in agg.items()},
                                                      "ours": ours, "elapsed_s": elapsed}, indent=2) + "\n")
    report = folder / "report.md"
    table = [m for m in METRIC_LABELS if any(m in row for row in agg.values())]  # every aggregated metric
    report.write_text(_report(rep, scale, quick, agg, ours, figures, elapsed, table))
    return report


def _report(rep: Reproduction, scale: Scale, quick: bool, agg: dict[int, dict[str, float]],
            ours: dict[str, tuple[str, str]], figures: list[Path], elapsed: float, metrics: list[str]) -> str:
    horizon = scale.horizon or ("72000" if "Bicycle" in rep.env_id else "15000")
    lines = [
        f"# {rep.name}: {rep.title}", "",
        f"`sb3-adelta reproduce {rep.name}{' --quick' if quick else ''}` — {rep.algo} on `{rep.env_id}` "
        f"{rep.env_kwargs or ''}{', tested with ' + str(rep.eval_env_kwargs) if rep.eval_env_kwargs else ''}; "
        f"sizes {list(scale.sizes)} episodes × {scale.repeats} sample sets × {scale.eval_episodes} test episodes "
        f"of up to {horizon} steps; {elapsed:.0f} s for the units run in this call.", "",
    ]
    if quick:
        lines += ["*Quick scale: far fewer sample sets and test episodes than the thesis; the numbers are "
                  "indicative only.*", ""]
    if rep.thesis:
        lines += ["| metric | ours | thesis | how ours is measured |", "|---|---|---|---|"]
        for metric, (value, where) in rep.thesis.items():
            lines.append(f"| {metric} | {ours[metric][0]} | {value} ({where}) | {ours[metric][1]} |")
        lines.append("")
    header = ["episodes", "units", *metrics]
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for size in sorted(agg):
        row = agg[size]
        cells = [str(size), str(int(row["units"]))]
        for m in metrics:
            cells.append(f"{row[m]:.4g} ± {row[m + '_ci']:.2g}" if m in row else "n/a")
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Means over sample sets with 95 % confidence half-widths (Student t).", ""]
    lines += [f"![{p.stem}]({p.name})" for p in figures]
    return "\n".join(lines) + "\n"


COMPARED = (  # (label, algo, env id): one ±50 N pendulum, three front ends
    ("adaptive delta (LSPI)", "lspi", "AdaptiveDeltaPendulum-v0"),
    ("3 actions (LSPI)", "lspi", "DiscretePendulum-v0"),
    ("continuous (SAC)", "sac", "ContinuousPendulum-v0"),
)
SMOOTHNESS = ("mean_abs_action", "action_tv", "switch_rate", "caps_smoothness")


def run_comparison(quick: bool = False, out: str | Any = "reproductions", progress: bool = True) -> Path:
    """Adaptive delta vs 3 actions vs continuous SAC on the same pendulum, compared at equal success.

    Each controller is trained from several seeds and tested on the same starts and noise; the
    smoothness metrics (mean |F|, total variation, switch rate, CAPS) are averaged over the test
    episodes that balanced for the whole horizon, so every controller is measured doing the same job.
    """
    import json
    import time

    from . import zoo
    from .evaluation import evaluate_episodes, mean_ci

    seeds, n_test, horizon = (range(2), 10, 3000) if quick else (range(5), 50, 15000)
    folder = Path(out) / (COMPARISON + ("-quick" if quick else ""))
    folder.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    rows = []
    for label, algo, env_id in COMPARED:
        per_seed: dict[str, list[float]] = {m: [] for m in ("success_rate", *SMOOTHNESS)}
        for seed in seeds:
            hp = zoo.resolve(algo, env_id)
            if quick and algo == "sac":
                hp["n_timesteps"] = 2000
            model, n_timesteps, env_kwargs = zoo.make_model(algo, env_id, hp, seed)
            model.learn(n_timesteps, progress_bar=False)
            venv = gym.make_vec(env_id, num_envs=n_test, vectorization_mode="vector_entry_point", **env_kwargs)
            r = evaluate_episodes(model, venv, seed=10_000 + seed, horizon=horizon)
            newtons = float(venv.unwrapped.config.force_scale)  # SAC acts in [-1, 1]; the others in N
            per_seed["success_rate"].append(float(r.success.mean()))
            ok = r.success
            if ok.any():
                per_seed["mean_abs_action"].append(float(r.mean_abs_action[ok].mean()) * newtons)
                per_seed["action_tv"].append(float(r.action_tv_per_second[ok].mean()) * newtons)
                per_seed["switch_rate"].append(float(r.switch_rate[ok].mean()))
                per_seed["caps_smoothness"].append(float(r.caps_smoothness[ok].mean()))
        rows.append((label, env_id, {m: mean_ci(v) if v else (float("nan"), float("nan"))
                                     for m, v in per_seed.items()}))
    elapsed = time.perf_counter() - started
    (folder / "summary.json").write_text(json.dumps({label: v for label, _, v in rows}, indent=2) + "\n")
    lines = [
        f"# {COMPARISON}: adaptive delta vs 3 actions vs continuous, at equal success", "",
        f"`sb3-adelta reproduce {COMPARISON}{' --quick' if quick else ''}` — ±50 N, noise ±10 N; each controller "
        f"trained from {len(seeds)} seeds (LSPI: hyperparams/lspi.yml; SAC: hyperparams/sac.yml"
        f"{', 2000 steps at quick scale' if quick else ''}), tested on {n_test} episodes of {horizon} steps. "
        f"Smoothness is averaged over the episodes that balanced throughout; ± is the 95 % CI over seeds. "
        f"{elapsed:.0f} s.", "",
        "| controller | success | mean \\|F\\| (N) | total variation (N/s) | switch rate | CAPS |",
        "|---|---|---|---|---|---|",
    ]
    for label, _, v in rows:
        cells = [f"{v[m][0]:.4g} ± {v[m][1]:.2g}" for m in ("success_rate", *SMOOTHNESS)]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += ["", "Thesis (single runs): adaptive delta 2.6562 N (Fig. 5.10), 3 actions 8.44 N (Fig. 5.47); the "
              "thesis has no continuous baseline.", ""]
    report = folder / "report.md"
    report.write_text("\n".join(lines))
    return report
