"""Write-ups of sweeps: the tables of how the per-policy results spread, the ``report.md`` of a
reproduction, a study and a comparison, the |F| curves, and ``summary.json``. The numbers in them are
computed by :mod:`sb3_adelta.evaluation.stats`.

The thesis shows one controller per experiment; these tables show the whole population of policies
at a training-set size — mean, median, quartiles, best and worst of the success fraction, and of the
mean |F|, the lean (mean signed angle) and the mean signed force of the policies that succeeded in
every test episode — beside the per-size means with confidence intervals.

Every command writes ``summary.json`` through :func:`write_summary`, in one layout::

    {"aggregate": {"<size>": {"units": n, "<metric>": mean, "<metric>_ci": half-width, ...}, ...},
     ...}    # further sections: "ours", "policies", "reference" (reproduce), "controllers" (comparisons)

A success or crash fraction also has its Wilson interval, ``"<metric>_low"`` and ``"<metric>_high"``, which
the tables print (:func:`interval_text`) and the figures draw.

It is strict JSON, written atomically: a mean of nothing (no unit reached the goal) is null.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sb3_adelta.evaluation.stats import VARIANT_METRICS, Spread, difference, episode_means, mean_ci, policy_spreads
from sb3_adelta.files import read_json, write_json

SPREAD_LABELS = {
    "success": "success rate (all policies)", "crashed": "crash rate (all policies)",
    "mean_abs_action": "mean \\|F\\| (N)", "mean_angle": "lean: mean angle (mrad)",
    "episode_lean": "\\|lean\\| of an episode (mrad)", "mean_action": "mean signed F (N)",
}


def interval_text(row: dict[str, Any], metric: str, value: str = ".4g", spread: str = ".2g",
                  bounds: str = ".3g") -> str:
    """A mean from a per-size row (:func:`~sb3_adelta.evaluation.stats.aggregate`) with its 95 % interval, as
    every table prints it: a fraction with its Wilson interval, ``0.6667 [0.208, 0.939]`` (never beyond
    [0, 1]), any other metric ``mean ± half-width``."""
    mean = row[metric]
    if f"{metric}_low" in row:
        return f"{mean:{value}} [{row[f'{metric}_low']:{bounds}}, {row[f'{metric}_high']:{bounds}}]"
    return f"{mean:{value}} ± {row[f'{metric}_ci']:{spread}}"


def _spread_table(spreads: dict[str, Spread | None], balancing: int, total: int, bicycle: bool) -> list[str]:
    lines = ["| per policy | policies | mean | median | quartiles | best | worst |", "|---|---|---|---|---|---|---|"]
    for name, s in spreads.items():
        if s is None:
            continue
        label = SPREAD_LABELS[name]
        if bicycle:
            label = label.replace("\\|F\\| (N)", "\\|action\\|").replace("signed F (N)", "signed action").replace(
                "angle", "lean ω")
        if name in ("mean_abs_action", "mean_angle", "episode_lean", "mean_action"):
            label += ", policies that succeeded in every episode"
        lines.append(f"| {label} | {s.n} | {s.mean:.4g} | {s.median:.4g} | {s.q1:.4g} – {s.q3:.4g} | {s.best:.4g} | "
                     f"{s.worst:.4g} |")
    lines += ["", f"{balancing} of {total} policies succeeded in every test episode. Best: the highest success, "
              "the lowest \\|F\\|, the lean and signed force closest to 0.", ""]
    return lines


def our_numbers(reproduction: Any, records: list[dict[str, Any]], agg: dict[int, dict[str, float]],
                confidence: float = 0.95) -> dict[str, tuple[str, str]]:
    """Per thesis metric: (our number as text, how it was measured)."""
    largest = max(agg)
    out: dict[str, tuple[str, str]] = {}
    for metric in reproduction.thesis:
        if metric == "mean_abs_action":
            # the thesis shows one successful controller; ours: every policy at the largest size that
            # succeeded in all its test episodes — their median, quartiles and best, and their mean ± CI
            rows = [r for r in records if r["size"] == largest and all(r["success"])]
            values = episode_means(rows, "mean_abs_action")
            if len(values):
                m, ci = mean_ci(values, confidence)
                s = Spread.of(values)
                out[metric] = (f"median {s.median:.4f} (quartiles {s.q1:.4f} – {s.q3:.4f}, best {s.best:.4f}); "
                               f"mean {m:.4f} ± {ci:.4f}",
                               f"{len(values)} always-successful policies at {largest} episodes")
            else:
                out[metric] = ("n/a", f"no policy at {largest} episodes succeeded in every test episode")
        elif metric == "success_size":
            reached = [s for s in sorted(agg) if agg[s]["success"] >= 0.95]
            out[metric] = (str(reached[0]) if reached else f"> {largest}",
                           "smallest size with mean success ≥ 95 %")
        else:
            size = 15000 if 15000 in agg else largest
            out[metric] = (interval_text(agg[size], metric, ".4f", ".4f", ".4f"), f"at {size} episodes")
    return out


def _per_size_table(records: list[dict[str, Any]], agg: dict[int, dict[str, float]], bicycle: bool) -> list[str]:
    from sb3_adelta.experiments import plots

    # mean |F| over all policies mixes the falling ones in: the |F| columns are over those that succeed
    metrics = [m for m in plots.METRIC_LABELS if m != "mean_abs_action" and any(m in row for row in agg.values())]
    header = ["episodes", "units", *metrics, "succeeded every episode"]
    if not bicycle:
        header += ["median \\|F\\| of those (N)", "median \\|lean\\| of an episode of those (mrad)"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for size in sorted(agg):
        row = agg[size]
        cells = [str(size), str(int(row["units"]))]
        for m in metrics:
            cells.append(interval_text(row, m) if m in row else "n/a")
        spreads = policy_spreads(records, size)
        ok = spreads["mean_abs_action"]
        cells.append(str(ok.n if ok else 0))
        if not bicycle:
            lean = spreads.get("episode_lean")
            cells += [f"{ok.median:.4g}" if ok else "n/a", f"{lean.median:.3g}" if lean else "n/a"]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Means over sample sets with 95 % confidence intervals: ± the Student-t half-width, [low, high] the "
              "Wilson interval of a success or crash fraction; the last columns are over the policies that "
              "succeeded in every test episode.", ""]
    return lines


def force_curve(records: list[dict[str, Any]], label: str = "median") -> Any:
    """Per size, the median mean |F| of the policies that succeeded in every test episode, with quartiles."""
    from sb3_adelta.experiments.plots import Curve

    sizes = sorted({r["size"] for r in records})
    spreads = [(s, policy_spreads(records, s)["mean_abs_action"]) for s in sizes]
    spreads = [(s, sp) for s, sp in spreads if sp is not None]
    return Curve(label, np.array([s for s, _ in spreads], dtype=np.float64),
                 *(np.array([getattr(sp, a) for _, sp in spreads]) for a in ("median", "q1", "q3")))


@dataclass(frozen=True)
class ReproductionSetting:
    """What a reproduction ran: the experiment (a :class:`~sb3_adelta.experiments.reproduce.Reproduction`),
    the :class:`~sb3_adelta.experiments.reproduce.Scale` it ran at, and the flags it ran with."""

    reproduction: Any
    scale: Any
    quick: bool
    symmetry: bool  # each sample set fitted together with its mirror image


@dataclass(frozen=True)
class ReproductionResults:
    """What a reproduction's sweeps gave: the records, their per-size aggregate, our numbers beside the
    thesis's (:func:`our_numbers`) and, for a transfer, the same policies' records on the training env."""

    records: list[dict[str, Any]]
    agg: dict[int, dict[str, float]]
    ours: dict[str, tuple[str, str]]
    reference: list[dict[str, Any]] | None = None


def write_report(setting: ReproductionSetting, results: ReproductionResults, figures: list[Path],
                 elapsed: float) -> str:
    """The text of a reproduction's ``report.md``."""
    rep, scale, quick, symmetry = setting.reproduction, setting.scale, setting.quick, setting.symmetry
    records, agg, ours, reference = results.records, results.agg, results.ours, results.reference
    bicycle = rep.bicycle
    horizon = rep.horizon(scale)
    flags = ("" if symmetry else " --no-symmetry") + (" --quick" if quick else "")
    tested = ", tested with " + str(rep.eval_env_kwargs) if rep.eval_env_kwargs else ""
    starts = f" from {rep.eval_options}" if rep.eval_options else ""
    lines = [
        f"# {rep.name}: {rep.title}", "",
        f"`sb3-adelta reproduce {rep.name}{flags}` — {rep.algo} on `{rep.env_id}` {rep.env_kwargs or ''}{tested}"
        f"{starts}; symmetry (each sample set fitted with its mirror image): {'on' if symmetry else 'off'}; sizes "
        f"{list(scale.sizes)} episodes × {scale.repeats} sample sets × {scale.eval_episodes} test episodes of up to "
        f"{horizon} steps; {elapsed:.0f} s for the units run in this call.", "",
    ]
    if quick:
        lines += ["*Quick scale: far fewer sample sets and test episodes than the thesis; the numbers are "
                  "indicative only.*", ""]
    if rep.thesis:
        lines += ["| metric | ours | thesis | how ours is measured |", "|---|---|---|---|"]
        for metric, (value, where) in rep.thesis.items():
            lines.append(f"| {metric} | {ours[metric][0]} | {value} ({where}) | {ours[metric][1]} |")
        lines.append("")
    largest = max(agg)
    total = sum(r["size"] == largest for r in records)

    def section(title: str, recs: list[dict[str, Any]]) -> list[str]:
        spreads = policy_spreads(recs, largest)
        ok = spreads["mean_abs_action"]
        return [f"## {title}", "", *_spread_table(spreads, ok.n if ok else 0, total, bicycle)]

    lines += section(f"The {total} policies at {largest} episodes", records)
    if reference is not None:
        lines += section(f"The same policies on the training env {rep.env_kwargs} (the yardstick of the transfer)",
                         reference)
    lines += ["## Per training-set size", "", *_per_size_table(records, agg, bicycle)]
    lines += [f"![{p.stem}]({p.name})" for p in figures]
    return "\n".join(lines) + "\n"


def study_report(study: Any, quick: bool, members: list[tuple[str, str, list[dict[str, Any]], dict[int, dict]]],
                 figures: list[Path], elapsed: float) -> str:
    """The text of a study's ``report.md``: per size, each member's success and median |F|.

    ``members``: (label, reproduction name, records, aggregate) per member of the
    :class:`~sb3_adelta.experiments.reproduce.Study`."""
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
            cells += [interval_text(agg[size], "success") if size in agg else "n/a",
                      f"{ok.median:.4g}" if ok else "n/a"]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Success: mean over sample sets [95 % Wilson interval]; \\|F\\|: median over the policies that "
              "succeeded in every test episode.", "", *[f"![{p.stem}]({p.name})" for p in figures]]
    return "\n".join(lines) + "\n"


def _variant_cells(m: dict[str, Any], ref: dict[str, Any] | None, n_vars: int) -> list[str]:
    """One table row's metric cells: the value ± CI, or (``ref``) the difference from it, in bold where
    its CI excludes 0."""
    values = [m["success"], *[(m[name] or [None] * n_vars)[j] for name in VARIANT_METRICS for j in range(n_vars)],
              m["episode_lean"]]
    refs = [ref["success"], *[(ref[name] or [None] * n_vars)[j] for name in VARIANT_METRICS for j in range(n_vars)],
            ref["episode_lean"]] if ref is not None else [None] * len(values)
    cells = []
    for v, r in zip(values, refs, strict=True):
        if v is None or (ref is not None and r is None):
            cells.append("n/a")
        elif ref is None and v is m["success"] and "success_interval" in m:
            low, high = m["success_interval"]
            cells.append(interval_text({"success": v[0], "success_low": low, "success_high": high}, "success"))
        elif ref is None:
            cells.append(f"{v[0]:.4g} ± {v[1]:.2g}" if v[1] is not None else f"{v[0]:.4g} (one policy)")
        else:
            d, h = difference(v, r)
            cell = f"{d:+.3g} ± {h:.2g}" if h is not None else f"{d:+.3g} (no CI)"
            cells.append(f"**{cell}**" if h is not None and abs(d) > h else cell)
    return cells


def variants_report(study: Any, quick: bool, groups: dict[str, list[tuple[str, str, list[dict[str, Any]], dict]]],
                    metrics: dict[str, dict[str, dict[str, Any]]], figures: dict[str, list[Path]],
                    elapsed: float) -> str:
    """The text of a variants study's ``report.md``: per env, the success curve of every variant, then at
    the largest size each variant's metrics and its differences from the env's first member."""
    from sb3_adelta.registration import env_spec

    lines = [f"# {study.name}: {study.title}", "",
             f"`sb3-adelta reproduce {study.name}{' --quick' if quick else ''}` runs each variant as its own "
             f"reproduction (resumable on its own) at equal training episodes; {elapsed:.0f} s for the units run "
             "in this call.", ""]
    if quick:
        lines += ["*Quick scale: a few sample sets and test episodes; the numbers are indicative only.*", ""]
    for env_id, group in groups.items():
        actions = env_spec(env_id).actions
        size = max(group[0][3])
        sizes = sorted(group[0][3])
        lines += [f"## {env_id}", "", "Success (mean over sample sets [95 % Wilson interval]) against training "
                  "episodes:", "",
                  "| variant | " + " | ".join(str(s) for s in sizes) + " |", "|---|" + "---|" * len(sizes)]
        for label, _, _, agg in group:
            lines.append(f"| {label} | " + " | ".join(
                interval_text(agg[s], "success", ".3g") if s in agg else "n/a" for s in sizes) + " |")
        header = ["variant", "success", "always"]
        for title in ("mean \\|{s}\\| ({u})", "total variation of {s} ({u}/s)", "switch rate of {s}"):
            header += [title.format(s=a.symbol, u=a.unit) for a in actions]
        header.append("\\|lean\\| (mrad)")
        table = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        diffs = list(table)
        ref = metrics[env_id][group[0][0]]
        for label, *_ in group:
            m = metrics[env_id][label]
            cells = _variant_cells(m, None, len(actions))
            table.append("| " + " | ".join([label, cells[0], f"{m['always']} / {m['policies']}", *cells[1:]]) + " |")
            if m is not ref:
                cells = _variant_cells(m, ref, len(actions))
                diffs.append("| " + " | ".join([label, cells[0], f"{m['always'] - ref['always']:+d}", *cells[1:]])
                             + " |")
        lines += ["", f"At {size} episodes. Success over all policies; the other columns over the policies that "
                  "succeeded in every test episode (always: how many of all), mean ± 95 % CI over policies (success: "
                  "[95 % Wilson interval]):", "",
                  *table, "", f"The same as differences from {group[0][0]} (bold where the 95 % CI of the difference, "
                  "√(h₁² + h₂²), excludes 0):", "", *diffs, "", *[f"![{p.stem}]({p.name})" for p in figures[env_id]],
                  ""]
    return "\n".join(lines)


def _seeds_cell(row: dict[str, Any], metric: str) -> str:
    """A comparison's cell: the value with its interval, and how many of the seeds gave it where not all did
    (``— (0 of 5 seeds)`` where none did; one seed gives a value but no interval)."""
    given, seeds = row[f"{metric}_seeds"], row["seeds"]
    of = f"({given} of {seeds} seed{'s' if seeds != 1 else ''})"
    if given == 0:
        return f"— {of}"
    text = interval_text(row, metric) if given > 1 or f"{metric}_low" in row else f"{row[metric]:.4g}"
    return text if given == seeds else f"{text} {of}"


def comparison_report(comp: Any, quick: bool, rows: dict[str, dict[str, float]], elapsed: float) -> str:
    """The text of a comparison's ``report.md`` (``comp``: a :class:`~sb3_adelta.experiments.comparisons.Comparison`,
    ``rows``: :func:`~sb3_adelta.experiments.comparisons.comparison_rows`)."""
    scale = comp.quick if quick else comp.full
    header = ["controller", "success", "crash"]
    for _, var, unit in comp.variables:
        header += [f"mean \\|{var}\\| ({unit})", f"total variation of {var} ({unit}/s)", f"switch rate of {var}"]
    header.append("CAPS")
    lines = [
        f"# {comp.name}: {comp.title}", "",
        f"`sb3-adelta reproduce {comp.name}{' --quick' if quick else ''}` — each controller trained from "
        f"{scale.seeds} seeds with the shipped hyperparams/<algo>.yml"
        + "".join(f", {algo} {steps} steps" for algo, steps in comp.quick_timesteps.items() if quick)
        + f", tested on {scale.test_episodes} episodes of {scale.horizon} steps. Smoothness is averaged over the "
        f"episodes that stayed up for the whole horizon; ± is the 95 % t-interval over seeds, [low, high] the "
        "Wilson interval of a success or crash fraction, and a value that not every seed gave says how many did. "
        f"{elapsed:.0f} s for the units run in this call.",
        "",
        "| " + " | ".join(header) + " |", "|" + "---|" * len(header),
    ]
    for label, v in rows.items():
        cells = [_seeds_cell(v, m) for m in comp.metrics]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += ["", comp.notes, ""]
    return "\n".join(lines)


SUMMARY_FILE = "summary.json"
SUMMARY_LIMIT = 64 << 20  # bytes: per-size means and spreads, a few kB per size


def write_summary(folder: str | os.PathLike, agg: dict[int, dict[str, float]] | None = None,
                  **sections: Any) -> Path:
    """Write ``folder/summary.json`` (the layout in this module's docstring) and return its path.

    ``agg``: the per-size aggregate (:func:`sb3_adelta.evaluation.stats.aggregate`), stored under "aggregate"
    with the sizes as strings; ``sections``: further JSON-able parts, stored under their names."""
    summary: dict[str, Any] = {} if agg is None else {"aggregate": {str(k): v for k, v in agg.items()}}
    summary.update(sections)
    return write_json(Path(folder) / SUMMARY_FILE, summary, indent=2)


def read_summary(path: str | os.PathLike) -> dict[str, Any]:
    """A ``summary.json`` (or its folder) in the layout :func:`write_summary` writes."""
    path = Path(path)
    if path.is_dir():
        path = path / SUMMARY_FILE
    data = read_json(path, SUMMARY_LIMIT, "summary")
    if not isinstance(data, dict):
        raise ValueError(f"{path}: a summary is a JSON object, got {type(data).__name__}")
    return data
