"""``python -m sb3_dsach demo`` end to end with a tiny budget."""

from __future__ import annotations

import csv
import json

import yaml

from sb3_dsach.workflow.cli import main
from sb3_dsach.workflow.demo import demo_hyperparameters
from sb3_dsach.workflow.plots import STAT_FIGURES


def test_demo_writes_model_metrics_figures_and_video(tmp_path, capsys):
    out = tmp_path / "demo_output"
    (out / "train").mkdir(parents=True)
    (out / "train" / "eval_curve.csv").write_text("timesteps,arrival_rate\n999,1.0\n")  # an earlier demo's curve
    (out / "train" / "tb").mkdir()
    (out / "train" / "tb" / "events.out.tfevents.old").write_text("")  # and its TensorBoard events
    (out / "model.zip").write_text("an earlier demo's model")
    assert main(["demo", "--out", str(out), "--timesteps", "300", "--eval-episodes", "2", "--eval-freq", "150",
                 "--no-progress"]) == 0  # fmt: skip
    printed = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["timesteps_trained"] == 300 and not summary["stopped_by_wall_clock"]
    assert (out / "model.zip").stat().st_size > 10_000
    with open(out / "train" / "eval_curve.csv", newline="") as fh:
        assert [int(r["timesteps"]) for r in csv.DictReader(fh)] == [0, 150, 300]
    assert not (out / "train" / "tb" / "events.out.tfevents.old").exists()
    # trained by `sb3-dsach train`'s trainer: train/ is its run folder, with the demo's hyper-parameters
    config = yaml.safe_load((out / "train" / "config.yml").read_text())
    assert config["hyperparams"] == {"n_timesteps": 300, **demo_hyperparameters(300)}
    assert config["args"]["checkpoint_freq"] == 0 and not (out / "train" / "checkpoints").exists()
    assert (out / "train" / "0.monitor.csv").exists() and (out / "train" / "progress.csv").exists()
    metrics = json.loads((out / "eval" / "metrics.json").read_text())
    assert metrics["episodes"] == 2 and metrics["reference_selection"] is not False
    assert sum(metrics[f"{k}_rate"] for k in ("arrival", "collision", "out_of_area", "timeout")) == 1.0
    assert (out / "eval" / "steps.csv").stat().st_size > 1_000
    for name in ("training_curves.png", *STAT_FIGURES):
        assert (out / "figures" / name).stat().st_size > 10_000, name
    assert (out / "video" / "multilane-episode-0.mp4").stat().st_size > 1_000
    assert list((out / "video" / "frames").glob("*.png"))
    for path in (summary["model"], summary["metrics"], summary["videos"][0]):
        assert path in printed


def test_demo_hyperparameters_keep_the_paper_values():
    hp = demo_hyperparameters(100_000)
    assert (hp["learning_rate"], hp["actor_learning_rate"], hp["alpha_learning_rate"]) == (1e-4, 3e-4, 3e-4)
    assert (hp["batch_size"], hp["harmonic_rho"], hp["cost_weight"], hp["gamma"]) == (256, 0.9, 1.0, 0.99)
    assert hp["buffer_size"] == 100_000 and hp["learning_starts"] == 5_000
