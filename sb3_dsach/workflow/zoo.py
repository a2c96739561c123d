"""rl-zoo3 bridge: ``sb3-dsach zoo train|enjoy|record_video [rl-zoo3 flags]``.

rl-zoo3 checks ``--algo`` against ``rl_zoo3.ALGOS`` when it parses its arguments, before any
``--gym-packages`` module is imported, so a plugin algorithm has to be in that table first.
This module puts ``dsac``, ``dsach`` (and the Lagrangian baseline ``dsaclag``) into rl-zoo3's tables (the algorithm table, which every
rl-zoo3 module shares as one dict object, and the optuna sampler and converter tables of
``rl_zoo3.hyperparams_opt``) and then runs rl-zoo3's own ``train``/``enjoy``/``record_video``
code, so every rl-zoo3 flag keeps its meaning (``--conf-file``, ``-n``, ``--seed``,
``--eval-freq``, ``--save-freq``, ``-optimize --n-trials --storage --study-name``, ...).
Importing this module imports ``sb3_dsach``, which registers ``multilane-v0``.

Additions, all on ``train`` only:

``--checkpoint-freq N``   atomic checkpoint (model + replay buffer, sha256 manifest) every N env
                          steps into ``<run folder>/checkpoints`` (see :mod:`sb3_dsach.workflow.checkpoint`)
``--keep-checkpoints K``  checkpoints kept (default 2)
``--resume [RUN_DIR]``    continue the latest run of this algo/env in ``-f`` (or RUN_DIR) from its
                          last valid checkpoint: step counter, replay buffer and optimiser states
                          continue, ``-n`` stays the *total* budget
``--multilane-vec-env``   ``auto`` (default): a multilane-v0 training env with ``n_envs > 1`` is one
                          :class:`sb3_dsach.envs.vec_env.MultiLaneVecEnv` (all scenes in one numpy
                          pass) instead of rl-zoo3's ``DummyVecEnv``; ``on`` also for ``n_envs = 1``;
                          ``off``: rl-zoo3's ``--vec-env``

``enjoy`` and ``record_video`` load DSAC/DSACH models with a 1-transition replay buffer
(rl-zoo3 does this only for the algorithms in its own hard-coded list).

Distributed search: start the same ``train -optimize --storage URL --study-name NAME`` command
on several machines/processes (with different ``--seed``); they share one optuna study. For an
RDB storage the bridge creates the study up front with retries, so workers that start at the
same moment do not race on creating the schema.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import random
import runpy
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

try:
    import rl_zoo3.exp_manager
    import rl_zoo3.hyperparams_opt
    import rl_zoo3.utils
except ImportError as error:  # pragma: no cover - rl-zoo3 is the optional "zoo" extra
    raise ImportError(
        f"sb3-dsach zoo needs rl-zoo3 and optuna: pip install 'sb3_dsach[zoo]' ({error})"
    ) from error

import sb3_dsach  # noqa: F401  (registers multilane-v0)
from sb3_dsach.workflow.checkpoint import (
    AtomicCheckpointCallback,
    CheckpointError,
    RunLock,
    find_latest_checkpoint,
    load_checkpoint,
    remove_stale_temporaries,
)
from sb3_dsach.workflow.models import INFERENCE_LOAD_KWARGS
from sb3_dsach.workflow.registry import OWN_ALGORITHMS, algorithm_class
from sb3_dsach.workflow.zoo_hyperparams import HYPERPARAMS_CONVERTER, HYPERPARAMS_SAMPLER
from sb3_dsach.zoo_configs import bundled_by_name, conf_file

COMMANDS = ("train", "enjoy", "record_video")
CHECKPOINT_DIRNAME = "checkpoints"


def _algorithm_classes() -> dict[str, type]:
    return {name: algorithm_class(name) for name in OWN_ALGORITHMS}


def _inference_loader(algo_class: type) -> type:
    """A subclass whose ``load`` defaults to a 1-transition replay buffer; loads return ``algo_class``."""

    def load(
        cls: type, path: Any, env: Any = None, device: Any = "auto", custom_objects: Any = None, **kwargs: Any
    ):
        for key, value in INFERENCE_LOAD_KWARGS.items():
            kwargs.setdefault(key, value)
        return algo_class.load(path, env=env, device=device, custom_objects=custom_objects, **kwargs)

    return type(
        algo_class.__name__, (algo_class,), {"load": classmethod(load), "__module__": algo_class.__module__}
    )


def register_algorithms(inference: bool = False) -> dict[str, type]:
    """Put DSAC and DSACH into rl-zoo3's algorithm, sampler and converter tables (idempotent).

    :param inference: register loaders that skip the full-size replay buffer (for enjoy and
        record_video); training registers the plain classes
    :return: the algorithm table as registered
    """
    classes = _algorithm_classes()
    entries = {name: (_inference_loader(cls) if inference else cls) for name, cls in classes.items()}
    tables = [rl_zoo3.utils.ALGOS]
    # Any rl_zoo3 module holding its own copy of the table (not the shared dict) is patched too.
    for module_name, module in list(sys.modules.items()):
        table = getattr(module, "ALGOS", None) if module_name.startswith("rl_zoo3") else None
        if isinstance(table, dict) and all(table is not known for known in tables):
            tables.append(table)
    for table in tables:
        table.update(entries)
    rl_zoo3.hyperparams_opt.HYPERPARAMS_SAMPLER.update(HYPERPARAMS_SAMPLER)
    rl_zoo3.hyperparams_opt.HYPERPARAMS_CONVERTER.update(HYPERPARAMS_CONVERTER)
    # rl-zoo3 eval()s YAML strings (policy_kwargs, replay_buffer_class, ...) in its exp_manager
    # module: make ``sb3_dsach.<module>.<name>`` resolvable there, e.g.
    # replay_buffer_class: sb3_dsach.replay.prioritized.HierarchicalPrioritizedReplayBuffer
    # (on the command line quote it as a string: -params "replay_buffer_class:'sb3_dsach....'",
    # so that the saved config.yml keeps a string, which rl-zoo3's enjoy expects).
    import sb3_dsach.replay.prioritized  # noqa: F401

    rl_zoo3.exp_manager.sb3_dsach = sb3_dsach  # type: ignore[attr-defined]
    return dict(rl_zoo3.utils.ALGOS)


@contextlib.contextmanager
def _argv(prog: str, args: list[str]) -> Iterator[None]:
    saved = sys.argv
    sys.argv = [prog, *args]
    try:
        yield
    finally:
        sys.argv = saved


def _extra_train_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="sb3-dsach zoo train", add_help=False, allow_abbrev=False)
    group = parser.add_argument_group("sb3_dsach additions")
    group.add_argument(
        "--checkpoint-freq",
        type=int,
        default=0,
        help="atomic checkpoint (model + replay buffer) every N env steps into <run>/checkpoints (0: off)",
    )
    group.add_argument("--keep-checkpoints", type=int, default=2, help="checkpoints kept on disk (default 2)")
    group.add_argument(
        "--resume",
        nargs="?",
        const="latest",
        default=None,
        metavar="RUN_DIR",
        help="continue the latest run of --algo/--env in -f (or RUN_DIR) from its last valid checkpoint; "
        "-n is the total budget",
    )
    group.add_argument(
        "--multilane-vec-env",
        dest="vec_env",
        choices=["auto", "on", "off"],
        default="auto",
        help="multilane-v0 training envs as one sb3_dsach MultiLaneVecEnv (all scenes in one numpy pass): "
        "auto = when n_envs > 1 (the bundled configs: 20), off = rl-zoo3's --vec-env (default auto)",
    )
    return parser


def _zoo_options(args: list[str]) -> argparse.Namespace:
    """The rl-zoo3 train options that the bridge itself needs to look at."""
    parser = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    parser.add_argument("-optimize", "--optimize-hyperparameters", action="store_true", default=False)
    parser.add_argument("--storage", default=None)
    parser.add_argument("--study-name", default=None)
    parser.add_argument("--algo", default="ppo")
    parser.add_argument("--env", default="CartPole-v1")
    parser.add_argument("-f", "--log-folder", default="logs")
    parser.add_argument("--seed", type=int, default=-1)
    known, _ = parser.parse_known_args(args)
    return known


def with_bundled_conf_file(args: list[str], algo: str) -> list[str]:
    """``args`` plus ``--conf-file <bundled algo.yml>`` when they name none and the package has one.

    rl-zoo3 would otherwise look for its own ``hyperparams/<algo>.yml``, which has no entry for
    the sb3_dsach algorithms. A ``--conf-file`` value that names a bundled file (``dsach_tuned``)
    and is not a path is replaced by that file's path (rl-zoo3 would import it as a module).
    """
    args = list(args)
    for i, arg in enumerate(args):
        flag, eq, value = arg.partition("=")
        if flag not in ("-conf", "--conf-file"):
            continue
        j = i if eq else i + 1
        value = value if eq else (args[j] if j < len(args) else "")
        bundled = bundled_by_name(value)
        if bundled is not None:
            args[j] = f"{flag}={bundled}" if eq else str(bundled)
            print(f"[zoo] hyper-parameters from the bundled {bundled}")
        return args
    bundled = conf_file(algo)
    if bundled is None:
        return args
    print(f"[zoo] hyper-parameters from the bundled {bundled}")
    return [*args, "--conf-file", str(bundled)]


def ensure_study(storage: str, study_name: str, attempts: int = 20) -> None:
    """Create (or load) the optuna study in an RDB storage, retrying while another worker creates it.

    rl-zoo3 then loads it with ``load_if_exists=True``. Journal-file storages (``*.log``) need no
    help: optuna serialises their writes with a file lock.
    """
    import optuna
    from sqlalchemy.exc import SQLAlchemyError

    last_error: Exception | None = None
    for attempt in range(attempts):
        try:
            optuna.create_study(
                storage=storage, study_name=study_name, direction="maximize", load_if_exists=True
            )
            return
        except (SQLAlchemyError, optuna.exceptions.DuplicatedStudyError) as error:
            last_error = error
            time.sleep(0.1 + random.random() * 0.2 * (attempt + 1))
    raise RuntimeError(f"could not create or load study {study_name!r} in storage {storage!r}: {last_error}")


def _resume_dir(log_folder: str, algo: str, env_id: str, resume: str) -> Path:
    from huggingface_sb3 import EnvironmentName

    if resume != "latest":
        run_dir = Path(resume)
    else:
        env_name = EnvironmentName(env_id)
        log_path = os.path.join(log_folder, algo)
        run_id = rl_zoo3.utils.get_latest_run_id(log_path, env_name)
        if run_id == 0:
            raise CheckpointError(f"--resume: no previous run of {algo} on {env_id} in {log_path}")
        run_dir = Path(log_path) / f"{env_name}_{run_id}"
    if not (run_dir / CHECKPOINT_DIRNAME).is_dir():
        raise CheckpointError(
            f"--resume: {run_dir} has no {CHECKPOINT_DIRNAME}/ folder (was it trained with --checkpoint-freq?)"
        )
    return run_dir


def _use_batched(manager: Any, n_envs: int, eval_env: bool, vec_env: str) -> bool:
    """``--multilane-vec-env``: auto = the batched scenes for multilane-v0 training envs with n_envs > 1."""
    from sb3_dsach.envs.vec_env import MULTILANE_IDS

    if vec_env == "off" or eval_env or manager.env_name.gym_id not in MULTILANE_IDS:
        return False
    if manager.env_wrapper is not None:
        if vec_env == "on":
            raise ValueError("--multilane-vec-env on cannot apply an env_wrapper (gym wrappers wrap single envs)")
        return False
    return n_envs > 1 or vec_env == "on"


@contextlib.contextmanager
def _batched_make_vec_env(env_kwargs: dict[str, Any] | None, monitor_kwargs: dict[str, Any]) -> Iterator[None]:
    """rl-zoo3's ``make_vec_env`` call replaced by :func:`sb3_dsach.envs.vec_env.make_multilane_vec_env`."""
    from sb3_dsach.envs.vec_env import config_from_env_kwargs, make_multilane_vec_env

    config = config_from_env_kwargs(env_kwargs)

    def make(env_id: Any, n_envs: int = 1, seed: int | None = None, monitor_dir: str | None = None, **_: Any):
        return make_multilane_vec_env(
            n_envs,
            seed=seed,
            config=config,
            monitor_dir=monitor_dir,
            monitor_override_existing=monitor_kwargs.get("override_existing", True),
        )

    original = rl_zoo3.exp_manager.make_vec_env
    rl_zoo3.exp_manager.make_vec_env = make
    try:
        yield
    finally:
        rl_zoo3.exp_manager.make_vec_env = original


def _make_experiment_manager(base: type, extra: argparse.Namespace) -> type:
    """rl-zoo3's ExperimentManager plus atomic checkpoints and resume."""

    class ExperimentManager(base):  # type: ignore[misc, valid-type]
        def __init__(
            self, args: argparse.Namespace, algo: str, env_id: str, log_folder: str, *a: Any, **kw: Any
        ):
            super().__init__(args, algo, env_id, log_folder, *a, **kw)
            self.checkpoint_freq = extra.checkpoint_freq
            self.keep_checkpoints = extra.keep_checkpoints
            self.resume_info = None
            if extra.resume is not None:
                if self.optimize_hyperparameters:
                    raise ValueError("--resume cannot be combined with -optimize")
                run_dir = _resume_dir(log_folder, algo, env_id, extra.resume)
                self.run_lock = RunLock(run_dir)  # refuses a run another process is still training
                self.save_path = str(run_dir)
                self.params_path = os.path.join(self.save_path, self.env_name)
                remove_stale_temporaries(run_dir / CHECKPOINT_DIRNAME)
                self.resume_info = find_latest_checkpoint(run_dir / CHECKPOINT_DIRNAME, verbose=self.verbose)
                if self.resume_info is None:
                    raise CheckpointError(f"--resume: no checkpoint in {run_dir / CHECKPOINT_DIRNAME}")
                # rl-zoo3 takes the "continue training" branch, which we route to the checkpoint.
                self.continue_training = True
                print(
                    f"Resuming {run_dir} from {self.resume_info.manifest_path} ({self.resume_info.timesteps} steps)"
                )

        def create_envs(self, n_envs: int, eval_env: bool = False, no_log: bool = False):
            if self.resume_info is not None:
                # Append to the run's monitor files instead of overwriting them.
                self.monitor_kwargs = {**self.monitor_kwargs, "override_existing": False}
            if not _use_batched(self, n_envs, eval_env, extra.vec_env):
                return super().create_envs(n_envs, eval_env=eval_env, no_log=no_log)
            # multilane-v0 with several scenes: all of them in one MultiLaneVecEnv (one numpy pass);
            # rl-zoo3's own wrapping (VecNormalize, frame stacks) still applies
            with _batched_make_vec_env(self.env_kwargs, self.monitor_kwargs):
                return super().create_envs(n_envs, eval_env=eval_env, no_log=no_log)

        def create_callbacks(self) -> None:
            super().create_callbacks()
            if self.checkpoint_freq > 0 and not self.optimize_hyperparameters:
                if self.resume_info is None:
                    self.run_lock = RunLock(self.save_path)
                self.callbacks.append(
                    AtomicCheckpointCallback(
                        save_freq=self.checkpoint_freq,
                        save_path=os.path.join(self.save_path, CHECKPOINT_DIRNAME),
                        keep_last=self.keep_checkpoints,
                        extra={"env": self.env_name.gym_id, "algo": self.algo, "seed": self.seed},
                        verbose=self.verbose,
                    )
                )

        def _load_pretrained_agent(self, hyperparams: dict[str, Any], env: Any):
            if self.resume_info is None:
                return super()._load_pretrained_agent(hyperparams, env)
            model = load_checkpoint(
                self.resume_info,
                rl_zoo3.utils.ALGOS[self.algo],
                env=env,
                device=self.device,
                tensorboard_log=self.tensorboard_log,
                verbose=self.verbose,
            )
            # A fresh but reproducible random stream for the rest of the run.
            model.set_random_seed(self.seed + model.num_timesteps)
            return model

        def learn(self, model: Any) -> None:
            if self.resume_info is None:
                return super().learn(model)
            # rl-zoo3's learn() with the budget counted from the checkpoint's step count and
            # reset_num_timesteps=False (same callbacks, logging and clean-up as rl-zoo3 2.9.2).
            remaining = self.n_timesteps - model.num_timesteps
            if remaining <= 0:
                print(f"Already trained {model.num_timesteps} >= {self.n_timesteps} steps: nothing to resume")
                return None
            kwargs: dict[str, Any] = {"reset_num_timesteps": False}
            if self.log_interval > -1:
                kwargs["log_interval"] = self.log_interval
            elif self.log_interval < -1:
                kwargs["log_interval"] = None
            if len(self.callbacks) > 0:
                kwargs["callback"] = self.callbacks
            try:
                model.learn(remaining, **kwargs)
            except KeyboardInterrupt:
                pass
            finally:
                if len(self.callbacks) > 0:
                    self.callbacks[0].on_training_end()
                with contextlib.suppress(EOFError):
                    model.env.close()
            return None

    return ExperimentManager


def train(args: list[str]) -> int:
    """rl-zoo3's ``train`` with DSAC/DSACH registered, plus checkpoint/resume options."""
    import rl_zoo3.train

    if any(flag in args for flag in ("-h", "--help")):
        _extra_train_parser().print_help()
        print()
    extra, zoo_args = _extra_train_parser().parse_known_args(args)
    if extra.keep_checkpoints < 1:
        raise SystemExit(f"--keep-checkpoints must be >= 1, got {extra.keep_checkpoints}")
    if extra.checkpoint_freq < 0:
        raise SystemExit(f"--checkpoint-freq must be >= 0, got {extra.checkpoint_freq}")
    options = _zoo_options(zoo_args)
    if options.optimize_hyperparameters and options.storage and options.study_name:
        if not options.storage.endswith(".log"):
            ensure_study(options.storage, options.study_name)

    zoo_args = with_bundled_conf_file(zoo_args, options.algo)
    register_algorithms(inference=False)
    base = rl_zoo3.train.ExperimentManager
    rl_zoo3.train.ExperimentManager = _make_experiment_manager(base, extra)
    try:
        with _argv("sb3-dsach zoo train", zoo_args):
            rl_zoo3.train.train()
    finally:
        rl_zoo3.train.ExperimentManager = base
    return 0


def enjoy(args: list[str]) -> int:
    """rl-zoo3's ``enjoy`` with DSAC/DSACH registered (loaded without a full replay buffer)."""
    import rl_zoo3.enjoy

    register_algorithms(inference=True)
    with _argv("sb3-dsach zoo enjoy", args):
        rl_zoo3.enjoy.enjoy()
    return 0


def record_video(args: list[str]) -> int:
    """rl-zoo3's ``record_video`` script with DSAC/DSACH registered."""
    register_algorithms(inference=True)
    with _argv("sb3-dsach zoo record_video", args):
        # rl-zoo3 2.9.2 keeps this script under ``if __name__ == "__main__"``.
        runpy.run_module("rl_zoo3.record_video", run_name="__main__")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``sb3-dsach zoo``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        print(f"usage: sb3-dsach zoo {{{','.join(COMMANDS)}}} [rl-zoo3 options]")
        return 0 if argv else 2
    command, rest = argv[0], argv[1:]
    handlers = {"train": train, "enjoy": enjoy, "record_video": record_video}
    if command not in handlers:
        print(f"unknown command {command!r}; expected one of {', '.join(COMMANDS)}", file=sys.stderr)
        return 2
    return handlers[command](rest)


if __name__ == "__main__":  # python -m ...: errors as one line, like the sb3-dsach command
    import sys

    from sb3_dsach.workflow.cli_options import run_command

    sys.exit(run_command("sb3-dsach zoo", main, sys.argv[1:]))
