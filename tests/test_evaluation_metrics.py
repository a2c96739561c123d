"""Evaluation metrics and the reference-selection rule on synthetic records (no env, no model)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sb3_dsach.workflow.evaluation import (
    HELD_OUT_SEED_BASE,
    STEP_FIELDS,
    EvaluationResult,
    compute_metrics,
    episode_outcome,
    format_metrics,
    held_out_seeds,
    read_steps,
    write_results,
)
from sb3_dsach.workflow.reference_selection import choose_reference, normalise_preferences


def make_episode(episode, n_steps, outcome, speed=10.0, e_y=0.0, e_phi=0.0, e_v=0.0, cost=0.0, dx=1.0):
    """n_steps records with constant values; the last step carries the outcome flags."""
    records = []
    for step in range(1, n_steps + 1):
        last = step == n_steps
        records.append(
            {
                "episode": episode,
                "seed": HELD_OUT_SEED_BASE + episode,
                "step": step,
                "t": 0.1 * step,
                "x": dx * step,
                "speed": speed,
                "v_ref": speed,
                "e_y": e_y,
                "e_phi": e_phi,
                "e_v": e_v,
                "a_x": 0.0,
                "delta": 0.0,
                "reward": 1.0,
                "cost": cost,
                "event": "collision" if (last and outcome == "collision") else "normal",
                "reference": "keep",
                "lane": 1,
                "pref_left": None,
                "pref_keep": None,
                "pref_right": None,
                "shielded": False,
                "n_vehicles": 0,
                "crashed": last and outcome == "collision",
                "out_of_area": last and outcome == "out_of_area",
                "arrived": last and outcome == "arrival",
                "terminated": last and outcome != "timeout",
                "truncated": last and outcome == "timeout",
            }
        )
    return records


def test_rates_distance_and_collisions_per_km():
    records = (
        make_episode(0, 100, "arrival", dx=10.0)  # 1000 m
        + make_episode(1, 50, "collision", dx=10.0)  # 500 m
        + make_episode(2, 20, "out_of_area", dx=10.0)  # 200 m
        + make_episode(3, 30, "timeout", dx=10.0)  # 300 m
    )
    m = compute_metrics(records)
    assert m["episodes"] == 4 and m["steps"] == 200
    assert m["arrival_rate"] == 0.25 and m["collision_rate"] == 0.25
    assert m["out_of_area_rate"] == 0.25 and m["timeout_rate"] == 0.25
    assert m["km_driven"] == pytest.approx(2.0)
    assert m["collisions_per_1000km"] == pytest.approx(500.0)
    assert [e["outcome"] for e in m["per_episode"]] == ["arrival", "collision", "out_of_area", "timeout"]
    assert m["per_episode"][1]["distance_m"] == pytest.approx(500.0)


def test_tracking_errors_are_means_and_p95_of_absolute_values():
    ep0 = make_episode(0, 50, "arrival", e_y=-0.2, e_phi=0.01, e_v=-1.0, speed=8.0, cost=0.5)
    ep1 = make_episode(1, 50, "arrival", e_y=0.4, e_phi=-0.03, e_v=2.0, speed=12.0, cost=1.5)
    m = compute_metrics(ep0 + ep1)
    assert m["mean_abs_lateral_error"] == pytest.approx(0.3)
    assert m["p95_abs_lateral_error"] == pytest.approx(0.4)
    assert m["mean_abs_heading_error"] == pytest.approx(0.02)
    assert m["mean_abs_speed_error"] == pytest.approx(1.5)
    assert m["mean_speed"] == pytest.approx(10.0)
    assert m["mean_cost_per_step"] == pytest.approx(1.0)
    assert m["collisions_per_1000km"] == 0.0


def test_zero_distance_gives_no_rate_per_km():
    m = compute_metrics(make_episode(0, 3, "collision", dx=0.0))
    assert m["km_driven"] == 0.0 and m["collisions_per_1000km"] is None
    assert "n/a" in format_metrics(m)


def test_collision_on_arrival_step_counts_as_collision():
    ep = make_episode(0, 5, "collision")
    ep[-1]["arrived"] = True
    assert episode_outcome(ep[-1]) == "collision"


def test_bad_records_raise_clear_errors():
    with pytest.raises(ValueError, match="no records"):
        compute_metrics([])
    ep = make_episode(0, 5, "arrival")
    ep[-1]["arrived"] = False
    ep[-1]["terminated"] = False
    with pytest.raises(ValueError, match="without collision"):
        compute_metrics(ep)
    ep = make_episode(0, 5, "arrival")
    ep[2]["e_y"] = float("nan")
    with pytest.raises(ValueError, match="non-finite e_y"):
        compute_metrics(ep)
    interleaved = (
        make_episode(0, 2, "arrival") + make_episode(1, 2, "arrival") + make_episode(0, 2, "arrival")
    )
    with pytest.raises(ValueError, match="contiguous"):
        compute_metrics(interleaved)


def test_held_out_seeds_are_disjoint_from_small_training_seeds():
    seeds = held_out_seeds(50)
    assert seeds[0] == HELD_OUT_SEED_BASE == 10_000_000 and len(set(seeds)) == 50
    with pytest.raises(ValueError, match="episodes"):
        held_out_seeds(0)


def test_write_and_read_back(tmp_path):
    records = make_episode(0, 4, "arrival") + make_episode(1, 3, "timeout")
    records[0]["pref_left"] = 1.5
    result = EvaluationResult(metrics=compute_metrics(records), records=records)
    paths = write_results(result, tmp_path / "out", {"model": "m.zip"})
    metrics = json.loads(open(paths["metrics"]).read())
    assert metrics["model"] == "m.zip" and metrics["timeout_rate"] == 0.5
    columns = read_steps(paths["steps"])
    assert list(columns) == list(STEP_FIELDS)
    assert columns["pref_left"][0] == 1.5 and np.isnan(columns["pref_left"][1])
    assert list(columns["event"][:2]) == ["normal", "normal"]


# ----------------------------------------------------------------- reference-selection rule


def test_choose_reference_switches_only_beyond_the_hysteresis_margin():
    values = {"left": 101.0, "keep": 100.0, "right": None}
    assert choose_reference("keep", values, hysteresis=0.02) == "keep"  # +1 < 2 % of 100
    assert choose_reference("keep", values, hysteresis=0.005) == "left"  # +1 > 0.5 % of 100
    assert choose_reference("keep", {"left": 90.0, "keep": 100.0, "right": 130.0}, 0.1) == "right"
    # current lane unavailable (None) -> best valid one, whatever the margin
    assert choose_reference("right", values, hysteresis=10.0) == "left"
    # equal values never trigger a lane change
    assert choose_reference("keep", {"left": 5.0, "keep": 5.0, "right": 5.0}, 0.0) == "keep"


def test_choose_reference_rejects_bad_input():
    with pytest.raises(ValueError, match="'up'"):
        choose_reference("up", {"keep": 1.0}, 0.0)
    with pytest.raises(ValueError, match="hysteresis"):
        choose_reference("keep", {"keep": 1.0}, -1.0)
    with pytest.raises(ValueError, match="finite"):
        choose_reference("keep", {"keep": float("nan")}, 0.0)
    with pytest.raises(ValueError, match="no valid"):
        choose_reference("keep", {"left": None, "keep": None, "right": None}, 0.0)


def test_normalise_preferences_to_unit_interval():
    out = normalise_preferences({"left": -10.0, "keep": 30.0, "right": 10.0})
    assert out == pytest.approx({"left": 0.0, "keep": 1.0, "right": 0.5})
    assert normalise_preferences({"left": None, "keep": 3.0, "right": None}) == {
        "left": 0.0,
        "keep": 1.0,
        "right": 0.0,
    }
    assert normalise_preferences({"left": 2.0, "keep": 2.0, "right": 2.0}) == {
        "left": 1.0,
        "keep": 1.0,
        "right": 1.0,
    }
