"""rl-zoo3 bridge: registration, optuna samplers, and tiny train / enjoy / record_video runs
through rl-zoo3's own entry functions (``sb3-dsach zoo``)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import optuna
import pytest

REPO = Path(__file__).resolve().parent.parent
from sb3_dsach.zoo_configs import CONFIG_DIR  # noqa: E402

# Tiny budget: 16-unit networks, 50 warm-up steps, 20-step Pendulum episodes.
TINY = [
    "-params",
    "learning_starts:50",
    "buffer_size:5000",
    "batch_size:32",
    "policy_kwargs:dict(net_arch=[16, 16])",
    "--env-kwargs",
    "max_episode_steps:20",
]


def _zoo(*args: str, cwd: Path, timeout: int = 120) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    result = subprocess.run(
        [sys.executable, "-m", "sb3_dsach.zoo", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return result


def _train_args(algo: str, n: int, *extra: str) -> list[str]:
    return [
        "train",
        "--algo",
        algo,
        "--env",
        "Pendulum-v1",
        "--conf-file",
        str(CONFIG_DIR / f"{algo}.yml"),
        "-n",
        str(n),
        "--seed",
        "0",
        "-f",
        "logs",
        "--eval-freq",
        "-1",
        "--device",
        "cpu",
        "--verbose",
        "0",
        *TINY,
        *extra,
    ]


def test_register_patches_every_rl_zoo3_table():
    import rl_zoo3
    import rl_zoo3.enjoy
    import rl_zoo3.exp_manager
    import rl_zoo3.hyperparams_opt
    import rl_zoo3.train

    from sb3_dsach import DSAC, DSACH, DSACLag
    from sb3_dsach.workflow.zoo import register_algorithms

    register_algorithms()
    for table in (rl_zoo3.ALGOS, rl_zoo3.train.ALGOS, rl_zoo3.enjoy.ALGOS, rl_zoo3.exp_manager.ALGOS):
        assert table["dsach"] is DSACH and table["dsac"] is DSAC and table["dsaclag"] is DSACLag
        assert table["sac"].__name__ == "SAC"  # rl-zoo3's own entries stay
    for name in ("dsac", "dsach", "dsaclag"):
        assert name in rl_zoo3.hyperparams_opt.HYPERPARAMS_SAMPLER
        assert name in rl_zoo3.hyperparams_opt.HYPERPARAMS_CONVERTER
    register_algorithms(inference=True)
    assert rl_zoo3.ALGOS["dsach"] is not DSACH and issubclass(rl_zoo3.ALGOS["dsach"], DSACH)
    register_algorithms()
    assert rl_zoo3.ALGOS["dsach"] is DSACH


@pytest.mark.parametrize("algo", ["dsac", "dsach", "dsaclag"])
def test_sampler_and_converter_agree_and_build_a_model(algo):
    import gymnasium as gym

    from sb3_dsach.workflow.training import algorithm_class
    from sb3_dsach.workflow.zoo_hyperparams import HYPERPARAMS_CONVERTER, HYPERPARAMS_SAMPLER
    from sb3_dsach.wrappers import PendulumCostWrapper

    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=1))
    for _ in range(3):
        trial = study.ask()
        sampled = HYPERPARAMS_SAMPLER[algo](trial, 1, 1, {})
        assert HYPERPARAMS_CONVERTER[algo](trial.params) == sampled  # --trial-id reloads the same values
        assert sampled["gradient_steps"] == 1 and sampled["train_freq"] in (1, 4, 10, 20)
        assert 64 <= sampled["batch_size"] <= 512 and 0.95 <= sampled["gamma"] < 1
        if algo == "dsach":
            assert 0.0 <= sampled["harmonic_rho"] <= 0.95 and 0.1 <= sampled["cost_weight"] <= 10
        else:
            assert "harmonic_rho" not in sampled
        assert ("lagrangian_lr" in sampled) == (algo == "dsaclag")
        env = PendulumCostWrapper(gym.make("Pendulum-v1"))
        model = algorithm_class(algo)("MlpPolicy", env, buffer_size=10, device="cpu", **sampled)
        assert model.batch_size == sampled["batch_size"]
        study.tell(trial, 0.0)


def test_killed_train_resumes_then_enjoy_and_video(tmp_path):
    """DSACH through rl-zoo3's train, killed with SIGKILL, resumed with --resume; then enjoy, record_video."""
    import signal
    import time

    from sb3_dsach.workflow.checkpoint import list_checkpoints

    run = tmp_path / "logs" / "dsach" / "Pendulum-v1_1"
    process = subprocess.Popen(
        [sys.executable, "-m", "sb3_dsach.zoo", *_train_args("dsach", 100_000, "--checkpoint-freq", "100")],
        cwd=tmp_path,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    try:
        deadline = time.monotonic() + 90
        while len(list_checkpoints(run / "checkpoints")) < 2:
            assert process.poll() is None, process.stdout.read().decode()[-3000:]
            assert time.monotonic() < deadline, "no checkpoint within 90 s"
            time.sleep(0.05)
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=10)
    finally:
        if process.poll() is None:
            process.kill()
    assert not (run / "Pendulum-v1.zip").exists()  # killed before the end
    last = list_checkpoints(run / "checkpoints")[-1][0]
    assert last >= 200 and last % 100 == 0

    total = last + 100
    resumed = _zoo(*_train_args("dsach", total, "--checkpoint-freq", "100", "--resume"), cwd=tmp_path)
    assert f"Resuming {Path('logs') / 'dsach' / 'Pendulum-v1_1'}" in resumed.stdout
    match = re.search(r"ckpt_\d+\.json \((\d+) steps\)", resumed.stdout)
    assert match and last <= int(match.group(1)) <= last + 100, resumed.stdout[-2000:]
    assert not (tmp_path / "logs" / "dsach" / "Pendulum-v1_2").exists()  # same run folder
    # The monitor file was appended to, not replaced: the episodes before the kill stay.
    with open(run / "0.monitor.csv") as handle:
        episode_steps = sum(int(line.split(",")[1]) for line in list(handle)[2:])
    assert episode_steps >= total - 20

    from sb3_dsach import DSACH

    model = DSACH.load(run / "Pendulum-v1.zip", device="cpu", buffer_size=1)
    assert model.num_timesteps == total

    enjoyed = _zoo(
        "enjoy",
        "--algo",
        "dsach",
        "--env",
        "Pendulum-v1",
        "-f",
        "logs",
        "--no-render",
        "-n",
        "45",
        "--env-kwargs",
        "max_episode_steps:20",
        "--device",
        "cpu",
        cwd=tmp_path,
    )
    assert len(re.findall(r"Episode Reward: -?\d", enjoyed.stdout)) == 2
    assert "Mean episode length: 20.00" in enjoyed.stdout

    _zoo(
        "record_video",
        "--algo",
        "dsach",
        "--env",
        "Pendulum-v1",
        "-f",
        "logs",
        "-n",
        "30",
        "-o",
        "videos",
        cwd=tmp_path,
    )
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


def test_enjoy_loader_does_not_allocate_the_replay_buffer(tmp_path):
    import gymnasium as gym
    import rl_zoo3

    from sb3_dsach import DSACH
    from sb3_dsach.workflow.zoo import register_algorithms
    from sb3_dsach.wrappers import PendulumCostWrapper

    env = PendulumCostWrapper(gym.make("Pendulum-v1"))
    DSACH("MlpPolicy", env, buffer_size=1_000_000, policy_kwargs={"net_arch": [8]}, device="cpu").save(
        tmp_path / "m"
    )
    try:
        register_algorithms(inference=True)
        loaded = rl_zoo3.ALGOS["dsach"].load(tmp_path / "m.zip", device="cpu")
    finally:
        register_algorithms()
    assert type(loaded) is DSACH
    assert loaded.buffer_size == 1 and loaded.replay_buffer.buffer_size == 1
    assert loaded.replay_buffer.observations.nbytes < 1_000


def test_two_processes_share_one_optuna_study(tmp_path):
    """Distributed search: two workers on one sqlite storage finish trials of one study."""
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    workers = []
    for seed in (1, 2):
        args = _train_args("dsach", 100)
        args[args.index("--seed") + 1] = str(seed)
        args += [
            "-optimize",
            "--n-trials",
            "1",
            "--storage",
            storage,
            "--study-name",
            "shared",
            "--n-evaluations",
            "1",
            "--eval-episodes",
            "1",
            "--n-startup-trials",
            "1",
            "--no-optim-plots",
            "--sampler",
            "random",
            "--pruner",
            "none",
        ]
        workers.append(
            subprocess.Popen(
                [sys.executable, "-m", "sb3_dsach.zoo", *args],
                cwd=tmp_path,
                env=env,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
            )
        )
    outputs = [worker.communicate(timeout=180)[0] for worker in workers]
    for worker, output in zip(workers, outputs):
        assert worker.returncode == 0, output[-3000:]
    study = optuna.load_study(study_name="shared", storage=storage)
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    assert len(complete) == 2  # one trial per worker, in the same study
    assert all("harmonic_rho" in t.params and "cost_weight" in t.params for t in complete)
    assert len({t.params["learning_rate"] for t in complete}) == 2  # different seeds, different samples


def test_multilane_paper_config_through_rl_zoo3(tmp_path):
    """The multilane-v0 entry as written (hierarchical prioritized replay, 256x3 GELU, 20 scenes in one
    MultiLaneVecEnv, train_freq 1)."""
    args = [
        "train",
        "--algo",
        "dsach",
        "--env",
        "multilane-v0",
        "--conf-file",
        str(CONFIG_DIR / "dsach.yml"),
        "-n",
        "160",
        "-params",
        "learning_starts:100",
        "buffer_size:1000",
        "-f",
        "logs",
        "--seed",
        "0",
        "--eval-freq",
        "-1",
        "--device",
        "cpu",
        "--verbose",
        "0",
    ]
    _zoo(*args, cwd=tmp_path)
    config = (tmp_path / "logs" / "dsach" / "multilane-v0_1" / "multilane-v0" / "config.yml").read_text()
    assert "sb3_dsach.replay.prioritized.HierarchicalPrioritizedReplayBuffer" in config

    from sb3_dsach import DSACH
    from sb3_dsach.replay.prioritized import HierarchicalPrioritizedReplayBuffer

    model = DSACH.load(
        tmp_path / "logs" / "dsach" / "multilane-v0_1" / "multilane-v0.zip", device="cpu", buffer_size=1
    )
    assert model.num_timesteps == 160 and model.train_freq.frequency == 1 and model.n_envs == 20
    # the bridge stepped the 20 scenes as one MultiLaneVecEnv: one episode log, not one per DummyVecEnv env
    run_dir = tmp_path / "logs" / "dsach" / "multilane-v0_1"
    assert sorted(p.name for p in run_dir.glob("*.monitor.csv")) == ["0.monitor.csv"]
    assert model.replay_buffer_class is HierarchicalPrioritizedReplayBuffer
    enjoyed = _zoo(
        "enjoy",
        "--algo",
        "dsach",
        "--env",
        "multilane-v0",
        "-f",
        "logs",
        "--no-render",
        "-n",
        "30",
        "--device",
        "cpu",
        cwd=tmp_path,
    )
    assert "Loading logs/dsach/multilane-v0_1/multilane-v0.zip" in enjoyed.stdout


def test_zoo_train_refuses_a_cloning_weight_it_has_no_demonstrations_for(tmp_path):
    """rl-zoo3 has no --demonstrations / --driver-labels, so a demonstration_weight > 0 (as in
    dsach_demonstrations.yml) would be off: DSACH.learn's one line naming the value instead."""
    args = _train_args("dsach", 60)
    args[args.index("-params") + 1 : args.index("-params") + 1] = ["demonstration_weight:2.0"]
    result = subprocess.run(
        [sys.executable, "-m", "sb3_dsach.zoo", *args],
        cwd=tmp_path,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode != 0
    last = result.stderr.strip().splitlines()[-1]
    assert "demonstration_weight=2.0 needs demonstrations: call set_demonstrations()" in last
    assert "sb3-dsach train --demonstrations N or --driver-labels K" in last
    assert "Traceback" not in result.stderr
