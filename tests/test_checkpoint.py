"""Atomic checkpoints: manifest, keep-last-K, corruption detection and fallback, exact resume."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
import torch as th
from stable_baselines3 import SAC

from sb3_dsach.workflow.checkpoint import (
    AtomicCheckpointCallback,
    CheckpointError,
    copy_checkpoint,
    find_latest_checkpoint,
    list_checkpoints,
    load_checkpoint,
    remove_stale_temporaries,
    save_checkpoint,
    verify_checkpoint,
)


def _tiny_sac(seed: int = 0) -> SAC:
    return SAC(
        "MlpPolicy",
        "Pendulum-v1",
        learning_starts=20,
        buffer_size=2_000,
        batch_size=16,
        policy_kwargs={"net_arch": [16, 16]},
        seed=seed,
        device="cpu",
    )


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A SAC trained 120 steps with a checkpoint every 40 steps, keeping the last 2."""
    directory = tmp_path_factory.mktemp("ckpt")
    model = _tiny_sac()
    callback = AtomicCheckpointCallback(save_freq=40, save_path=directory, keep_last=2)
    model.learn(120, callback=callback)
    return model, directory


def _copy_run(trained, tmp_path):
    import shutil

    _, directory = trained
    target = tmp_path / "ckpt"
    shutil.copytree(directory, target)
    return target


def test_keeps_last_k_with_manifest(trained):
    model, directory = trained
    steps = [t for t, _ in list_checkpoints(directory)]
    # 40, 80 during training and 120 at the end; only the last two stay.
    assert steps == [80, 120]
    manifest = json.loads((directory / "ckpt_000000000120.json").read_text())
    assert manifest["timesteps"] == 120
    assert manifest["algorithm"] == "SAC"
    assert set(manifest["files"]) == {"model", "replay_buffer"}
    for record in manifest["files"].values():
        path = directory / record["name"]
        assert path.stat().st_size == record["size"]
        assert len(record["sha256"]) == 64
    # Only the two checkpoints' files remain, no temporaries.
    assert sorted(p.name for p in directory.iterdir()) == sorted(
        [f"ckpt_{t:012d}{s}" for t in (80, 120) for s in (".json", ".zip", "_replay_buffer.pkl")]
    )


def test_load_restores_counter_buffer_and_optimisers(trained):
    model, directory = trained
    info = find_latest_checkpoint(directory)
    assert info.timesteps == 120
    loaded = load_checkpoint(info, SAC, env=model.get_env(), device="cpu")
    assert loaded.num_timesteps == 120
    assert loaded.replay_buffer.size() == model.replay_buffer.size() == 120
    np.testing.assert_array_equal(
        loaded.replay_buffer.observations[:120], model.replay_buffer.observations[:120]
    )
    for original, restored in [
        (model.actor.optimizer, loaded.actor.optimizer),
        (model.critic.optimizer, loaded.critic.optimizer),
    ]:
        saved, new = original.state_dict()["state"], restored.state_dict()["state"]
        assert saved.keys() == new.keys() and len(saved) > 0
        for key in saved:
            assert th.equal(saved[key]["exp_avg"], new[key]["exp_avg"])
            assert th.equal(saved[key]["step"], new[key]["step"])
    assert th.equal(model.log_ent_coef.detach(), loaded.log_ent_coef.detach())
    assert loaded._n_updates == model._n_updates


def test_truncated_checkpoint_falls_back_to_previous(trained, tmp_path):
    directory = _copy_run(trained, tmp_path)
    newest = directory / "ckpt_000000000120.zip"
    newest.write_bytes(newest.read_bytes()[: newest.stat().st_size // 2])
    with pytest.raises(CheckpointError, match=r"ckpt_000000000120\.zip \(model\) is truncated or corrupt"):
        verify_checkpoint(directory / "ckpt_000000000120.json")
    with pytest.warns(RuntimeWarning, match="falling back to the previous checkpoint"):
        info = find_latest_checkpoint(directory, verbose=0)
    assert info.timesteps == 80
    model = load_checkpoint(info, SAC, device="cpu")
    assert model.num_timesteps == 80 and model.replay_buffer.size() == 80


def test_same_size_corruption_detected_by_hash(trained, tmp_path):
    directory = _copy_run(trained, tmp_path)
    buffer_file = directory / "ckpt_000000000120_replay_buffer.pkl"
    data = bytearray(buffer_file.read_bytes())
    data[len(data) // 2] ^= 0xFF
    buffer_file.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match="sha256 does not match"):
        verify_checkpoint(directory / "ckpt_000000000120.json")
    with pytest.warns(RuntimeWarning):
        assert find_latest_checkpoint(directory, verbose=0).timesteps == 80


def test_corrupt_manifest_and_all_corrupt(trained, tmp_path):
    directory = _copy_run(trained, tmp_path)
    (directory / "ckpt_000000000120.json").write_text('{"version": 1, "timest')
    with pytest.warns(RuntimeWarning, match="manifest .* unreadable or corrupt"):
        assert find_latest_checkpoint(directory, verbose=0).timesteps == 80
    (directory / "ckpt_000000000080.zip").unlink()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(
            CheckpointError, match=r"no valid checkpoint .*ckpt_000000000080\.zip \(model\).* missing"
        ):
            find_latest_checkpoint(directory, verbose=0)


def test_uncommitted_checkpoint_is_invisible(trained, tmp_path):
    """A process killed before the manifest rename leaves only temporaries and data files."""
    directory = _copy_run(trained, tmp_path)
    (directory / ".ckpt_000000000160.zip.1234.tmp").write_bytes(b"partial")
    (directory / "ckpt_000000000160.zip").write_bytes(b"not listed by any manifest")
    assert find_latest_checkpoint(directory, verbose=0).timesteps == 120
    removed = remove_stale_temporaries(directory)
    assert [p.name for p in removed] == [".ckpt_000000000160.zip.1234.tmp"]


def test_wrong_algorithm_is_refused(trained):
    from stable_baselines3 import TD3

    _, directory = trained
    with pytest.raises(CheckpointError, match="written by SAC, cannot resume it as TD3"):
        load_checkpoint(find_latest_checkpoint(directory), TD3)


def test_empty_directory_and_bad_arguments(tmp_path):
    assert find_latest_checkpoint(tmp_path / "nothing") is None
    with pytest.raises(ValueError, match="save_freq must be > 0"):
        AtomicCheckpointCallback(save_freq=0, save_path=tmp_path)
    with pytest.raises(ValueError, match="keep_last must be >= 1"):
        AtomicCheckpointCallback(save_freq=10, save_path=tmp_path, keep_last=0)
    with pytest.raises(ValueError, match="keep_last must be >= 1"):
        save_checkpoint(_tiny_sac(), tmp_path, keep_last=0)


def _optimizers(obj, prefix="", seen=None):
    """Every torch optimiser reachable through attributes of ``obj`` (model, policy, networks)."""
    seen = set() if seen is None else seen
    found = {}
    for name, value in vars(obj).items():
        if id(value) in seen:
            continue
        seen.add(id(value))
        if isinstance(value, th.optim.Optimizer):
            found[prefix + name] = value
        elif isinstance(value, th.nn.Module) or (
            hasattr(value, "__dict__") and type(value).__module__.startswith("sb3_dsach")
        ):
            found.update(_optimizers(value, f"{prefix}{name}.", seen))
    return found


def test_dsach_checkpoint_restores_every_optimiser_and_costs(tmp_path):
    import gymnasium as gym

    from sb3_dsach import DSACH
    from sb3_dsach.wrappers import PendulumCostWrapper

    env = PendulumCostWrapper(gym.make("Pendulum-v1"))
    model = DSACH(
        "MlpPolicy",
        env,
        learning_starts=20,
        buffer_size=500,
        batch_size=16,
        policy_kwargs={"net_arch": [16]},
        seed=0,
        device="cpu",
    )
    model.learn(80)
    info = save_checkpoint(model, tmp_path)
    loaded = load_checkpoint(find_latest_checkpoint(tmp_path), DSACH, env=model.get_env(), device="cpu")
    assert info.timesteps == loaded.num_timesteps == 80 and loaded._n_updates == model._n_updates
    np.testing.assert_array_equal(loaded.replay_buffer.costs[:80], model.replay_buffer.costs[:80])
    assert model.replay_buffer.costs[:80].max() > 0  # the Pendulum cost fired, so costs were really saved
    before, after = _optimizers(model), _optimizers(loaded)
    assert len(before) >= 3 and before.keys() == after.keys()  # actor, critics, entropy coefficient
    for name in before:
        old, new = before[name].state_dict()["state"], after[name].state_dict()["state"]
        assert old.keys() == new.keys() and len(old) > 0, name
        for key in old:
            assert th.equal(old[key]["exp_avg_sq"], new[key]["exp_avg_sq"]), name
    for (name, tensor), (_, restored) in zip(
        model.policy.state_dict().items(), loaded.policy.state_dict().items()
    ):
        assert th.equal(tensor, restored), name


def _assert_same_buffer(a, b):
    assert type(a) is type(b) and a.pos == b.pos and a.full == b.full and a.buffer_size == b.buffer_size
    for name, value in vars(a).items():
        if isinstance(value, np.ndarray):
            other = getattr(b, name)
            assert other.shape == value.shape and other.dtype == value.dtype, name
            np.testing.assert_array_equal(other, value, err_msg=name)


@pytest.mark.parametrize("buffer_size", [50, 100_000])
def test_replay_buffer_round_trip_is_exact_and_compact(tmp_path, buffer_size):
    import gymnasium as gym

    from sb3_dsach import DSACH
    from sb3_dsach.replay.prioritized import HierarchicalPrioritizedReplayBuffer
    from sb3_dsach.wrappers import PendulumCostWrapper

    env = PendulumCostWrapper(gym.make("Pendulum-v1"))
    model = DSACH(
        "MlpPolicy",
        env,
        learning_starts=20,
        buffer_size=buffer_size,
        batch_size=8,
        seed=1,
        device="cpu",
        policy_kwargs={"net_arch": [8]},
        replay_buffer_class=HierarchicalPrioritizedReplayBuffer,
        replay_buffer_kwargs={"default_event": "normal"},
    )
    model.learn(70)
    info = save_checkpoint(model, tmp_path)
    loaded = load_checkpoint(info, DSACH, device="cpu")
    _assert_same_buffer(model.replay_buffer, loaded.replay_buffer)
    for old, new in zip(model.replay_buffer.trees, loaded.replay_buffer.trees):
        np.testing.assert_array_equal(old.tree, new.tree)
    size = info.files["replay_buffer"].stat().st_size
    if buffer_size == 50:
        assert model.replay_buffer.full
    else:  # 70 of 100k rows used: the file holds those rows (+ the priority trees), not 100k of each
        rows_bytes = sum(v.nbytes for v in vars(model.replay_buffer).values() if isinstance(v, np.ndarray))
        tree_bytes = sum(t.tree.nbytes for t in model.replay_buffer.trees)
        assert size < tree_bytes + rows_bytes / 100


def test_compact_buffer_keeps_arrays_that_only_happen_to_have_buffer_size_entries():
    import pickle

    from gymnasium import spaces

    from sb3_dsach.replay.prioritized import EVENT_TYPES, HierarchicalPrioritizedReplayBuffer
    from sb3_dsach.workflow.checkpoint import _CompactReplayBuffer, _expand_buffer

    # 4 rows: the buffer's type_counts (one per event type) has 4 entries too, but is not per-row
    assert len(EVENT_TYPES) == 4
    box = spaces.Box(-1, 1, (3,), np.float32)
    buf = HierarchicalPrioritizedReplayBuffer(4, box, spaces.Box(-1, 1, (2,), np.float32), device="cpu")
    for event in ("normal", "collision"):
        buf.add(np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 2)), np.zeros(1), np.array([False]), [{"cost": 1.0, "event": event}])
    compact = _CompactReplayBuffer(buf)
    assert "type_counts" not in compact.shapes and {"observations", "event_types", "costs"} <= set(compact.shapes)
    loaded = _expand_buffer(pickle.loads(pickle.dumps(compact)))
    _assert_same_buffer(buf, loaded)
    assert loaded.type_counts.tolist() == buf.type_counts.tolist() == [1, 0, 1, 0]  # normal, collision
    assert loaded.sample(8).rewards.shape == (8, 1)


def test_resume_with_another_number_of_envs_is_refused(trained):
    from stable_baselines3.common.env_util import make_vec_env

    _, directory = trained
    info = find_latest_checkpoint(directory)
    assert info.n_envs == 1
    with pytest.raises(
        CheckpointError, match="written with n_envs=1; resume it with the same number of envs, not 2"
    ):
        load_checkpoint(info, SAC, env=make_vec_env("Pendulum-v1", n_envs=2))


def test_run_lock_is_exclusive_and_dies_with_its_process(tmp_path):
    import subprocess
    import sys

    from sb3_dsach.workflow.checkpoint import RunLock

    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            f"from sb3_dsach.workflow.checkpoint import RunLock; lock = RunLock({str(tmp_path)!r}); print('held', flush=True); input()",
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(CheckpointError, match="another process is training in"):
            RunLock(tmp_path)
    finally:
        holder.kill()
        holder.wait()
    RunLock(tmp_path).release()  # a killed holder leaves no stale lock


def test_copy_checkpoint_branches_a_run_and_can_edit_its_buffer(trained, tmp_path):
    model, directory = trained
    info = find_latest_checkpoint(directory)
    plain = copy_checkpoint(info.manifest_path, tmp_path / "plain", extra={"branch": "a"})
    assert plain.timesteps == 120 and plain.extra == {**info.extra, "branch": "a"}
    original = load_checkpoint(info, SAC, device="cpu")
    _assert_same_buffer(original.replay_buffer, load_checkpoint(plain, SAC, device="cpu").replay_buffer)

    def shift(buffer):
        buffer.rewards[: buffer.pos] += 1.0

    edited = copy_checkpoint(info.manifest_path, tmp_path / "edited", transform_buffer=shift)
    loaded = load_checkpoint(edited, SAC, env=model.get_env(), device="cpu")
    np.testing.assert_array_equal(
        loaded.replay_buffer.rewards[:120], original.replay_buffer.rewards[:120] + 1.0
    )
    assert (loaded.replay_buffer.rewards[120:] == 0).all()  # unused rows stay as allocated
    for (name, tensor), (_, restored) in zip(
        original.policy.state_dict().items(), loaded.policy.state_dict().items()
    ):
        assert th.equal(tensor, restored), name
    # the source is untouched (its hashes still match) and the copy resumes
    verify_checkpoint(info.manifest_path)
    loaded.learn(20, reset_num_timesteps=False)
    assert loaded.num_timesteps == 140
    assert not [p for p in (tmp_path / "edited").iterdir() if p.name.startswith(".")]  # no temporaries


def test_copy_checkpoint_refuses_its_own_folder_a_second_copy_and_a_missing_buffer(trained, tmp_path):
    model, directory = trained
    info = find_latest_checkpoint(directory)
    with pytest.raises(CheckpointError, match="is the checkpoint's own folder"):
        copy_checkpoint(info.manifest_path, directory)
    copy_checkpoint(info.manifest_path, tmp_path / "copy")
    with pytest.raises(CheckpointError, match="already holds ckpt_000000000120.json"):
        copy_checkpoint(info.manifest_path, tmp_path / "copy")
    bare = save_checkpoint(model, tmp_path / "bare", save_replay_buffer=False)
    with pytest.raises(CheckpointError, match="has no replay buffer to transform"):
        copy_checkpoint(bare.manifest_path, tmp_path / "bare_copy", transform_buffer=lambda b: None)
