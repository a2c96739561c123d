"""ScenarioEvalCallback: eval_curve.csv rows and TensorBoard scalars during a tiny DSACH run."""

from __future__ import annotations

import csv
import glob

import pytest

from sb3_dsach import DSACH
from sb3_dsach.workflow.callbacks import CURVE_FIELDS, ScenarioEvalCallback


def test_callback_writes_curve_and_tensorboard_scalars(tmp_path):
    model = DSACH(
        "MlpPolicy", "multilane-v0", policy_kwargs={"net_arch": [16, 16]}, buffer_size=500, learning_starts=50,
        train_freq=10, batch_size=32, tensorboard_log=str(tmp_path / "tb"), seed=0,
    )  # fmt: skip
    callback = ScenarioEvalCallback(eval_freq=100, n_episodes=2, log_dir=str(tmp_path / "run"), max_steps=30)
    model.learn(300, callback=callback)
    with open(tmp_path / "run" / "eval_curve.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == list(CURVE_FIELDS)
    assert [int(r["timesteps"]) for r in rows] == [0, 100, 200, 300]
    for row in rows:
        rates = [
            float(row[k]) for k in ("arrival_rate", "collision_rate", "out_of_area_rate", "timeout_rate")
        ]
        assert sum(rates) == pytest.approx(1.0) and int(row["episodes"]) == 2
    assert callback.last_metrics["episodes"] == 2

    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    (event_file,) = glob.glob(str(tmp_path / "tb" / "*" / "events.out.tfevents.*"))
    acc = EventAccumulator(event_file)
    acc.Reload()
    tags = acc.Tags()["scalars"]
    assert "scenario_eval/arrival_rate" in tags and "scenario_eval/collision_rate" in tags
    assert [e.step for e in acc.Scalars("scenario_eval/collision_rate")] == [0, 100, 200, 300]


def test_callback_rejects_bad_frequency():
    with pytest.raises(ValueError, match="eval_freq"):
        ScenarioEvalCallback(eval_freq=0)
