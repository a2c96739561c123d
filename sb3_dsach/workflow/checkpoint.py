"""Fault-tolerant checkpoints: model + replay buffer, written atomically, resumable.

A checkpoint taken at ``T`` environment steps is a group of files in one folder::

    ckpt_000000001000.zip                  the model (SB3 ``model.save``: weights, optimiser states,
                                           num_timesteps, entropy coefficient, ...)
    ckpt_000000001000_replay_buffer.pkl    the replay buffer (pickled without its unused rows while
                                           it is not full, see ``_CompactReplayBuffer``)
    ckpt_000000001000_vecnormalize.pkl     VecNormalize statistics, only when the env has them
    ckpt_000000001000_demonstrations.npz   DSACH's behaviour-cloning set (``demonstrations``: the
                                           scripted driver's states and actions, its labels of the
                                           learner's states), only when the model holds one
    ckpt_000000001000.json                 the manifest: timesteps, algorithm, and for every file its
                                           name, size and sha256

Every file is written to a hidden temporary file in the same folder, flushed to disk
(``fsync``) and then renamed over its final name (``os.replace``, atomic on POSIX). The
manifest is written last, so it is the commit record: a checkpoint without a manifest
(the process was killed while writing it) does not exist for :func:`find_latest_checkpoint`.
When loading, every file is checked against the size and sha256 recorded in the manifest;
a truncated or corrupt checkpoint raises :class:`CheckpointError` naming the file, and
:func:`find_latest_checkpoint` then falls back to the previous checkpoint. Only the last
``keep_last`` checkpoints are kept (the older manifests are removed first, then their files).

Resuming (``python -m sb3_dsach train --resume`` or ``sb3-dsach zoo train --resume``)
is :func:`load_checkpoint` followed by ``model.learn(total - model.num_timesteps,
reset_num_timesteps=False)``: the step counter, the replay buffer and the optimiser states
continue, so a run killed with SIGKILL loses at most one checkpoint interval (plus one
rollout, ``train_freq * n_envs - 1`` steps, since checkpoints are taken between rollouts).
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
import pickle
import re
import shutil
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

MANIFEST_VERSION = 1
_PREFIX = "ckpt_"
_MANIFEST_RE = re.compile(r"^ckpt_(\d+)\.json$")
_TMP_SUFFIX = ".tmp"


class CheckpointError(RuntimeError):
    """A checkpoint is missing, truncated, corrupt or does not match the run being resumed."""


@dataclass(frozen=True)
class CheckpointInfo:
    """A verified checkpoint: its step count and the paths of its files.

    ``files`` maps a role (``"model"``, ``"replay_buffer"``, ``"vecnormalize"``,
    ``"demonstrations"``) to the path.
    """

    timesteps: int
    manifest_path: Path
    files: dict[str, Path]
    algorithm: str = ""
    n_envs: int | None = None
    extra: dict[str, Any] = field(default_factory=dict)


def _sha256(path: Path, chunk_size: int = 1 << 20) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for chunk in iter(lambda: handle.read(chunk_size), b""):
            digest.update(chunk)
    return digest.hexdigest()


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(directory: Path) -> None:
    # Makes the renames themselves durable; not every platform allows opening a folder.
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:  # pragma: no cover - e.g. Windows
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


def _tmp_path(final: Path) -> Path:
    # Hidden, same folder (so os.replace stays on one file system), unique per process.
    return final.with_name(f".{final.name}.{os.getpid()}{_TMP_SUFFIX}")


def _commit(tmp: Path, final: Path) -> dict[str, Any]:
    """fsync ``tmp``, record its size and sha256, then rename it onto ``final``."""
    _fsync_file(tmp)
    record = {"name": final.name, "size": tmp.stat().st_size, "sha256": _sha256(tmp)}
    os.replace(tmp, final)
    return record


def _commit_manifest(manifest: dict[str, Any], final: Path) -> None:
    """Write the manifest (the checkpoint's commit record) to a temporary file, fsync, rename onto ``final``."""
    tmp = _tmp_path(final)
    try:
        with open(tmp, "w") as handle:
            json.dump(manifest, handle, indent=2)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, final)
        _fsync_dir(final.parent)
    finally:
        tmp.unlink(missing_ok=True)


def checkpoint_stem(timesteps: int) -> str:
    """File-name stem of the checkpoint taken at ``timesteps`` (zero-padded so names sort)."""
    if timesteps < 0:
        raise ValueError(f"timesteps must be >= 0, got {timesteps}")
    return f"{_PREFIX}{timesteps:012d}"


def list_checkpoints(directory: str | os.PathLike) -> list[tuple[int, Path]]:
    """Manifests found in ``directory``, oldest first, as ``(timesteps, manifest_path)``; not verified."""
    directory = Path(directory)
    if not directory.is_dir():
        return []
    found = []
    for path in directory.iterdir():
        match = _MANIFEST_RE.match(path.name)
        if match:
            found.append((int(match.group(1)), path))
    return sorted(found)


class _CompactReplayBuffer:
    """A replay buffer pickled without its unused rows.

    SB3 preallocates every per-transition array at ``buffer_size`` rows (1e6 x 93 floats, twice,
    for multilane-v0), and pickling the buffer writes all of them even when a few thousand rows
    are filled. Until the buffer is full, this keeps only rows ``[:pos]`` of every per-row array,
    shape ``(buffer_size, n_envs, ...)`` (observations, actions, rewards, costs, event types, ...;
    dicts of such arrays too), and records the full shapes, so that :func:`_expand_buffer`
    rebuilds the buffer exactly (unused rows are zeros, as after allocation). An array that only
    happens to have ``buffer_size`` entries (the prioritized buffer's ``type_counts`` at a buffer
    of 4 rows) is not per-row and is kept whole.
    """

    def __init__(self, buffer: ReplayBuffer):
        self.shapes: dict[str, Any] = {}
        self.buffer = copy.copy(buffer)
        if buffer.full:
            return
        rows, used, n_envs = buffer.buffer_size, buffer.pos, buffer.n_envs

        def per_row(value: Any) -> bool:
            return isinstance(value, np.ndarray) and value.ndim >= 2 and value.shape[:2] == (rows, n_envs)

        for name, value in vars(buffer).items():
            if per_row(value):
                self.shapes[name] = (value.shape, value.dtype)
                setattr(self.buffer, name, value[:used])
            elif isinstance(value, dict) and value and all(per_row(v) for v in value.values()):
                self.shapes[name] = {key: (v.shape, v.dtype) for key, v in value.items()}
                setattr(self.buffer, name, {key: v[:used] for key, v in value.items()})


def _expand(part: np.ndarray, shape: tuple[int, ...], dtype: Any) -> np.ndarray:
    full = np.zeros(shape, dtype=dtype)
    full[: len(part)] = part
    return full


def _expand_buffer(stored: Any) -> ReplayBuffer:
    if not isinstance(stored, _CompactReplayBuffer):
        return stored
    buffer = stored.buffer
    for name, spec in stored.shapes.items():
        part = getattr(buffer, name)
        if isinstance(spec, dict):
            setattr(buffer, name, {key: _expand(part[key], *spec[key]) for key in spec})
        else:
            setattr(buffer, name, _expand(part, *spec))
    return buffer


def _save_replay_buffer(model: OffPolicyAlgorithm, path: Path) -> None:
    from stable_baselines3.her.her_replay_buffer import HerReplayBuffer

    if isinstance(model.replay_buffer, HerReplayBuffer):  # keeps its env out of the pickle its own way
        model.save_replay_buffer(path)
        return
    with open(path, "wb") as handle:
        pickle.dump(_CompactReplayBuffer(model.replay_buffer), handle, protocol=pickle.HIGHEST_PROTOCOL)


def _load_replay_buffer(model: OffPolicyAlgorithm, path: Path) -> None:
    from stable_baselines3.her.her_replay_buffer import HerReplayBuffer

    with open(path, "rb") as handle:
        stored = pickle.load(handle)
    buffer = _expand_buffer(stored)
    if isinstance(buffer, HerReplayBuffer):
        model.load_replay_buffer(path, truncate_last_traj=True)
        return
    if not isinstance(buffer, ReplayBuffer):
        raise CheckpointError(f"{path} does not hold a replay buffer but a {type(buffer).__name__}")
    buffer.device = model.device
    model.replay_buffer = buffer


def _save_demonstrations(model: BaseAlgorithm, path: Path) -> bool:
    """Write the model's behaviour-cloning set (DSACH's ``demonstrations``) to ``path`` as ``.npz``;
    ``False`` (nothing written) when the model has none. The model file leaves it out."""
    pairs = getattr(model, "demonstrations", None)
    if pairs is None:
        return False
    observations, actions = (np.asarray(t.detach().cpu().numpy(), dtype=np.float32) for t in pairs)
    with open(path, "wb") as handle:
        np.savez(handle, observations=observations, actions=actions)
    return True


def _load_demonstrations(model: BaseAlgorithm, path: Path) -> None:
    if not hasattr(model, "set_demonstrations"):
        raise CheckpointError(f"{path} holds demonstrations, but a {type(model).__name__} has no behaviour-cloning set")
    with np.load(path) as stored:
        model.set_demonstrations(stored["observations"], stored["actions"])


def save_checkpoint(
    model: BaseAlgorithm,
    directory: str | os.PathLike,
    keep_last: int = 2,
    save_replay_buffer: bool = True,
    extra: dict[str, Any] | None = None,
) -> CheckpointInfo:
    """Atomically save ``model`` (and its replay buffer) as a checkpoint at ``model.num_timesteps``.

    :param model: the algorithm being trained
    :param directory: checkpoint folder (created if needed)
    :param keep_last: how many checkpoints to keep (>= 1); older ones are deleted after the new
        one is committed
    :param save_replay_buffer: also save the replay buffer (off-policy algorithms); needed for an
        exact resume
    :param extra: JSON-serialisable data stored in the manifest (e.g. env id, seed)
    :return: the committed checkpoint
    """
    if keep_last < 1:
        raise ValueError(f"keep_last must be >= 1, got {keep_last}")
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    timesteps = int(model.num_timesteps)
    stem = checkpoint_stem(timesteps)

    # A manifest left at this step count (a run resumed from an older checkpoint reaches it
    # again) describes files about to be replaced: withdraw it first.
    (directory / f"{stem}.json").unlink(missing_ok=True)
    records: dict[str, dict[str, Any]] = {}
    final = directory / f"{stem}.zip"
    tmp = _tmp_path(final)
    try:
        model.save(tmp)
        records["model"] = _commit(tmp, final)

        if save_replay_buffer and isinstance(model, OffPolicyAlgorithm) and model.replay_buffer is not None:
            final = directory / f"{stem}_replay_buffer.pkl"
            tmp = _tmp_path(final)
            _save_replay_buffer(model, tmp)
            records["replay_buffer"] = _commit(tmp, final)

        vec_normalize = model.get_vec_normalize_env()
        if vec_normalize is not None:
            final = directory / f"{stem}_vecnormalize.pkl"
            tmp = _tmp_path(final)
            vec_normalize.save(tmp)
            records["vecnormalize"] = _commit(tmp, final)

        final = directory / f"{stem}_demonstrations.npz"
        tmp = _tmp_path(final)
        if _save_demonstrations(model, tmp):
            records["demonstrations"] = _commit(tmp, final)

        manifest = {
            "version": MANIFEST_VERSION,
            "timesteps": timesteps,
            "algorithm": type(model).__name__,
            "n_envs": int(model.n_envs),
            "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "files": records,
            "extra": extra or {},
        }
        final = directory / f"{stem}.json"
        _commit_manifest(manifest, final)
    finally:
        if tmp.exists():
            tmp.unlink()

    _prune(directory, keep_last)
    return CheckpointInfo(
        timesteps=timesteps,
        manifest_path=final,
        files={role: directory / rec["name"] for role, rec in records.items()},
        algorithm=type(model).__name__,
        n_envs=int(model.n_envs),
        extra=extra or {},
    )


def _prune(directory: Path, keep_last: int) -> None:
    manifests = list_checkpoints(directory)
    for _, manifest_path in manifests[: max(len(manifests) - keep_last, 0)]:
        stem = manifest_path.stem
        manifest_path.unlink(missing_ok=True)  # first: the checkpoint stops existing as a whole
        for path in directory.glob(f"{stem}*"):
            path.unlink(missing_ok=True)
    _fsync_dir(directory)


def remove_stale_temporaries(directory: str | os.PathLike) -> list[Path]:
    """Delete temporary files left by a process killed while writing a checkpoint."""
    directory = Path(directory)
    removed = []
    if directory.is_dir():
        for path in directory.glob(f".{_PREFIX}*{_TMP_SUFFIX}"):
            path.unlink(missing_ok=True)
            removed.append(path)
    return removed


def verify_checkpoint(manifest_path: str | os.PathLike, check_hash: bool = True) -> CheckpointInfo:
    """Read a manifest and check that every file it lists exists with the recorded size and sha256.

    :raises CheckpointError: naming the manifest or the file that does not match
    """
    manifest_path = Path(manifest_path)
    try:
        manifest = json.loads(manifest_path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise CheckpointError(
            f"checkpoint manifest {manifest_path} is unreadable or corrupt: {error}"
        ) from error
    if not isinstance(manifest, dict) or manifest.get("version") != MANIFEST_VERSION:
        raise CheckpointError(
            f"checkpoint manifest {manifest_path} has an unknown format "
            f"(version {manifest.get('version') if isinstance(manifest, dict) else None!r}, "
            f"expected {MANIFEST_VERSION})"
        )
    records = manifest.get("files", {})
    if "model" not in records:
        raise CheckpointError(f"checkpoint manifest {manifest_path} lists no model file")
    files: dict[str, Path] = {}
    for role, record in records.items():
        path = manifest_path.parent / record["name"]
        if not path.is_file():
            raise CheckpointError(
                f"checkpoint file {path} ({role}) listed in {manifest_path.name} is missing"
            )
        size = path.stat().st_size
        if size != record["size"]:
            raise CheckpointError(
                f"checkpoint file {path} ({role}) is truncated or corrupt: {size} bytes, "
                f"manifest {manifest_path.name} records {record['size']}"
            )
        if check_hash and _sha256(path) != record["sha256"]:
            raise CheckpointError(
                f"checkpoint file {path} ({role}) is corrupt: its sha256 does not match manifest {manifest_path.name}"
            )
        files[role] = path
    return CheckpointInfo(
        timesteps=int(manifest["timesteps"]),
        manifest_path=manifest_path,
        files=files,
        algorithm=str(manifest.get("algorithm", "")),
        n_envs=manifest.get("n_envs"),
        extra=dict(manifest.get("extra", {})),
    )


def copy_checkpoint(
    manifest_path: str | os.PathLike,
    out_dir: str | os.PathLike,
    transform_buffer: Callable[[ReplayBuffer], Any] | None = None,
    extra: dict[str, Any] | None = None,
) -> CheckpointInfo:
    """Copy a verified checkpoint into ``out_dir`` (a new run's checkpoint folder), optionally editing its buffer.

    This is how a run branches: ``train --resume --out RUN`` then continues the copy in ``RUN``
    (e.g. with another seed, or with a cost term switched on after ``transform_buffer`` relabelled
    the stored costs, see ``docs/results/scripts/relabel_safe_gap.py``). Every file is written
    atomically and the new manifest, with fresh sizes and sha256, last; ``extra`` is merged into
    the manifest's ``extra``.

    :param manifest_path: the checkpoint's ``ckpt_N.json``
    :param out_dir: target folder; must not be the checkpoint's own folder nor hold a checkpoint
        at the same step count
    :param transform_buffer: called with the expanded replay buffer, edits it in place (its
        return value is ignored); needs a checkpoint with a (non-HER) replay buffer
    :return: the copy, verified
    """
    from stable_baselines3.her.her_replay_buffer import HerReplayBuffer

    info = verify_checkpoint(manifest_path)
    out_dir = Path(out_dir)
    source = info.manifest_path.parent
    if out_dir.resolve() == source.resolve():
        raise CheckpointError(f"copy_checkpoint: {out_dir} is the checkpoint's own folder; choose another one")
    if (out_dir / info.manifest_path.name).exists():
        raise CheckpointError(f"copy_checkpoint: {out_dir} already holds {info.manifest_path.name}")
    if transform_buffer is not None and "replay_buffer" not in info.files:
        raise CheckpointError(f"copy_checkpoint: {info.manifest_path} has no replay buffer to transform")
    out_dir.mkdir(parents=True, exist_ok=True)
    manifest = json.loads(info.manifest_path.read_text())
    records: dict[str, dict[str, Any]] = {}
    for role, path in info.files.items():
        final = out_dir / path.name
        tmp = _tmp_path(final)
        try:
            if role == "replay_buffer" and transform_buffer is not None:
                with open(path, "rb") as handle:
                    buffer = _expand_buffer(pickle.load(handle))
                if not isinstance(buffer, ReplayBuffer) or isinstance(buffer, HerReplayBuffer):
                    raise CheckpointError(
                        f"copy_checkpoint: {path} holds a {type(buffer).__name__}, which cannot be transformed"
                    )
                transform_buffer(buffer)
                with open(tmp, "wb") as handle:
                    pickle.dump(_CompactReplayBuffer(buffer), handle, protocol=pickle.HIGHEST_PROTOCOL)
            else:
                shutil.copyfile(path, tmp)
            records[role] = _commit(tmp, final)
        finally:
            tmp.unlink(missing_ok=True)
    manifest["files"] = records
    manifest["extra"] = {**manifest.get("extra", {}), **(extra or {})}
    final = out_dir / info.manifest_path.name
    _commit_manifest(manifest, final)
    return verify_checkpoint(final)


def find_latest_checkpoint(directory: str | os.PathLike, verbose: int = 1) -> CheckpointInfo | None:
    """The newest checkpoint in ``directory`` that passes :func:`verify_checkpoint`, or None if there is none.

    A newer checkpoint that fails verification is reported (warning + message) and skipped.

    :raises CheckpointError: when checkpoints exist but none of them is valid
    """
    manifests = list_checkpoints(directory)
    problems = []
    for _, manifest_path in reversed(manifests):
        try:
            info = verify_checkpoint(manifest_path)
        except CheckpointError as error:
            problems.append(str(error))
            message = f"{error}; falling back to the previous checkpoint"
            warnings.warn(message, RuntimeWarning, stacklevel=2)
            if verbose:
                print(f"[checkpoint] {message}")
            continue
        return info
    if problems:
        raise CheckpointError(f"no valid checkpoint in {directory}: " + "; ".join(problems))
    return None


def load_checkpoint(
    info: CheckpointInfo,
    algo_class: type[BaseAlgorithm],
    env: VecEnv | None = None,
    device: str = "auto",
    load_replay_buffer: bool = True,
    **load_kwargs: Any,
) -> BaseAlgorithm:
    """Load the model of a verified checkpoint (its replay buffer, and DSACH's behaviour-cloning
    set when the checkpoint has one) to continue training.

    :param info: from :func:`find_latest_checkpoint` or :func:`verify_checkpoint`
    :param algo_class: the algorithm class; must be the one that wrote the checkpoint
    :param env: the training env; when it is a ``VecNormalize`` and the checkpoint has
        statistics, they are restored into it
    :param device: torch device
    :param load_replay_buffer: restore the replay buffer (off-policy algorithms)
    :param load_kwargs: passed to ``algo_class.load`` (e.g. ``tensorboard_log``, ``verbose``)
    """
    if info.algorithm and info.algorithm != algo_class.__name__:
        raise CheckpointError(
            f"checkpoint {info.manifest_path} was written by {info.algorithm}, cannot resume it as {algo_class.__name__}"
        )
    if env is not None and info.n_envs is not None and env.num_envs != info.n_envs:
        raise CheckpointError(
            f"checkpoint {info.manifest_path} was written with n_envs={info.n_envs}; "
            f"resume it with the same number of envs, not {env.num_envs}"
        )
    if env is not None and "vecnormalize" in info.files:
        if not isinstance(env, VecNormalize):
            raise CheckpointError(
                f"checkpoint {info.manifest_path} has VecNormalize statistics but the env is not a VecNormalize"
            )
        saved = VecNormalize.load(str(info.files["vecnormalize"]), env.venv)
        env.obs_rms, env.ret_rms = saved.obs_rms, saved.ret_rms
    model = algo_class.load(info.files["model"], env=env, device=device, **load_kwargs)
    if model.num_timesteps != info.timesteps:
        raise CheckpointError(
            f"checkpoint {info.manifest_path} records {info.timesteps} steps but its model has {model.num_timesteps}"
        )
    if load_replay_buffer and isinstance(model, OffPolicyAlgorithm) and "replay_buffer" in info.files:
        _load_replay_buffer(model, info.files["replay_buffer"])
    if "demonstrations" in info.files:
        _load_demonstrations(model, info.files["demonstrations"])
    return model


class RunLock:
    """An exclusive lock on a run folder, so that two processes never train into it at once.

    Uses ``fcntl.flock`` on ``<directory>/.lock``: the lock dies with its process (also on
    SIGKILL), so a killed run never leaves a stale lock behind. On platforms without ``fcntl``
    it does nothing.

    :raises CheckpointError: when another process holds the lock
    """

    def __init__(self, directory: str | os.PathLike):
        self.path = Path(directory) / ".lock"
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._handle = open(self.path, "a+")
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows
            return
        try:
            fcntl.flock(self._handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._handle.close()
            raise CheckpointError(
                f"another process is training in {self.path.parent} (it holds {self.path}); "
                "stop it or use another folder"
            ) from None
        self._handle.seek(0)
        self._handle.truncate()
        self._handle.write(f"{os.getpid()}\n")
        self._handle.flush()

    def release(self) -> None:
        """Release the lock (also happens when the process exits)."""
        if not self._handle.closed:
            self._handle.close()


class AtomicCheckpointCallback(BaseCallback):
    """Save an atomic checkpoint (model + replay buffer) every ``save_freq`` environment steps.

    The schedule is on ``model.num_timesteps`` (all envs together), not on callback calls, so it
    stays aligned after a resume. A checkpoint is written at the start of the first rollout after
    each multiple of ``save_freq`` (i.e. after the gradient steps of the previous rollout), so it
    lands at most ``train_freq * n_envs - 1`` steps after the multiple, and the replay buffer
    holds exactly the transitions counted by ``num_timesteps``.

    :param save_freq: environment steps between checkpoints (> 0)
    :param save_path: checkpoint folder
    :param keep_last: checkpoints kept on disk (>= 1)
    :param save_replay_buffer: include the replay buffer
    :param extra: JSON data stored in every manifest
    :param save_on_end: also checkpoint when training ends (so a finished run can be extended
        with ``--resume`` and a larger budget)
    :param verbose: 1 prints one line per checkpoint
    """

    def __init__(
        self,
        save_freq: int,
        save_path: str | os.PathLike,
        keep_last: int = 2,
        save_replay_buffer: bool = True,
        extra: dict[str, Any] | None = None,
        save_on_end: bool = True,
        verbose: int = 0,
    ):
        super().__init__(verbose)
        if save_freq <= 0:
            raise ValueError(f"save_freq must be > 0 environment steps, got {save_freq}")
        if keep_last < 1:
            raise ValueError(f"keep_last must be >= 1, got {keep_last}")
        self.save_freq = save_freq
        self.save_path = Path(save_path)
        self.keep_last = keep_last
        self.save_replay_buffer = save_replay_buffer
        self.extra = extra or {}
        self.save_on_end = save_on_end
        self._last_slot = 0
        self.last_checkpoint: CheckpointInfo | None = None

    def _on_training_start(self) -> None:
        self.save_path.mkdir(parents=True, exist_ok=True)
        remove_stale_temporaries(self.save_path)
        self._last_slot = self.num_timesteps // self.save_freq

    def _on_rollout_start(self) -> None:
        # Between rollouts the state is consistent: every collected transition is in the replay
        # buffer and the gradient steps for it are done, so resuming repeats and skips nothing.
        slot = self.num_timesteps // self.save_freq
        if slot > self._last_slot:
            self._last_slot = slot
            self.save_now()

    def save_now(self) -> CheckpointInfo:
        """Write a checkpoint at the current step count."""
        start = time.perf_counter()
        self.last_checkpoint = save_checkpoint(
            self.model, self.save_path, self.keep_last, self.save_replay_buffer, self.extra
        )
        if self.verbose >= 1:
            print(
                f"[checkpoint] {self.num_timesteps} steps -> {self.last_checkpoint.manifest_path} "
                f"({time.perf_counter() - start:.2f} s)"
            )
        return self.last_checkpoint

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        done = self.last_checkpoint.timesteps if self.last_checkpoint is not None else -1
        if self.save_on_end and self.num_timesteps > done and self.num_timesteps > 0:
            self.save_now()
