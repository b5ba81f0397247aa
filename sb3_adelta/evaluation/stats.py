"""Statistics of sweep results: means with Student-t confidence intervals, per-size aggregates of the
per-unit results, the histogram of the policies' success fractions, how a per-policy number spreads
over the policies (:class:`Spread`, :func:`policy_spreads`) and the controller variants' metrics with
their differences (:func:`variant_metrics`, :func:`difference`). The reports that show them are
written by :mod:`sb3_adelta.experiments.reports`.

A sweep record (:mod:`sb3_adelta.experiments.store`) holds per-episode lists under the per-episode metric names
(``"success": [true, false, ...]``); a unit's value of a metric is its mean over the episodes (and
over action variables), and a size's value the mean over its units with a confidence interval: the
Student-t interval, or for a fraction (:data:`FRACTION_METRICS`) the Wilson interval, which stays in [0, 1].
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "DEFAULT_METRICS", "FRACTION_METRICS", "VARIANT_METRICS", "Spread", "aggregate", "difference", "episode_means",
    "mean_ci", "policy_spreads", "success_distribution", "unit_means", "variant_metrics", "wilson_interval",
]

DEFAULT_METRICS = (
    "success", "balancing_steps", "crashed", "steps_to_goal", "closest_distance", "discounted_return",
    "mean_abs_action",
)

# per-episode booleans: a unit's mean and a size's mean are fractions in [0, 1]
FRACTION_METRICS = ("success", "crashed")


def mean_ci(values: ArrayLike, confidence: float = 0.95) -> tuple[float, float]:
    """Mean and the half-width of its Student-t confidence interval (0 for a single value)."""
    from scipy import stats

    x = np.asarray(values, dtype=np.float64).reshape(-1)
    if len(x) == 0:
        return float("nan"), float("nan")
    if len(x) == 1:
        return float(x[0]), 0.0
    half = stats.t.ppf(0.5 + confidence / 2, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x))
    return float(x.mean()), float(half)


def wilson_interval(p: float, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval (low, high) of a fraction ``p`` of ``n`` trials, within [0, 1] for every
    ``p`` and ``n`` (mean ± a t or normal half-width is not: 2 of 3 gives 0.67 ± 1.4).

    For the mean of ``n`` fractions in [0, 1] (a size's units, each the fraction of its episodes) it is
    conservative: a variable in [0, 1] with mean p has variance at most p(1 − p). NaN ``p`` gives NaN."""
    from scipy import stats

    if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 1:
        raise ValueError(f"n must be a whole number of trials >= 1, got {n!r}")
    if math.isnan(p):
        return float("nan"), float("nan")
    if not 0.0 <= p <= 1.0:
        raise ValueError(f"p must be a fraction in [0, 1], got {p!r}")
    z2 = float(stats.norm.ppf(0.5 + confidence / 2)) ** 2
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = math.sqrt(z2 * p * (1 - p) / n + z2 * z2 / (4 * n * n)) / (1 + z2 / n)
    # at p = 0 or 1 the bound is 0 or 1 exactly; rounding must not put it a hair outside
    return max(0.0, centre - half), min(1.0, centre + half)


def unit_means(values: list[Any], metric: str) -> np.ndarray:
    """Each unit's mean over its episodes (and over action variables), one number per unit.

    steps_to_goal: −1 (never reached) is left out; a unit that never reached the goal gives NaN."""
    try:
        x = np.asarray(values, dtype=np.float64)  # (units, episodes[, vars]), one C conversion
    except ValueError:  # ragged: the units differ in episodes or action variables
        return np.array([_unit_mean(v, metric) for v in values])
    # Rectangular, so the flat mean over episodes × variables equals the mean over variables, then episodes.
    x = x.reshape(len(x), -1)
    if metric == "steps_to_goal":
        ok = x >= 0
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(ok, x, 0.0).sum(axis=1) / ok.sum(axis=1)
    return x.mean(axis=1)


def _unit_mean(value: Any, metric: str) -> float:
    try:
        x = np.asarray(value, dtype=np.float64)
    except ValueError:  # episodes with different numbers of action variables: average each one's variables
        x = np.array([np.mean(e) for e in value])
    return float(unit_means([x], metric)[0])


def aggregate(
    records: list[dict], metrics: Sequence[str] = DEFAULT_METRICS, confidence: float = 0.95
) -> dict[int, dict[str, float]]:
    """Per size: for each metric the mean over units of each unit's episode mean, and the half-width
    of its Student-t confidence interval ("<metric>", "<metric>_ci"), plus "units" (the count); a fraction
    (:data:`FRACTION_METRICS`) also has its Wilson interval over the units ("<metric>_low", "<metric>_high").

    A record holds per-episode lists under the metric's names ("success": [true, false, ...]);
    mean_abs_action may hold a list per action variable per episode (the variables are averaged);
    steps_to_goal == −1 (never) is excluded, and "steps_to_goal_units" counts the units that reached
    the goal at least once. A scalar is taken as the unit's value. Missing metrics are skipped."""
    by_size: dict[int, list[dict]] = {}
    for rec in records:
        by_size.setdefault(int(rec["size"]), []).append(rec)
    out: dict[int, dict[str, float]] = {}
    for size in sorted(by_size):
        recs = by_size[size]
        row: dict[str, float] = {"units": len(recs)}
        for m in metrics:
            values = [r[m] for r in recs if m in r]
            if not values:
                continue
            means = unit_means(values, m)
            if m == "steps_to_goal":
                means = means[~np.isnan(means)]  # units that never reached the goal contribute nothing
                row["steps_to_goal_units"] = len(means)
            row[m], row[f"{m}_ci"] = mean_ci(means, confidence)
            if m in FRACTION_METRICS:
                row[f"{m}_low"], row[f"{m}_high"] = wilson_interval(row[m], len(means), confidence)
        out[size] = row
    return out


def success_distribution(records: list[dict], size: int, bins: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Histogram (counts, edges over [0, 1]) of the per-policy success fractions at one size."""
    recs = [r for r in records if r["size"] == size]
    if not recs:
        raise ValueError(f"size {size!r} has no records; sizes present: {sorted({r['size'] for r in records})}")
    rates = unit_means([r["success"] for r in recs], "success")
    return np.histogram(rates, bins=bins, range=(0.0, 1.0))


@dataclass
class Spread:
    """How one per-policy number spreads over the policies (``best`` by the metric's own sense)."""

    n: int
    mean: float
    median: float
    q1: float
    q3: float
    best: float
    worst: float

    @classmethod
    def of(cls, values: Any, lower_is_better: bool = True, key: Any = None) -> Spread | None:
        x = np.asarray(values, dtype=np.float64)
        if len(x) == 0:
            return None
        rank = x if key is None else key(x)
        order = np.argsort(rank if lower_is_better else -rank, kind="stable")
        q1, median, q3 = np.percentile(x, [25, 50, 75])
        return cls(len(x), float(x.mean()), float(median), float(q1), float(q3), float(x[order[0]]),
                   float(x[order[-1]]))


def episode_means(records: list[dict[str, Any]], name: str) -> np.ndarray:
    """Each record's mean over its episodes (and action variables) of a per-episode metric."""
    return np.array([float(np.mean(r[name])) for r in records])


def policy_spreads(records: list[dict[str, Any]], size: int) -> dict[str, Spread | None]:
    """At one training-set size: the per-policy success rate over all policies, and — over the
    policies that succeeded in every test episode — mean |action|, the lean (the mean signed angle
    over all episodes, mrad: a bias to one side), the mean |lean| of an episode (which also shows a
    symmetric policy that holds each episode off-centre, to either side) and the mean signed action."""
    recs = [r for r in records if r["size"] == size]
    ok = [r for r in recs if all(r["success"])]
    out: dict[str, Spread | None] = {"success": Spread.of(episode_means(recs, "success"), lower_is_better=False)}
    if any("crashed" in r for r in recs):
        out["crashed"] = Spread.of(episode_means(recs, "crashed"))
    out["mean_abs_action"] = Spread.of(episode_means(ok, "mean_abs_action"))
    if ok and "mean_angle" in ok[0]:  # a work function that does not measure the lean gives no lean spreads
        out["mean_angle"] = Spread.of(1000 * episode_means(ok, "mean_angle"), key=np.abs)
        out["episode_lean"] = Spread.of(1000 * np.array([float(np.mean(np.abs(r["mean_angle"]))) for r in ok]))
        out["mean_action"] = Spread.of(episode_means(ok, "mean_action"), key=np.abs)
    return out


VARIANT_METRICS = ("mean_abs_action", "action_tv_per_second", "switch_rate")  # per action variable


def variant_metrics(records: list[dict[str, Any]], size: int, confidence: float = 0.95) -> dict[str, Any]:
    """At one training-set size, each as [mean, CI half-width] over policies: the success fraction of all
    policies and, over those that succeeded in every test episode (their count under ``"always"``), the
    per-variable mean |action|, total variation per second and switch rate, and the |lean| of an episode
    (mrad); the success fraction's Wilson interval is ``"success_interval"`` ([low, high]). A metric is None
    where no policy succeeded in every episode, and its CI half-width None where only one did (one policy
    gives no interval)."""

    def ci(values: Any) -> list[float | None]:
        m, h = mean_ci(values, confidence)
        return [m, h if np.size(values) > 1 else None]

    recs = [r for r in records if r["size"] == size]
    ok = [r for r in recs if all(r["success"])]
    out: dict[str, Any] = {"policies": len(recs), "always": len(ok),
                           "success": ci(episode_means(recs, "success"))}
    if recs:  # a fraction: its Wilson interval over the policies, as for a sweep's sizes
        out["success_interval"] = list(wilson_interval(out["success"][0], len(recs), confidence))
    for name in VARIANT_METRICS:  # (policies, variables): each policy's mean over its episodes
        per = np.array([np.asarray(r[name], dtype=np.float64).reshape(len(r["success"]), -1).mean(axis=0)
                        for r in ok])
        out[name] = [ci(per[:, j]) for j in range(per.shape[1])] if ok else None
    lean = [1000 * float(np.mean(np.abs(r["mean_angle"]))) for r in ok if "mean_angle" in r]
    out["episode_lean"] = ci(lean) if lean else None
    return out


def difference(a: list[Any], b: list[Any]) -> tuple[float, float | None]:
    """a − b and the half-width of its CI, √(h_a² + h_b²) (the two samples are independent; None where
    either has no CI)."""
    return a[0] - b[0], None if a[1] is None or b[1] is None else float(np.hypot(a[1], b[1]))
