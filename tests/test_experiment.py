import json

import pytest

from sb3_dsach.workflow.experiment import (
    RunSpec,
    best_run,
    comparison_markdown,
    main,
    parse_arms,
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
    with pytest.raises(SystemExit, match="--long-route-episodes must be >= 0, got -1"):
        main(["--timesteps", "10", "--long-route-episodes", "-1"])


def test_arms_of_one_algorithm_with_two_configs():
    from sb3_dsach.zoo_configs import conf_file

    arms = parse_arms(["dsac", "dsach", "dsach:dsach_tuned"])
    assert arms == [("dsac", "", None), ("dsach", "", None), ("dsach", "dsach_tuned", str(conf_file("dsach_tuned")))]
    assert parse_arms(["dsach"], conf_dir="/cfg") == [("dsach", "", "/cfg/dsach.yml")]
    for bad, message in (
        (["ppo:dsach_tuned"], "unknown algorithm 'ppo' in --algos 'ppo:dsach_tuned'"),
        (["dsach:nope"], "--algos 'dsach:nope': --conf-file 'nope' is neither a file nor a bundled config"),
        (["dsach", "dsach"], "--algos names an arm twice"),
    ):
        with pytest.raises(SystemExit, match=message):
            parse_arms(bad)
    tuned = RunSpec("dsach", 1, 10, conf_file=arms[2][2], label="dsach_tuned")
    assert tuned.name == "dsach_tuned_seed1" and tuned.arm == "dsach_tuned"
    argv = tuned.train_argv("/tmp/x")
    assert argv[argv.index("--algo") + 1] == "dsach" and argv[argv.index("--conf-file") + 1] == arms[2][2]
    specs = [RunSpec("dsach", 0, 10), tuned]
    metrics = {"dsach_seed0": fake_metrics(0.2, 0.0), "dsach_tuned_seed1": fake_metrics(0.9, 0.0)}
    assert set(summarise(specs, metrics)) == {"dsach", "dsach_tuned"}
    assert "| **dsach_tuned** (1 seed) | 0.9 [0.9, 0.9]" in comparison_markdown(specs, metrics, episodes=50)
    assert best_run(specs, metrics).name == "dsach_tuned_seed1"  # the best DSACH of any arm


def test_local_pool_grid_end_to_end(tmp_path):
    specs = [
        RunSpec(algo, 0, 300, eval_freq=150, eval_episodes=1, checkpoint_freq=0, hyperparams=TINY)
        for algo in ("dsac", "dsach")
    ]
    report = run_experiment(specs, tmp_path, episodes=2, workers=2, long_route_episodes=1)
    for spec in specs:
        assert (tmp_path / "runs" / spec.name / "model.zip").exists()
        assert (tmp_path / "eval" / spec.name / "metrics.json").exists()
        long_route = json.loads((tmp_path / "eval_long_route" / spec.name / "metrics.json").read_text())
        assert long_route["long_route"] is True and long_route["env_config"]["route_length"] == 12_000
    assert report["long_route"]["episodes"] == 1 and set(report["long_route"]["runs"]) == {"dsac_seed0", "dsach_seed0"}
    assert "Final evaluation on 1 held-out scenarios on the 12 km long route" in (tmp_path / "comparison.md").read_text()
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
