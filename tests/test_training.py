"""``python -m sb3_dsach train``: config handling, and a run killed with SIGKILL that resumes."""

from __future__ import annotations

import csv
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sb3_dsach.workflow.checkpoint import list_checkpoints
from sb3_dsach.workflow.training import (
    build_parser,
    main,
    parse_overrides,
    prepare_hyperparams,
    read_hyperparams,
)

REPO = Path(__file__).resolve().parent.parent
from sb3_dsach.zoo_configs import CONFIG_DIR  # noqa: E402

ALGO = "dsach"
FREQ = 100
EPISODE = 20  # short Pendulum episodes so that the monitor file tracks progress finely
# Tiny networks and warm-up so that a run costs seconds on a shared CPU.
TINY = [
    "-params",
    "learning_starts:50",
    "buffer_size:5000",
    "batch_size:32",
    "policy_kwargs:dict(net_arch=[16, 16])",
    f"env_kwargs:{{'max_episode_steps': {EPISODE}}}",
]


def _train_cmd(log_dir: Path, timesteps: int, *extra: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "sb3_dsach",
        "train",
        "--algo",
        ALGO,
        "--env",
        "Pendulum-v1",
        "--conf-file",
        str(CONFIG_DIR / f"{ALGO}.yml"),
        "--timesteps",
        str(timesteps),
        "--seed",
        "3",
        "--log-dir",
        str(log_dir),
        "--checkpoint-freq",
        str(FREQ),
        "--device",
        "cpu",
        "--no-tensorboard",
        "--verbose",
        "0",
        *TINY,
        *extra,
    ]


def _env() -> dict[str, str]:
    return {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}


def _monitor_steps(log_dir: Path) -> int:
    with open(log_dir / "0.monitor.csv") as handle:
        next(handle)  # JSON header line
        return sum(int(row["l"]) for row in csv.DictReader(handle))


def test_sigkill_then_resume_loses_at_most_one_interval(tmp_path):
    log_dir = tmp_path / "run"
    process = subprocess.Popen(
        _train_cmd(log_dir, 100_000),
        cwd=tmp_path,
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    try:
        deadline = time.monotonic() + 90
        while len(list_checkpoints(log_dir / "checkpoints")) < 2:
            assert process.poll() is None, process.stdout.read().decode()
            assert time.monotonic() < deadline, "no checkpoint within 90 s"
            time.sleep(0.05)
        time.sleep(0.3)  # kill somewhere inside an interval, possibly while a checkpoint is written
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=10)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == -signal.SIGKILL
    steps_before_kill = _monitor_steps(log_dir)  # completed episodes only: a lower bound
    assert steps_before_kill >= FREQ

    total = steps_before_kill + 2 * FREQ
    result = subprocess.run(
        _train_cmd(log_dir, total, "--resume", "--verbose", "1"),
        cwd=tmp_path,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    match = re.search(
        r"resumed from .*ckpt_(\d+)\.json: (\d+) steps, replay buffer (\d+) transitions", result.stdout
    )
    assert match, result.stdout
    checkpoint_steps, resumed_steps, buffer_size = (int(g) for g in match.groups())
    assert checkpoint_steps == resumed_steps
    assert resumed_steps % FREQ == 0  # train_freq 1, one env: checkpoints land on multiples
    assert steps_before_kill - resumed_steps <= FREQ  # at most one interval lost
    assert buffer_size == resumed_steps  # every counted transition is in the buffer
    assert f"{total} steps; model saved" in result.stdout

    from sb3_dsach.workflow.training import algorithm_class

    model = algorithm_class(ALGO).load(log_dir / "model.zip", device="cpu", buffer_size=1)
    assert model.num_timesteps == total
    assert _monitor_steps(log_dir) >= total - EPISODE  # the monitor file was appended to, not replaced


def test_resume_falls_back_past_a_corrupt_checkpoint(tmp_path, capsys):
    log_dir = tmp_path / "run"
    assert main(_train_cmd(log_dir, 2 * FREQ)[4:]) == 0
    assert [t for t, _ in list_checkpoints(log_dir / "checkpoints")] == [FREQ, 2 * FREQ]
    newest = log_dir / "checkpoints" / f"ckpt_{2 * FREQ:012d}_replay_buffer.pkl"
    newest.write_bytes(newest.read_bytes()[:100])
    capsys.readouterr()
    with pytest.warns(RuntimeWarning, match="truncated or corrupt"):
        assert main([*_train_cmd(log_dir, 3 * FREQ)[4:], "--resume", "--verbose", "1"]) == 0
    out = capsys.readouterr().out
    assert "falling back to the previous checkpoint" in out
    assert f"resumed from {log_dir / 'checkpoints' / f'ckpt_{FREQ:012d}.json'}: {FREQ} steps" in out
    assert f"{3 * FREQ} steps; model saved" in out


def test_refuses_to_overwrite_and_resume_starts_a_new_run(tmp_path, capsys):
    from sb3_dsach.workflow.checkpoint import CheckpointError

    # --resume on a run killed before its first checkpoint starts it from step 0.
    (tmp_path / "early" / "checkpoints").mkdir(parents=True)
    assert main([*_train_cmd(tmp_path / "early", FREQ)[4:], "--resume"]) == 0
    assert "no checkpoint in" in capsys.readouterr().out
    assert [t for t, _ in list_checkpoints(tmp_path / "early" / "checkpoints")] == [FREQ]
    log_dir = tmp_path / "run"
    assert main(_train_cmd(log_dir, FREQ)[4:]) == 0
    with pytest.raises(
        CheckpointError, match=r"already holds a run \(checkpoints or model.zip\): pass --resume"
    ):
        main(_train_cmd(log_dir, FREQ)[4:])
    no_checkpoints = [*_train_cmd(tmp_path / "plain", FREQ)[4:], "--checkpoint-freq", "0"]
    assert main(no_checkpoints) == 0
    assert not list_checkpoints(tmp_path / "plain" / "checkpoints")
    with pytest.raises(CheckpointError, match="already holds a run"):
        main(no_checkpoints)
    with pytest.raises(CheckpointError, match="holds a finished run .* without checkpoints"):
        main([*no_checkpoints, "--resume"])


def test_help_documents_the_options(capsys):
    with pytest.raises(SystemExit) as exit_info:
        build_parser().parse_args(["--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    for option in (
        "--algo",
        "--env",
        "--conf-file",
        "--timesteps",
        "--seed",
        "--log-dir",
        "--checkpoint-freq",
        "--resume",
        "--eval-freq",
        "--keep-checkpoints",
        "--init-model",
    ):
        assert option in text


@pytest.mark.parametrize("algo", ["dsach", "dsac", "dsaclag", "sac"])
def test_every_pendulum_config_builds_its_algorithm(algo):
    import gymnasium as gym

    from sb3_dsach.workflow.training import algorithm_class

    setup = prepare_hyperparams(read_hyperparams(CONFIG_DIR / f"{algo}.yml", "Pendulum-v1"))
    env = setup.env_wrapper(gym.make("Pendulum-v1"))
    kwargs = {**setup.algo_kwargs, "buffer_size": 10}
    model = algorithm_class(algo)(env=env, device="cpu", **kwargs)
    env.reset(seed=0)
    info = env.step(env.action_space.sample())[4]
    assert "cost" in info and model.batch_size == 256


@pytest.mark.parametrize("algo", ["dsach", "dsac", "dsaclag", "sac"])
def test_every_multilane_config_builds_its_algorithm_with_the_papers_update_ratio(algo):

    from sb3_dsach import make_multilane_vec_env
    from sb3_dsach.replay.prioritized import HierarchicalPrioritizedReplayBuffer
    from sb3_dsach.workflow.registry import algorithm_class

    setup = prepare_hyperparams(read_hyperparams(CONFIG_DIR / f"{algo}.yml", "multilane-v0"))
    assert setup.n_timesteps == 4_000_000 and setup.env_kwargs == {}
    # one gradient step per sample batch of 20 env steps (20 scenes x train_freq 1)
    assert setup.n_envs == 20
    env = make_multilane_vec_env(setup.n_envs, seed=0)
    model = algorithm_class(algo)(env=env, device="cpu", **{**setup.algo_kwargs, "buffer_size": 40})
    assert (model.train_freq.frequency, model.gradient_steps, model.batch_size) == (1, 1, 256)
    assert model.n_envs * model.train_freq.frequency == 20
    if algo != "sac":
        assert isinstance(model.replay_buffer, HierarchicalPrioritizedReplayBuffer)
    if algo == "dsaclag":
        assert model.cost_limit == 25.0 and model.lagrangian.value == 0.0


def test_paper_config_maps_to_constructor_arguments():
    from torch import nn

    setup = prepare_hyperparams(read_hyperparams(CONFIG_DIR / "dsach.yml", "multilane-v0"))
    assert setup.n_timesteps == 4_000_000  # 2e5 iterations x 20 env steps
    kwargs = setup.algo_kwargs
    assert setup.n_envs == 20  # the paper's sample batch: 20 scenes, one gradient step per collection
    assert (kwargs["train_freq"], kwargs["gradient_steps"], kwargs["batch_size"]) == (1, 1, 256)
    assert (kwargs["learning_rate"], kwargs["actor_learning_rate"], kwargs["alpha_learning_rate"]) == (
        1e-4,
        3e-4,
        3e-4,
    )
    assert (kwargs["harmonic_rho"], kwargs["cost_weight"], kwargs["learning_starts"]) == (0.9, 1.0, 10_000)
    assert kwargs["policy_kwargs"] == {"net_arch": [256, 256, 256], "activation_fn": nn.GELU}
    assert setup.env_kwargs == {}  # rl-zoo3 does not pass env_kwargs to its eval env: defaults must do


def test_hyperparameter_handling_errors_and_schedules():
    assert parse_overrides(["batch_size:64", "ent_coef:auto", "train_freq:[1, 'episode']"]) == {
        "batch_size": 64,
        "ent_coef": "auto",
        "train_freq": [1, "episode"],
    }
    with pytest.raises(ValueError, match="'batch_size64' is not of the form key:value"):
        parse_overrides(["batch_size64"])
    setup = prepare_hyperparams({"n_timesteps": 1e3, "learning_rate": "lin_0.001", "train_freq": [1, "step"]})
    assert setup.n_timesteps == 1000 and setup.algo_kwargs["train_freq"] == (1, "step")
    assert setup.algo_kwargs["learning_rate"](0.5) == pytest.approx(5e-4)
    with pytest.raises(ValueError, match="'normalize' is an rl-zoo3 ExperimentManager feature"):
        prepare_hyperparams({"n_timesteps": 10, "normalize": True})
    with pytest.raises(ValueError, match="no n_timesteps"):
        prepare_hyperparams({"policy": "MlpPolicy"})
    # env_kwargs from the command line is an rl-zoo3 expression string, as policy_kwargs
    overrides = parse_overrides(["env_kwargs:dict(config=dict(cost_weights=dict(rho_at=5.0)))"])
    setup = prepare_hyperparams({"n_timesteps": 10, **overrides})
    assert setup.env_kwargs == {"config": {"cost_weights": {"rho_at": 5.0}}}
    with pytest.raises(ValueError, match=r"env_kwargs must be a dict, got \[1\]"):
        prepare_hyperparams({"n_timesteps": 10, "env_kwargs": [1]})
    with pytest.raises(ValueError, match="'exp_0.1' is not a number or lin_"):
        prepare_hyperparams({"n_timesteps": 10, "actor_learning_rate": "exp_0.1"})
    with pytest.raises(ValueError, match="no entry for 'CartPole-v1'"):
        read_hyperparams(CONFIG_DIR / "dsach.yml", "CartPole-v1")
    with pytest.raises(ValueError, match="unknown algorithm 'ppo'"):
        from sb3_dsach.workflow.training import algorithm_class

        algorithm_class("ppo")


def test_multilane_with_scenario_evaluation(tmp_path):
    log_dir = tmp_path / "run"
    args = [
        "--algo",
        "dsach",
        "--timesteps",
        "200",
        "--log-dir",
        str(log_dir),
        "--checkpoint-freq",
        "100",
        "--eval-freq",
        "100",
        "--eval-episodes",
        "1",
        "--device",
        "cpu",
        "--no-tensorboard",
        "--verbose",
        "0",
        "-params",
        "learning_starts:100",
        "buffer_size:1000",
    ]
    assert main(args) == 0
    with open(log_dir / "eval_curve.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert [int(row["timesteps"]) for row in rows] == [0, 100, 200]
    assert all(0.0 <= float(row["collision_rate"]) <= 1.0 for row in rows)
    assert [t for t, _ in list_checkpoints(log_dir / "checkpoints")] == [100, 200]


def _pendulum_with_cost():
    import gymnasium as gym

    from sb3_dsach.wrappers import CostWrapper, PendulumCost

    return CostWrapper(gym.make("Pendulum-v1"), PendulumCost(limit=1.0))


def test_warm_start_copies_weights_entropy_and_cost_unit_and_nothing_else(tmp_path):
    import torch as th

    from sb3_dsach import DSAC, DSACH
    from sb3_dsach.workflow.models import warm_start

    small = dict(policy_kwargs=dict(net_arch=[16, 16]), learning_starts=20, batch_size=16, buffer_size=500)
    source = DSACH("MlpPolicy", _pendulum_with_cost(), seed=1, ent_coef="auto_0.3", **small)
    source.learn(60)
    assert source.cost_scale > 0
    source.save(tmp_path / "source.zip")

    fresh = DSACH("MlpPolicy", _pendulum_with_cost(), seed=2, learning_rate=5e-4, **small)
    assert not th.equal(fresh.actor.mu.weight, source.actor.mu.weight)
    warm_start(fresh, tmp_path / "source.zip")
    for (name, mine), (_, theirs) in zip(fresh.policy.state_dict().items(), source.policy.state_dict().items()):
        assert th.equal(mine, theirs), name  # actor, critics and their targets
    assert th.equal(fresh.log_ent_coef, source.log_ent_coef)
    assert fresh.cost_scale == source.cost_scale
    assert fresh.actor.optimizer.state_dict()["state"].keys() == source.actor.optimizer.state_dict()["state"].keys()
    # this run's own: step counter, empty buffer, hyper-parameters
    assert fresh.num_timesteps == 0 and fresh.replay_buffer.size() == 0
    assert fresh.learning_rate == 5e-4
    fresh.learn(30)  # and it trains on

    with pytest.raises(ValueError, match=r"source\.zip'?: its networks do not fit this run's"):
        warm_start(DSACH("MlpPolicy", _pendulum_with_cost(), policy_kwargs=dict(net_arch=[8])), tmp_path / "source.zip")
    with pytest.raises(ValueError, match="holds a dsach model; this run trains dsac"):
        warm_start(DSAC("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[16, 16])), tmp_path / "source.zip")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        warm_start(fresh, tmp_path / "missing.zip")


def test_init_model_option_starts_a_new_run_from_a_saved_model(tmp_path, capsys):
    from sb3_dsach import DSACH

    source = tmp_path / "source"
    assert main([*_train_cmd(source, 2 * FREQ)[4:], "--checkpoint-freq", "0"]) == 0
    # fewer steps than learning_starts: no gradient step, so the new run's model is the source's
    start = tmp_path / "start"
    args = [*_train_cmd(start, 10)[4:], "--checkpoint-freq", "0", "--init-model", str(source / "model.zip")]
    capsys.readouterr()
    assert main([*args, "--verbose", "1"]) == 0
    assert f"entropy coefficient from {source / 'model.zip'}" in capsys.readouterr().out
    a, b = DSACH.load(source / "model.zip"), DSACH.load(start / "model.zip")
    assert b.num_timesteps == 10
    assert all(
        (x == y).all() for x, y in zip(a.policy.state_dict().values(), b.policy.state_dict().values())
    )
    assert a.log_ent_coef.item() == b.log_ent_coef.item()
    assert "init_model" in (start / "config.yml").read_text()
    with pytest.raises(FileNotFoundError, match="--init-model .*nothing.zip' is not a file"):
        main([*_train_cmd(tmp_path / "bad", 10)[4:], "--init-model", str(tmp_path / "nothing.zip")])
