"""Report statistics against hand-computed values; plot bands that respect their bounds."""

import numpy as np
import pytest

from sb3_adelta.evaluation.stats import Spread, difference, policy_spreads, variant_metrics
from sb3_adelta.experiments import plots
from sb3_adelta.experiments.reports import force_curve


def test_spread_against_hand_computed_values():
    s = Spread.of([3.0, 1.0, 2.0, 4.0])
    assert (s.n, s.mean, s.median, s.q1, s.q3, s.best, s.worst) == (4, 2.5, 2.5, 1.75, 3.25, 1.0, 4.0)
    assert Spread.of([0.2, 1.0, 0.5], lower_is_better=False).best == 1.0
    lean = Spread.of([-3.0, 1.0, -0.5], key=np.abs)  # best: the one closest to 0, keeping its sign
    assert lean.best == -0.5 and lean.worst == -3.0
    assert Spread.of([]) is None


def _record(size, success, force, angle, action):
    n = len(success)
    return {"size": size, "repeat": 0, "seed": 0, "success": success, "crashed": [not s for s in success],
            "mean_abs_action": [[force]] * n, "mean_angle": [angle] * n, "mean_action": [[action]] * n}


def test_policy_spreads_count_only_policies_that_always_succeed_for_force_and_lean():
    records = [_record(100, [True, True], 2.0, 0.001, 0.5), _record(100, [True, True], 4.0, -0.003, -1.0),
               _record(100, [True, False], 40.0, 0.5, 9.0), _record(200, [True, True], 1.0, 0.0, 0.0)]
    s = policy_spreads(records, 100)
    assert s["success"].n == 3 and s["success"].mean == pytest.approx(5 / 6) and s["success"].worst == 0.5
    assert s["crashed"].mean == pytest.approx(1 / 6)
    assert s["mean_abs_action"].n == 2 and s["mean_abs_action"].median == 3.0 and s["mean_abs_action"].best == 2.0
    assert s["mean_angle"].best == pytest.approx(1.0) and s["mean_angle"].worst == pytest.approx(-3.0)  # mrad
    assert s["mean_action"].mean == pytest.approx(-0.25)
    assert s["episode_lean"].median == pytest.approx(2.0)  # mean over episodes of |angle|, mrad
    symmetric = _record(100, [True, True], 2.0, 0.0, 0.0)
    symmetric["mean_angle"] = [0.004, -0.004]  # each episode held 4 mrad off-centre, to either side
    both = policy_spreads([symmetric], 100)
    assert both["mean_angle"].median == 0.0 and both["episode_lean"].median == pytest.approx(4.0)
    curve = force_curve(records)
    np.testing.assert_array_equal(curve.sizes, [100, 200])
    np.testing.assert_array_equal(curve.value, [3.0, 1.0])
    np.testing.assert_array_equal(curve.low, [2.5, 1.0])
    old = [{k: v for k, v in r.items() if k not in ("mean_angle", "mean_action")} for r in records]
    assert "mean_angle" not in policy_spreads(old, 100)  # results from before the lean was measured


def test_bands_stay_within_what_the_metric_can_take(tmp_path):
    agg = {100: {"success": 0.97, "success_ci": 0.08, "balancing_steps": 14800.0, "balancing_steps_ci": 900.0},
           800: {"success": 0.02, "success_ci": 0.05, "balancing_steps": 100.0, "balancing_steps_ci": 300.0}}
    c = plots.sweep_curve(agg, "success", bounds=(0.0, 1.0))
    np.testing.assert_allclose(c.high, [1.0, 0.07])
    np.testing.assert_allclose(c.low, [0.89, 0.0])
    steps = plots.sweep_curve(agg, "balancing_steps", bounds=(0.0, 15000.0))
    np.testing.assert_allclose(steps.high, [15000.0, 400.0])
    np.testing.assert_allclose(steps.low, [13900.0, 0.0])
    for metric in ("success", "balancing_steps"):
        path = plots.plot_sweep(agg, metric, tmp_path / f"{metric}.png", "t " * 80, horizon=15000)
        assert path.read_bytes()[:4] == b"\x89PNG"
    one = plots.plot_sweep({1000: agg[100]}, "success", tmp_path / "one.png", "one size")
    assert one.read_bytes()[:4] == b"\x89PNG"
    assert plots._wrap("word " * 40).count("\n") >= 2


def test_one_summary_layout_is_written_and_read(tmp_path):
    import json

    from sb3_adelta.experiments.reports import read_summary, write_summary

    agg = {100: {"units": 3, "success": 0.5, "success_ci": 0.1}}
    path = write_summary(tmp_path, agg, ours={"success": ["0.5", "at 100 episodes"]})
    assert json.loads(path.read_text()) == {"aggregate": {"100": agg[100]},
                                            "ours": {"success": ["0.5", "at 100 episodes"]}}
    assert read_summary(tmp_path) == read_summary(path) == json.loads(path.read_text())
    (tmp_path / "summary.json").write_text("[1, 2]")
    with pytest.raises(ValueError, match="a summary is a JSON object"):
        read_summary(tmp_path)


def test_summary_json_is_strict_json_and_a_mean_of_nothing_is_null(tmp_path):
    import json

    from sb3_adelta.evaluation.stats import aggregate
    from sb3_adelta.experiments.reports import read_summary, write_summary

    # no unit reached the goal: the mean of steps_to_goal is NaN, which JSON cannot hold
    agg = aggregate([{"size": 10, "repeat": 0, "seed": 0, "success": [False], "steps_to_goal": [-1]}])
    path = write_summary(tmp_path, agg)

    def refuse(token):
        raise AssertionError(f"{token} in summary.json")

    data = json.loads(path.read_text(), parse_constant=refuse)
    assert data["aggregate"]["10"]["steps_to_goal"] is None and data["aggregate"]["10"]["success"] == 0.0
    assert read_summary(path) == data
    with pytest.raises(ValueError, match=r"\$\['aggregate'\]\['10'\]\['success'\] is inf; JSON numbers must be "
                                         "finite"):
        write_summary(tmp_path, {10: {"success": float("inf")}})
    assert read_summary(path) == data  # the old summary is left whole
    path.write_text('{"aggregate": {"10": {"success": NaN}}}')
    with pytest.raises(ValueError, match="summary.json: NaN is not a JSON number"):
        read_summary(tmp_path)
    path.write_text('{"aggregate": {"10": {"success": 1e999}}}')
    with pytest.raises(ValueError, match="summary.json: 1e999 is beyond the range of a float"):
        read_summary(tmp_path)


def test_summary_and_figures_replace_a_symlink_and_leave_its_target_alone(tmp_path):
    from sb3_adelta.experiments.reports import read_summary, write_summary
    from sb3_adelta.files import SymlinkError

    target = tmp_path / "precious.txt"
    target.write_text("keep me\n")
    out = tmp_path / "out"
    out.mkdir()
    for name in ("summary.json", "success.png"):
        (out / name).symlink_to(target)
    with pytest.raises(SymlinkError, match="summary.json is a symbolic link"):
        read_summary(out)
    write_summary(out, {10: {"units": 1, "success": 1.0, "success_ci": 0.0}})
    plots.plot_sweep({10: {"success": 1.0, "success_ci": 0.0}}, "success", out / "success.png", "t")
    assert target.read_text() == "keep me\n"
    assert not any(p.is_symlink() for p in out.iterdir()) and sorted(p.name for p in out.iterdir()) == [
        "success.png", "summary.json"]
    assert read_summary(out)["aggregate"]["10"]["success"] == 1.0


def test_comparison_rows_average_each_controller_over_its_seeds():
    from sb3_adelta.evaluation.stats import wilson_interval
    from sb3_adelta.experiments.comparisons import COMPARISONS, comparison_rows

    comp = COMPARISONS["pendulum-comparison"]
    new = [{"size": i, "repeat": r, "seed": 0, "success": 1.0 - 0.5 * r, "crashed": 0.5 * r,
            "mean_abs_action": 2.0 + i + r, "action_tv_per_second": 10.0 * i + r, "switch_rate": 0.1 * r,
            "caps_smoothness": None if r else 0.3} for i in (1, 2, 3) for r in (0, 1, 2)]
    rows = comparison_rows(comp, new, n_seeds=2)
    assert list(rows) == [c.label for c in comp.controllers]
    three = rows["3 actions (LSPI)"]
    assert three["seeds"] == 2 and all(three[f"{m}_seeds"] == 2 for m in comp.metrics[:-1])
    assert three["mean_abs_action"] == 4.5  # seeds 0 and 1 of controller 2: 4 and 5 N
    assert (three["success_low"], three["success_high"]) == wilson_interval(0.75, 2)  # a fraction: over the seeds
    ad = rows["adaptive delta (LSPI)"]
    assert ad["caps_smoothness"] == 0.3 and ad["caps_smoothness_seeds"] == 1  # None: no episode stayed up


def test_a_comparison_table_says_how_many_seeds_gave_a_value():
    from sb3_adelta.evaluation.stats import wilson_interval
    from sb3_adelta.experiments.comparisons import COMPARISONS, comparison_rows
    from sb3_adelta.experiments.reports import comparison_report

    comp = COMPARISONS["bicycle-comparison"]
    smooth = [m for m in comp.metrics if m not in ("success", "crashed")]

    def record(i, r, up):  # controller i, seed r; ``up``: some episode stayed up, so it has smoothness values
        return {"size": i, "repeat": r, "seed": 0, "success": 0.0 if i == 3 else 1.0, "crashed": 1.0 if i == 3 else 0.0,
                **{m: (1.0 + r if up else None) for m in smooth}}

    records = [record(i, r, up=i != 3 or r == 0) for i in range(1, 5) for r in range(5)]
    records = [r for r in records if r["size"] != 4] + [record(4, r, up=False) for r in range(5)]
    text = comparison_report(comp, False, comparison_rows(comp, records, 5), 1.0)
    assert "nan" not in text
    rows = {line.split(" | ")[0][2:]: line.split(" | ") for line in text.splitlines() if line.startswith("| ")}
    never = rows["adaptive delta (DQN)"]  # no seed had an episode that stayed up
    assert never[3:] == ["— (0 of 5 seeds)"] * (len(smooth) - 1) + ["— (0 of 5 seeds) |"]
    sac = rows["continuous (SAC)"]  # one seed did: its value, without an interval
    low, high = wilson_interval(0.0, 5)
    assert sac[1] == f"0 [{low:.3g}, {high:.3g}]" and sac[3] == "1 (1 of 5 seeds)"
    assert rows["adaptive delta (LSPI)"][3] == "3 ± 2"  # every seed gave one: no count
def test_the_registry_names_its_fields():
    from sb3_adelta.experiments.comparisons import COMPARISONS
    from sb3_adelta.experiments.reproduce import REPRODUCTIONS, STUDIES

    study = STUDIES["pendulum-k-study"]
    assert [(m.label, m.name) for m in study.members][1] == ("K = 2", "pendulum-lspi-50")
    assert all(m.name in REPRODUCTIONS for m in study.members)
    comp = COMPARISONS["bicycle-comparison"]
    assert comp.controllers[2].algo == "sac" and comp.controllers[2].env_id == "ContinuousBicycle-v0"
    assert [v.key for v in comp.variables] == ["tau", "d"] and comp.quick.seeds == 2 and comp.full.horizon == 72000
    rep = REPRODUCTIONS["bicycle-lspi"]
    assert set(rep.thesis) == {"success", "crashed", "balancing_steps"}  # the per-episode metric names
    assert rep.horizon(rep.quick) == 72000 and REPRODUCTIONS["pendulum-lspi-50"].horizon(rep.full) == 15000
    assert REPRODUCTIONS["pendulum-noise-20"].quick.horizon == 3000


def _variant_record(size, success, tv, switch, lean=0.002):
    """A two-variable record (the bicycle's τ, d): per episode, |action| (1, 0.01), the given TV and switch
    rate on τ (d: a tenth of them) and a lean alternating in sign."""
    n = len(success)
    return {"size": size, "repeat": 0, "seed": 0, "success": success, "mean_abs_action": [[1.0, 0.01]] * n,
            "action_tv_per_second": [[tv, tv / 10]] * n, "switch_rate": [[switch, switch / 10]] * n,
            "mean_angle": [lean * (-1) ** i for i in range(n)]}


def test_variant_metrics_against_hand_computed_means_and_cis():
    from scipy import stats

    records = [_variant_record(100, [True, True], 10.0, 0.4), _variant_record(100, [True, True], 20.0, 0.6),
               _variant_record(100, [True, False], 500.0, 0.9), _variant_record(200, [True], 1.0, 0.1)]
    m = variant_metrics(records, 100)
    assert (m["policies"], m["always"]) == (3, 2)
    t = stats.t.ppf(0.975, 2)
    assert m["success"] == pytest.approx([5 / 6, t * np.std([1, 1, 0.5], ddof=1) / np.sqrt(3)])
    tv_tau, tv_d = m["action_tv_per_second"]  # over the two policies that always succeeded, per variable
    half = stats.t.ppf(0.975, 1) * np.std([10.0, 20.0], ddof=1) / np.sqrt(2)
    assert tv_tau == pytest.approx([15.0, half]) and tv_d == pytest.approx([1.5, half / 10])
    assert m["switch_rate"][0][0] == pytest.approx(0.5) and m["mean_abs_action"][1] == pytest.approx([0.01, 0.0])
    assert m["episode_lean"] == pytest.approx([2.0, 0.0])  # |lean| in mrad, whatever its side
    none = variant_metrics([_variant_record(100, [False], 1.0, 0.1)], 100)
    assert none["always"] == 0 and none["switch_rate"] is None and none["episode_lean"] is None
    one = variant_metrics([_variant_record(100, [True], 3.0, 0.2), _variant_record(100, [False], 1.0, 0.1)], 100)
    assert one["always"] == 1 and one["action_tv_per_second"][0] == [3.0, None]  # one policy: no interval


def test_difference_adds_the_half_widths_in_quadrature():
    assert difference([3.0, 0.3], [1.0, 0.4]) == (2.0, pytest.approx(0.5))
    assert difference([3.0, None], [1.0, 0.4]) == (2.0, None)  # one policy has no CI: neither has the difference


def test_variants_report_marks_the_differences_whose_ci_excludes_zero():
    from types import SimpleNamespace

    from sb3_adelta.experiments.reports import variants_report

    def member(label, tvs):
        records = [_variant_record(100, [True, True], tv, 0.5) for tv in tvs]
        return label, f"bicycle-variant-{label}", records, {100: {"success": 1.0, "success_ci": 0.0}}

    group = [member("yardstick", [10.0, 11.0, 12.0]), member("rougher", [30.0, 31.0, 32.0]),
             member("alike", [9.0, 11.0, 14.0]), member("alone", [90.0])]
    metrics = {"AdaptiveDeltaBicycle-v0": {label: variant_metrics(r, 100) for label, _, r, _ in group}}
    study = SimpleNamespace(name="bicycle-variants", title="t")
    text = variants_report(study, False, {"AdaptiveDeltaBicycle-v0": group}, metrics,
                           {"AdaptiveDeltaBicycle-v0": []}, 1.0)
    header = "| variant | success | always | mean \\|τ\\| (N·m) | mean \\|d\\| (m) | total variation of τ (N·m/s) |"
    assert header in text
    rows = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line.startswith("| ")}
    from sb3_adelta.evaluation.stats import wilson_interval

    three, one = (f"1 [{low:.3g}, {high:.3g}]" for low, high in (wilson_interval(1.0, 3), wilson_interval(1.0, 1)))
    assert f"| rougher | {three} | 3 / 3 | 1 ± 0 | 0.01 ± 0 | 31 ± 2.5 |" in text  # the values table
    assert "**+20 ± 3.5**" in rows["rougher"]  # the differences table keeps the last row per label
    assert "+0.333 ± 6.7" in rows["alike"] and "**" not in rows["alike"].split(" | ")[5]
    assert text.count("| yardstick |") == 2  # its success and its values; no row of differences from itself
    assert f"| alone | {one} | 1 / 1 | 1 (one policy) |" in text  # one policy has no t interval: nothing is bold
    assert "+79 (no CI)" in rows["alone"] and "**" not in rows["alone"]


def test_a_reproduction_report_tells_its_setting_beside_its_numbers():
    from pathlib import Path

    from sb3_adelta.evaluation.stats import aggregate
    from sb3_adelta.experiments.reports import ReproductionResults, ReproductionSetting, our_numbers, write_report
    from sb3_adelta.experiments.reproduce import REPRODUCTIONS

    rep = REPRODUCTIONS["pendulum-transfer-25600"]
    records = [_record(1000, [True, True], 2.0, 0.001, 0.5), _record(1000, [True, False], 40.0, 0.5, 9.0)]
    agg = aggregate(records)
    results = ReproductionResults(records, agg, our_numbers(rep, records, agg), reference=records[:1])
    text = write_report(ReproductionSetting(rep, rep.quick, quick=True, symmetry=False), results,
                        [Path("out/success.png")], 12.4)
    assert text.startswith(f"# {rep.name}: {rep.title}\n")
    assert f"`sb3-adelta reproduce {rep.name} --no-symmetry --quick`" in text and "mirror image): off" in text
    assert f"{rep.quick.repeats} sample sets × {rep.quick.eval_episodes} test episodes of up to 3000 steps" in text
    assert "12 s for the units run in this call" in text and "*Quick scale:" in text
    assert "| mean_abs_action | median 2.0000" in text  # ours beside the thesis's 3.1367
    assert "## The 2 policies at 1000 episodes" in text and "## The same policies on the training env" in text
    assert text.endswith("![success](success.png)\n")


def test_the_wilson_interval_inverts_the_score_test_and_stays_within_zero_and_one():
    from scipy import stats

    from sb3_adelta.evaluation.stats import wilson_interval

    z = stats.norm.ppf(0.975)
    for n in (1, 2, 3, 5, 20, 1000):
        for k in range(n + 1) if n < 100 else (0, 1, 500, 999, 1000):
            p = k / n
            low, high = wilson_interval(p, n)
            assert 0.0 <= low <= p <= high <= 1.0
            for bound in (low, high):  # the p0 whose score statistic |p − p0| / √(p0 (1 − p0) / n) is z
                if 0.0 < bound < 1.0:
                    assert (p - bound) ** 2 == pytest.approx(z * z * bound * (1 - bound) / n, rel=1e-9, abs=1e-15)
            assert (low == 0.0) == (k == 0) and (high == 1.0) == (k == n)
    assert all(np.isnan(wilson_interval(float("nan"), 3)))
    for p, n, message in ((1.5, 3, r"p must be a fraction in \[0, 1\], got 1.5"), (0.5, 0, "n must be a whole number"),
                          (0.5, 2.5, "n must be a whole number")):
        with pytest.raises(ValueError, match=message):
            wilson_interval(p, n)


def _three_sets(size=15000):
    """Three sample sets at one size: two always succeed, one never (a t interval gives 0.6667 ± 1.4)."""
    records = [_record(size, [s] * 4, 2.0, 0.0, 0.0) for s in (True, True, False)]
    for r in records:
        r["balancing_steps"] = [size if s else 100 for s in r["success"]]
    return records


def test_success_and_crash_fractions_get_the_wilson_interval_in_the_tables_and_bands():
    from types import SimpleNamespace

    from sb3_adelta.evaluation.stats import aggregate, wilson_interval
    from sb3_adelta.experiments.reports import (
        ReproductionResults,
        ReproductionSetting,
        our_numbers,
        study_report,
        write_report,
    )
    from sb3_adelta.experiments.reproduce import REPRODUCTIONS

    records = _three_sets()
    agg = aggregate(records)
    row = agg[15000]
    assert row["success"] + row["success_ci"] > 1  # what mean ± half-width would print
    low, high = wilson_interval(2 / 3, 3)
    assert (row["success_low"], row["success_high"]) == (low, high)
    assert (row["crashed_low"], row["crashed_high"]) == wilson_interval(1 / 3, 3)
    assert "balancing_steps_low" not in row and "mean_abs_action_low" not in row  # not fractions: mean ± t
    wilson = f"0.6667 [{low:.3g}, {high:.3g}]"

    rep = REPRODUCTIONS["bicycle-lspi"]
    ours = our_numbers(rep, records, agg)
    assert ours["success"][0] == f"0.6667 [{low:.4f}, {high:.4f}]"
    text = write_report(ReproductionSetting(rep, rep.quick, quick=True, symmetry=True),
                        ReproductionResults(records, agg, ours), [], 1.0)
    assert wilson in text and "0.6667 ± " not in text and "Wilson interval" in text
    crash_low, crash_high = wilson_interval(1 / 3, 3)
    assert f"0.3333 [{crash_low:.3g}, {crash_high:.3g}]" in text

    study = SimpleNamespace(name="s", title="t")
    assert wilson in study_report(study, True, [("K = 2", "pendulum-lspi-50", records, agg)], [], 1.0)

    curve = plots.sweep_curve(agg, "success", bounds=(0.0, 1.0))
    assert (curve.low[0], curve.high[0]) == (low, high)
    steps = plots.sweep_curve(agg, "balancing_steps", bounds=(0.0, 15000.0))
    assert steps.low[0] == max(0.0, row["balancing_steps"] - row["balancing_steps_ci"])


def test_the_variants_table_gives_success_its_wilson_interval():
    from types import SimpleNamespace

    from sb3_adelta.evaluation.stats import aggregate, wilson_interval
    from sb3_adelta.experiments.reports import variants_report

    records = [_variant_record(100, [s] * 2, 10.0 + i, 0.5) for i, s in enumerate((True, True, False))]
    metrics = {"AdaptiveDeltaBicycle-v0": {"only": variant_metrics(records, 100)}}
    low, high = wilson_interval(2 / 3, 3)
    assert metrics["AdaptiveDeltaBicycle-v0"]["only"]["success_interval"] == [low, high]
    group = [("only", "bicycle-variant-only", records, aggregate(records))]
    text = variants_report(SimpleNamespace(name="v", title="t"), True, {"AdaptiveDeltaBicycle-v0": group}, metrics,
                           {"AdaptiveDeltaBicycle-v0": []}, 1.0)
    assert f"| only | 0.667 [{low:.3g}, {high:.3g}] |" in text  # the success curve's table
    assert f"| only | 0.6667 [{low:.3g}, {high:.3g}] | 2 / 3 |" in text  # the values table
    assert "0.6667 ± " not in text and "0.667 ± " not in text


def test_the_histogram_figure_leaves_out_the_delta_panel_where_there_is_no_delta(tmp_path):
    import matplotlib.image

    rng = np.random.default_rng(0)
    steps = 200
    base = dict(dt=0.02, theta=rng.normal(size=steps), theta_dot=rng.normal(size=steps), force=rng.normal(size=steps))
    with_delta = plots.Trace("adaptive delta", delta=2.0 ** rng.integers(0, 6, steps), **base)
    without = plots.Trace("continuous", delta=np.full(steps, np.nan), **base)  # what SAC's trace holds

    def histograms(trace, folder):
        path = next(p for p in plots.plot_run(trace, tmp_path / folder) if p.name == "force_delta_histograms.png")
        image = matplotlib.image.imread(path)[..., :3]
        return image, (image < 0.9).any(axis=(0, 2))  # which pixel columns hold anything but white

    both, drawn_both = histograms(with_delta, "both")
    alone, drawn_alone = histograms(without, "alone")
    assert alone.shape[1] < both.shape[1]  # one panel: no room kept for the missing one
    right = drawn_alone[int(0.6 * len(drawn_alone)):]  # the right part of the figure is drawn on, not left blank
    assert right.mean() > 0.3 and drawn_both[int(0.6 * len(drawn_both)):].mean() > 0.3
