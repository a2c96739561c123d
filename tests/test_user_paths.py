"""What an SB3 / rl-zoo3 user types first: SB3's load on the shipped file, bad hyper-parameters,
old module paths, and the bundled configs from an installed wheel outside the checkout."""

from __future__ import annotations

import os
import subprocess
import sys
import venv
from pathlib import Path

import numpy as np
import pytest
import torch as th

from sb3_dsach import DSAC, DSACH, DSACLag
from sb3_dsach.pretrained import load_pretrained, pretrained_path

REPO = Path(__file__).resolve().parent.parent
SMALL = {"buffer_size": 200, "learning_starts": 10, "policy_kwargs": {"net_arch": [16]}, "device": "cpu"}


def test_sb3_load_of_the_shipped_file_rebuilds_its_targets_and_acts_like_load_pretrained():
    model = DSACH.load(pretrained_path(), device="cpu", buffer_size=1)
    policy = model.policy
    for online, target in ((policy.critic, policy.critic_target), (policy.actor, policy.actor_target)):
        for p, q in zip(online.parameters(), target.parameters()):
            assert th.equal(p, q)
    reference = load_pretrained(device="cpu")
    obs = np.random.default_rng(3).standard_normal((8, *model.observation_space.shape)).astype(np.float32)
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], reference.predict(obs, deterministic=True)[0])


@pytest.mark.parametrize(
    ("key", "value"),
    [("batch_size", -5), ("batch_size", 0), ("buffer_size", 0), ("learning_starts", -1), ("train_freq", 0),
     ("train_freq", (2, "epoch")), ("learning_rate", -1e-3), ("actor_learning_rate", float("nan")),
     ("alpha_learning_rate", "fast"), ("gradient_steps", -2)],
)  # fmt: skip
@pytest.mark.parametrize("algo", [DSAC, DSACH, DSACLag])
def test_bad_hyperparameters_are_rejected_where_they_enter(algo, key, value):
    with pytest.raises(ValueError, match=key):
        algo("MlpPolicy", "Pendulum-v1", **{**SMALL, key: value})


def test_schedules_and_sb3_train_freq_forms_are_accepted():
    model = DSACH("MlpPolicy", "Pendulum-v1", learning_rate=lambda p: 1e-3 * p, train_freq=(1, "episode"), **SMALL)
    assert model.train_freq.frequency == 1


def test_old_module_paths_are_the_new_modules():
    import sb3_dsach.buffers
    import sb3_dsach.harmonic
    import sb3_dsach.policies

    import sb3_dsach.replay.cost_buffers
    from sb3_dsach.dsac import policies
    from sb3_dsach.dsach import harmonic

    assert sb3_dsach.policies is policies and sb3_dsach.harmonic is harmonic
    assert sb3_dsach.buffers.CostReplayBuffer is sb3_dsach.replay.cost_buffers.CostReplayBuffer
    assert policies.__spec__.name == "sb3_dsach.dsac.policies"
    from sb3_dsach.harmonic import harmonic_gradient  # the documented path

    assert callable(harmonic_gradient)


def _wheel_venv(tmp_path: Path, wheel: Path) -> Path:
    """A fresh venv that sees this environment's dependencies but not the checkout, with the wheel installed."""
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    python = env_dir / "bin" / "python"
    # the dependencies (torch, SB3, rl-zoo3, ...) come from this interpreter's site-packages, offline;
    # a .pth file adds them *after* the venv's own, where the wheel goes
    import sysconfig

    site = Path(subprocess.check_output([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], text=True).strip())
    deps = [p for p in sys.path if p.endswith("site-packages") and Path(p).is_dir()] + [sysconfig.get_paths()["purelib"]]
    (site / "deps.pth").write_text("\n".join(dict.fromkeys(deps)) + "\n")
    install = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "-q", "--target", str(site), str(wheel)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert install.returncode == 0, install.stderr[-2000:]
    return python


def test_bundled_configs_drive_both_trainers_from_an_installed_wheel(tmp_path, wheel):
    python = _wheel_venv(tmp_path, wheel)
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    where = subprocess.run([str(python), "-c", "import sb3_dsach, sb3_dsach.zoo_configs as c; print(sb3_dsach.__file__); print(c.conf_file('dsach'))"],
                           cwd=work, capture_output=True, text=True, timeout=120, env=env)  # fmt: skip
    assert where.returncode == 0, where.stderr[-2000:]
    package_file, conf = where.stdout.split()
    assert not package_file.startswith(str(REPO)) and Path(conf).is_file(), where.stdout
    common = ["--algo", "dsach", "--env", "multilane-v0", "--seed", "0"]
    runs = {
        "train": [str(python), "-m", "sb3_dsach", "train", *common, "--timesteps", "30", "--out", "run", "--verbose", "0",
                  "--hyperparams", "learning_starts:10", "batch_size:8", "buffer_size:100", "--checkpoint-freq", "0"],
        "zoo": [str(python), "-m", "sb3_dsach.zoo", "train", *common, "-n", "30", "-f", "logs", "--eval-freq", "-1",
                "-params", "learning_starts:10", "batch_size:8", "buffer_size:100", "--device", "cpu"],
    }  # fmt: skip
    for name, argv in runs.items():
        proc = subprocess.run(argv, cwd=work, capture_output=True, text=True, timeout=300, env=env)
        assert proc.returncode == 0, f"{name}: {proc.stdout[-2000:]}{proc.stderr[-2000:]}"
        assert "zoo_configs" in proc.stdout and str(REPO) not in proc.stdout, proc.stdout[-2000:]
    assert (work / "run" / "model.zip").is_file()
    assert list((work / "logs" / "dsach").glob("multilane-v0_*/multilane-v0.zip"))
