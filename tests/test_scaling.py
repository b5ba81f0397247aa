"""The scaling study: its cells, one unit of each kind trained and tested, and its table and targets."""

import json

import pytest

from sb3_adelta.experiments import scaling
from sb3_adelta.experiments.store import Unit


def test_the_cells_cover_every_scheme_and_n_and_record_the_joint_refusal():
    config = scaling.scaling_config(quick=False)
    cells = config["cells"]
    assert [(c["scheme"], c["n"]) for c in cells] == [(s.label, n) for s in scaling.SCALING.schemes
                                                      for n in scaling.SCALING.full.ns]
    refused = [(c["scheme"], c["n"]) for c in cells if c["refused"] is not None]
    # 2^17 joint decisions: the front end's own refusal, the only one
    assert refused == [("joint decisions (DQN)", 17)]
    assert "16" in next(c["refused"] for c in cells if c["refused"])
    for c in cells:
        if c["refused"] is None:
            assert c["hyperparams"]["env_kwargs"]["n"] == c["n"]
    grid = next(c for c in cells if c["scheme"] == "DiscretizeAction + DecQN" and c["n"] == 4)
    assert grid["hyperparams"]["env_wrapper"] == [{"gymnasium.wrappers.DiscretizeAction": {"bins": 5,
                                                                                         "multidiscrete": True}}]
    # DecQN from the mean reward and from each pendulum's own (the shipped entry's)
    heads = {c["scheme"]: c["hyperparams"].get("head_rewards") for c in cells if c["algo"] == "decqn" and c["n"] == 4}
    assert heads == {"DecQN (mean reward)": None, scaling.TARGET_SCHEME: "rewards", "DiscretizeAction + DecQN": None}
    json.dumps(config)  # the sweep's manifest holds it


def test_one_unit_trains_tests_and_times_its_updates_and_a_refused_cell_costs_nothing():
    config = scaling.scaling_config(quick=True)
    cells = config["cells"]
    decqn = next(i for i, c in enumerate(cells, 1) if c["scheme"] == scaling.TARGET_SCHEME and c["n"] == 2)
    rec, = scaling.scaling_work(config, [Unit(decqn, 0, 7)])
    assert rec["scheme"] == scaling.TARGET_SCHEME and rec["n"] == 2 and rec["refused"] is None
    assert 0.0 <= rec["up_fraction"] <= 1.0 and rec["success"] <= rec["up_fraction"]
    assert rec["mean_abs_action"] > 0 and rec["update_seconds"] > 0 and rec["train_seconds"] > 0
    # the online network (not its target copy): a torso and 2 heads of 2 decisions, 6 inputs (θ, θ̇ of 2
    # pendulums and their F) → 64 → 64 → 4
    assert rec["parameters"] == (6 * 64 + 64) + (64 * 64 + 64) + (64 * 4 + 4)
    full = scaling.scaling_config(quick=False)
    joint17 = next(i for i, c in enumerate(full["cells"], 1) if c["n"] == 17 and c["refused"])
    rec, = scaling.scaling_work(full, [Unit(joint17, 0, 7)])
    assert rec["refused"] and all(rec[m] is None for m in scaling.METRICS)


def _records() -> tuple[dict, list[dict]]:
    decqn = scaling.TARGET_SCHEME
    config = {"cells": [{"scheme": decqn, "n": 1, "refused": None}, {"scheme": decqn, "n": 17, "refused": None},
                        {"scheme": "joint decisions (DQN)", "n": 17, "refused": "too many"}]}
    values = {1: (0.95, 0.002), 2: (0.80, 0.0025)}
    records = [{"size": size, "repeat": r, "up_fraction": up + 0.01 * (2 * r - 1), "success": up,
                "mean_abs_action": 3.0, "action_tv_per_second": 100.0, "parameters": 1000, "update_seconds": dt,
                "train_seconds": 10.0}
               for size, (up, dt) in values.items() for r in range(2)]
    records.append({"size": 3, "repeat": 0, **dict.fromkeys(scaling.METRICS)})
    return config, records


def test_rows_targets_and_report_from_known_records():
    config, records = _records()
    rows = scaling.scaling_rows(config, records, n_seeds=2)
    assert [r["seeds"] for r in rows] == [2, 2, 1]
    assert rows[0]["up_fraction"] == pytest.approx(0.95) and rows[1]["update_seconds"] == pytest.approx(0.0025)
    assert rows[2]["up_fraction"] is None and rows[2]["refused"] == "too many"
    goal = scaling.targets(rows)
    assert goal["n"] == [1, 17] and goal["update_cost_ratio"] == pytest.approx(1.25)
    assert goal["up_fraction_drop"] == pytest.approx(0.15)
    text = scaling.scaling_report(False, rows, goal, 12.0)
    assert f"| {scaling.TARGET_SCHEME} | 17 | 0.80 ± 0.13 |" in text and "refused: too many" in text
    assert "one update costs 1.25× (target ≤ 1.5×)" in text and "drops by 15 points (target ≤ 10)" in text
