"""Statistics of sweep results: means with Student-t confidence intervals, per-size aggregates of the
per-unit results, and the histogram of the policies' success fractions.

A sweep record (:mod:`sb3_adelta.experiments.store`) holds per-episode lists under the per-episode metric names
(``"success": [true, false, ...]``); a unit's value of a metric is its mean over the episodes (and
over action variables), and a size's value the mean over its units with a confidence interval.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["DEFAULT_METRICS", "aggregate", "mean_ci", "success_distribution", "unit_means"]

DEFAULT_METRICS = (
    "success", "balancing_steps", "crashed", "steps_to_goal", "closest_distance", "discounted_return",
    "mean_abs_action",
)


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
    of its Student-t confidence interval ("<metric>", "<metric>_ci"), plus "units" (the count).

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
        out[size] = row
    return out


def success_distribution(records: list[dict], size: int, bins: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Histogram (counts, edges over [0, 1]) of the per-policy success fractions at one size."""
    recs = [r for r in records if r["size"] == size]
    if not recs:
        raise ValueError(f"size {size!r} has no records; sizes present: {sorted({r['size'] for r in records})}")
    rates = unit_means([r["success"] for r in recs], "success")
    return np.histogram(rates, bins=bins, range=(0.0, 1.0))
