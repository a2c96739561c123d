import json

import pytest

from sb3_dsach.workflow.experiment import (
    RunSpec,
    best_run,
    comparison_markdown,
    main,
    run_experiment,
    run_grid,
    summarise,
)

TINY = ["learning_starts:50", "batch_size:32", "buffer_size:2000", "train_freq:10", "policy_kwargs:dict(net_arch=[32, 32])"]


def fake_metrics(arrival, collision, cost=0.1):
    return {
        "arrival_rate": arrival, "collision_rate": collision, "out_of_area_rate": 0.0,
        "timeout_rate": 1 - arrival - collision, "collisions_per_1000km": None, "km_driven": 1.0,
        "mean_speed": 10.0, "mean_abs_speed_error": 1.0, "mean_abs_lateral_error": 0.2,
        "p95_abs_lateral_error": 0.5, "mean_abs_heading_error": 0.01, "mean_cost_per_step": cost,
    }  # fmt: skip


def test_summary_table_and_best_run():
    specs = [RunSpec("dsac", 0, 10), RunSpec("dsach", 0, 10), RunSpec("dsach", 1, 10)]
    metrics = {
        "dsac_seed0": fake_metrics(0.5, 0.3),
        "dsach_seed0": fake_metrics(0.8, 0.1, cost=0.3),
        "dsach_seed1": fake_metrics(0.8, 0.1, cost=0.2),
    }
    summary = summarise(specs, metrics)
    assert summary["dsach"]["arrival_rate"] == {"mean": 0.8, "min": 0.8, "max": 0.8}
    assert summary["dsac"]["collision_rate"]["mean"] == 0.3
    assert "collisions_per_1000km" not in summary["dsac"]  # None everywhere: no distance
    table = comparison_markdown(specs, metrics, episodes=50)
    assert "| **dsach** (2 seeds) | 0.8 [0.8, 0.8]" in table
    assert "| dsac_seed0 | 0.5 | 0.3 |" in table
    assert best_run(specs, metrics).name == "dsach_seed1"  # tie on arrival and collision: lower cost
    assert best_run(specs, metrics, algo="dsaclag") is None


def test_run_arguments_resume_and_unknown_algorithm():
    spec = RunSpec("dsach", 3, 1000, hyperparams=["batch_size:8"])
    argv = spec.train_argv("/tmp/x", resume=True)
    assert argv[:3] == ["train", "--algo", "dsach"] and argv[-1] == "--resume"
    assert argv[argv.index("--hyperparams") + 1] == "batch_size:8"
    with pytest.raises(SystemExit, match="unknown algorithm"):
        main(["--algos", "ppo", "--timesteps", "10"])
    with pytest.raises(SystemExit, match="--timesteps"):
        main(["--timesteps", "0"])


def test_local_pool_grid_end_to_end(tmp_path):
    specs = [
        RunSpec(algo, 0, 300, eval_freq=150, eval_episodes=1, checkpoint_freq=0, hyperparams=TINY)
        for algo in ("dsac", "dsach")
    ]
    report = run_experiment(specs, tmp_path, episodes=2, workers=2)
    for spec in specs:
        assert (tmp_path / "runs" / spec.name / "model.zip").exists()
        assert (tmp_path / "eval" / spec.name / "metrics.json").exists()
    assert report["best_dsach"] == "dsach_seed0"
    assert (tmp_path / "training_curves.png").stat().st_size > 10_000
    assert all(path.endswith(".png") for path in report["statistics_figures"])
    saved = json.loads((tmp_path / "comparison.json").read_text())
    assert saved["runs"]["dsac_seed0"]["metrics"]["episodes"] == 2
    # a second call trains nothing: the final models exist
    mtime = (tmp_path / "runs" / "dsac_seed0" / "model.zip").stat().st_mtime
    run_grid(specs, tmp_path)
    assert (tmp_path / "runs" / "dsac_seed0" / "model.zip").stat().st_mtime == mtime


def test_ray_tasks_ship_runs_back(tmp_path):
    import ray  # the test extra installs it (sb3_dsach[distributed])
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        specs = [RunSpec("dsach", seed, 200, checkpoint_freq=0, hyperparams=TINY) for seed in (0, 1)]
        run_dirs = run_grid(specs, tmp_path, workers=2, ray_address="local")
    finally:
        ray.shutdown()
    for run_dir in run_dirs:
        assert (run_dir / "model.zip").stat().st_size > 1000
        assert (run_dir / "config.yml").exists()
