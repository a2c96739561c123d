"""The shipped DSAC-H agent (``sb3_dsach/pretrained/``): small, intact, loads, drives, records."""

from __future__ import annotations

import json
import shutil
import zipfile

import numpy as np
import pytest
import torch as th

from sb3_dsach import DSACH
from sb3_dsach.pretrained import (
    CARD_FILE,
    MODEL_FILE,
    PRETRAINED_DIR,
    load_pretrained,
    pretrained_card,
    pretrained_path,
    sha256_of,
)
from sb3_dsach.pretrained.export import export_model
from sb3_dsach.workflow.cli import main
from sb3_dsach.workflow.models import load_model


@pytest.fixture(scope="module")
def pretrained() -> DSACH:
    return load_pretrained(device="cpu")


def test_shipped_files_are_small_and_the_card_describes_them():
    path = pretrained_path()
    assert path.stat().st_size < 5_000_000  # a few MB: no replay buffer, optimizer moments or targets
    card = pretrained_card()
    assert card["sha256"] == sha256_of(path) and card["bytes"] == path.stat().st_size
    assert card["algo"] == "dsach" and card["env"] == "multilane-v0"
    for key in ("seed", "timesteps", "hyperparams", "command", "evaluation"):
        assert key in card, key
    assert isinstance(card["seed"], int) and card["timesteps"] >= 100_000
    assert 0.0 <= card["evaluation"]["arrival_rate"] <= 1.0
    names = zipfile.ZipFile(path).namelist()
    assert "policy.pth" in names and not any("replay_buffer" in n for n in names)


def test_pretrained_loads_as_dsach_with_targets_rebuilt(pretrained):
    assert isinstance(pretrained, DSACH)
    policy = pretrained.policy
    for online, target in ((policy.critic, policy.critic_target), (policy.actor, policy.actor_target)):
        for p, q in zip(online.parameters(), target.parameters()):
            assert th.equal(p, q)
    assert pretrained.replay_buffer is None or pretrained.replay_buffer.buffer_size == 1


def test_the_env_the_card_names_is_the_one_the_agent_reads(pretrained, tmp_path, monkeypatch):
    import gymnasium as gym

    import sb3_dsach.pretrained as pre
    from sb3_dsach.pretrained import pretrained_env_config

    env = gym.make("multilane-v0", config=pretrained_env_config())
    obs, _ = env.reset(seed=10_000_000)
    assert env.observation_space.shape == pretrained.observation_space.shape == obs.shape
    pretrained.predict(obs, deterministic=True)
    card = tmp_path / CARD_FILE
    monkeypatch.setattr(pre, "PRETRAINED_DIR", tmp_path)
    card.write_text(json.dumps({"env": "multilane-v0"}))
    assert pretrained_env_config() == {}  # an older card: the default env
    card.write_text(json.dumps({"env_kwargs": {"config": [1]}}))
    with pytest.raises(ValueError, match=r"env_kwargs\['config'\] must be a dict, got \[1\]"):
        pretrained_env_config()


def test_pretrained_drives_a_held_out_scenario(pretrained):
    from sb3_dsach.workflow.evaluation import evaluate_policy_scenarios

    result = evaluate_policy_scenarios(pretrained, n_episodes=2, progress=False)
    # a trained driver moves along its route (the untrained policy creeps or leaves the road)
    assert result.metrics["km_driven"] > 0.2, result.metrics
    assert result.metrics["mean_speed"] > 3.0, result.metrics


def test_a_corrupt_pretrained_file_is_a_clear_error(tmp_path, monkeypatch):
    import sb3_dsach.pretrained as pre

    shutil.copy(pretrained_path(), tmp_path / MODEL_FILE)
    shutil.copy(PRETRAINED_DIR / CARD_FILE, tmp_path / CARD_FILE)
    with open(tmp_path / MODEL_FILE, "r+b") as fh:
        fh.seek(1000)
        fh.write(b"\x00" * 64)
    monkeypatch.setattr(pre, "PRETRAINED_DIR", tmp_path)
    with pytest.raises(ValueError, match="sha256"):
        pre.load_pretrained(device="cpu")
    monkeypatch.setattr(pre, "PRETRAINED_DIR", tmp_path / "nowhere")
    with pytest.raises(FileNotFoundError, match="pretrained model"):
        pre.load_pretrained(device="cpu")


def test_export_is_small_and_acts_identically(tmp_path):
    model = DSACH("MlpPolicy", "multilane-v0", buffer_size=500, learning_starts=40, batch_size=16, seed=1,
                  policy_kwargs={"net_arch": [64, 64]}, device="cpu")  # fmt: skip
    model.learn(80)  # optimizers get their moments
    model.save(tmp_path / "model.zip")
    paths = export_model(tmp_path / "model.zip", tmp_path / "out", {"seed": 1})
    assert paths["model"].stat().st_size < 0.5 * (tmp_path / "model.zip").stat().st_size
    card = json.loads(paths["card"].read_text())
    assert card["seed"] == 1 and card["algo"] == "dsach" and card["sha256"] == sha256_of(paths["model"])
    loaded = load_model(paths["model"], "dsach", "cpu")  # DSAC.load rebuilds the dropped targets
    with zipfile.ZipFile(paths["model"]) as archive:
        exported = th.load(archive.open("policy.pth"), map_location="cpu", weights_only=True)
    assert exported and not any(k.startswith(("actor_target.", "critic_target.")) for k in exported)
    obs = np.random.default_rng(0).standard_normal((6, 93)).astype(np.float32)
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
    obs_t, act_t = th.as_tensor(obs), th.zeros(6, 2)
    th.testing.assert_close(loaded.policy.cost_value(obs_t, act_t), model.policy.cost_value(obs_t, act_t))
    th.testing.assert_close(loaded.critic.std_bar, model.critic.std_bar, rtol=0, atol=0)


def test_evaluate_and_record_pretrained_from_the_command_line(tmp_path):
    out = tmp_path / "eval"
    assert main(["evaluate", "--pretrained", "--episodes", "1", "--out", str(out), "--no-progress"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["algo"] == "dsach" and metrics["model"].endswith(MODEL_FILE) and metrics["episodes"] == 1
    video = tmp_path / "video"
    assert main(["record", "--pretrained", "--episodes", "1", "--out", str(video), "--max-steps", "30"]) == 0
    assert (video / "multilane-episode-0.mp4").stat().st_size > 1000


def test_pretrained_and_a_model_file_are_exclusive(tmp_path, capsys):
    for argv in (["evaluate", "--out", str(tmp_path)], ["evaluate", "m.zip", "--pretrained", "--out", str(tmp_path)],
                 ["record", "--out", str(tmp_path)]):  # fmt: skip
        with pytest.raises(SystemExit):
            main(argv)
        assert "--pretrained" in capsys.readouterr().err


def test_the_wheel_ships_the_pretrained_files(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    assert f"sb3_dsach/pretrained/{MODEL_FILE}" in names and f"sb3_dsach/pretrained/{CARD_FILE}" in names
    assert "sb3_dsach/pretrained/export.py" in names
