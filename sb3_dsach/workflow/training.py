"""``python -m sb3_dsach train``: train DSACH / DSAC / DSACLag / SAC with checkpoints that survive faults.

One run lives in one folder (``--log-dir``)::

    config.yml          the hyper-parameters and options the run was started with
    0.monitor.csv       episodes (SB3 Monitor; appended to after a resume)
    progress.csv        the logger's train/ and rollout/ records (progress_from_<steps>.csv after a resume)
    tb/                 TensorBoard events
    checkpoints/        atomic checkpoints, see :mod:`sb3_dsach.workflow.checkpoint`
    eval_curve.csv      scenario evaluations during training (multilane-v0, ``--eval-freq``)
    evaluations.npz     SB3 EvalCallback results (other envs, ``--eval-freq``)
    model.zip           the final model

Hyper-parameters come from an rl-zoo3 style YAML file (``--conf-file``, the entry named like the
env, else ``default``), by default the package's bundled ``sb3_dsach/zoo_configs/<algo>.yml``; the
same files drive ``sb3-dsach zoo train``. This command does not need rl-zoo3 installed.

``--init-model MODEL.zip`` starts a new run from a saved model (its networks, optimiser states,
entropy coefficient and DSACH's cost unit, see :func:`sb3_dsach.workflow.models.warm_start`; this
run's hyper-parameters, an empty replay buffer, step 0).

A run killed at any point (even SIGKILL) continues with the same command plus ``--resume``:
it reloads the last valid checkpoint (model, optimiser states, entropy coefficient, replay
buffer, step counter) and trains up to the same total ``--timesteps``.
"""

from __future__ import annotations

import argparse
import ast
import importlib
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from sb3_dsach.workflow.registry import ALGORITHMS, algorithm_class
from sb3_dsach.zoo_configs import bundled_by_name, bundled_names, conf_file

if TYPE_CHECKING:
    from stable_baselines3.common.callbacks import BaseCallback

CHECKPOINT_DIRNAME = "checkpoints"
MODEL_NAME = "model.zip"
#: rl-zoo3 YAML keys that need rl-zoo3's ExperimentManager
ZOO_ONLY_KEYS = ("normalize", "frame_stack", "callback", "vec_env_wrapper", "monitor_kwargs")


def default_conf_file(algo: str) -> Path | None:
    """The package's bundled ``sb3_dsach/zoo_configs/<algo>.yml``, if there is one."""
    return conf_file(algo)


def resolve_conf_file(value: str | os.PathLike) -> Path:
    """A ``--conf-file`` value: a YAML path, or the name of a bundled file (``dsach_tuned``)."""
    path = Path(value)
    if path.is_file():
        return path
    bundled = bundled_by_name(value)
    if bundled is not None:
        return bundled
    raise ValueError(
        f"--conf-file {str(value)!r} is neither a file nor a bundled config (bundled: {bundled_names()})"
    )


def read_hyperparams(conf_file: str | os.PathLike, env_id: str) -> dict[str, Any]:
    """The entry for ``env_id`` (else ``default``) of an rl-zoo3 style YAML file."""
    try:
        import yaml
    except ImportError as error:  # pragma: no cover - pyyaml comes with the zoo/test extras
        raise ImportError("--conf-file needs PyYAML: pip install pyyaml") from error
    with open(conf_file) as handle:
        table = yaml.safe_load(handle)
    if not isinstance(table, dict):
        raise ValueError(f"{conf_file} is not a YAML mapping of env id -> hyper-parameters")
    if env_id in table:
        return dict(table[env_id])
    if "default" in table:
        return dict(table["default"])
    raise ValueError(f"no entry for {env_id!r} (and no 'default') in {conf_file}; entries: {sorted(table)}")


def parse_overrides(items: list[str] | None) -> dict[str, Any]:
    """``["batch_size:64", "train_freq:[1, 'step']"]`` -> dict; values are Python literals or strings."""
    result: dict[str, Any] = {}
    for item in items or []:
        key, sep, text = item.partition(":")
        if not sep or not key:
            raise ValueError(f"hyper-parameter override {item!r} is not of the form key:value")
        try:
            result[key] = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            result[key] = text
    return result


def _import_object(dotted: str) -> Any:
    module, _, name = dotted.rpartition(".")
    if not module:
        raise ValueError(f"{dotted!r} is not a dotted path module.Name")
    return getattr(importlib.import_module(module), name)


def _eval_zoo_expression(text: str, key: str) -> Any:
    # rl-zoo3 writes e.g. policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.GELU)".
    import torch as th
    from torch import nn

    try:
        return eval(
            text, {"__builtins__": {}}, {"dict": dict, "nn": nn, "th": th, "list": list, "tuple": tuple}
        )
    except Exception as error:
        raise ValueError(f"cannot evaluate {key}: {text!r}: {error}") from error


def make_wrapper(spec: Any) -> Callable[[gym.Env], gym.Env] | None:
    """rl-zoo3's ``env_wrapper`` forms: ``"mod.Class"``, ``{"mod.Class": {kwargs}}`` or a list of them."""
    if spec is None:
        return None
    items = spec if isinstance(spec, list) else [spec]
    wrappers = []
    for item in items:
        if isinstance(item, dict):
            if len(item) != 1:
                raise ValueError(f"env_wrapper entry {item!r} must have exactly one class name")
            ((name, kwargs),) = item.items()
        else:
            name, kwargs = item, {}
        wrappers.append((_import_object(name) if isinstance(name, str) else name, kwargs or {}))

    def wrap(env: gym.Env) -> gym.Env:
        for wrapper_class, kwargs in wrappers:
            env = wrapper_class(env, **kwargs)
        return env

    return wrap


@dataclass
class TrainingSetup:
    """Hyper-parameters split into what the env, the loop and the algorithm constructor need."""

    n_timesteps: int
    n_envs: int
    env_wrapper: Callable[[gym.Env], gym.Env] | None
    env_kwargs: dict[str, Any]
    algo_kwargs: dict[str, Any] = field(default_factory=dict)


def prepare_hyperparams(hyperparams: dict[str, Any], n_actions: int | None = None) -> TrainingSetup:
    """Turn an rl-zoo3 style entry into a :class:`TrainingSetup` (schedules, wrappers, noise...).

    :param hyperparams: the YAML entry (with overrides applied)
    :param n_actions: action dimension, needed only for ``noise_type``
    """
    params = dict(hyperparams)
    for key in ZOO_ONLY_KEYS:
        if key in params:
            raise ValueError(
                f"hyper-parameter {key!r} is an rl-zoo3 ExperimentManager feature that "
                "`python -m sb3_dsach train` does not support; use `sb3-dsach zoo train`"
            )
    if "n_timesteps" not in params:
        raise ValueError("hyper-parameters have no n_timesteps; pass --timesteps")
    n_timesteps = int(float(params.pop("n_timesteps")))
    n_envs = int(params.pop("n_envs", 1))
    if n_envs < 1:
        raise ValueError(f"n_envs must be >= 1, got {n_envs}")
    env_wrapper = make_wrapper(params.pop("env_wrapper", None))
    env_kwargs = params.pop("env_kwargs", None) or {}
    if isinstance(env_kwargs, str):  # --hyperparams env_kwargs:"dict(config=dict(...))", as rl-zoo3 takes it
        env_kwargs = _eval_zoo_expression(env_kwargs, "env_kwargs")
    if not isinstance(env_kwargs, dict):
        raise ValueError(f"env_kwargs must be a dict, got {env_kwargs!r}")
    env_kwargs = dict(env_kwargs)
    params.setdefault("policy", "MlpPolicy")

    for key in ("policy_kwargs", "replay_buffer_kwargs"):
        if isinstance(params.get(key), str):
            params[key] = _eval_zoo_expression(params[key], key)
    if isinstance(params.get("replay_buffer_class"), str):
        params["replay_buffer_class"] = _import_object(params["replay_buffer_class"])
    if isinstance(params.get("train_freq"), list):
        params["train_freq"] = tuple(params["train_freq"])
    for key, value in list(params.items()):
        if key.endswith("learning_rate") and isinstance(value, str):
            kind, _, initial = value.partition("_")
            if kind != "lin":
                raise ValueError(f"{key}: {value!r} is not a number or lin_<initial value>")
            start = float(initial)
            params[key] = lambda progress_remaining, start=start: progress_remaining * start
    noise_type = params.pop("noise_type", None)
    noise_std = params.pop("noise_std", None)
    if noise_type is not None:
        from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

        if n_actions is None or noise_std is None:
            raise ValueError("noise_type needs noise_std and a Box action space")
        classes = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}
        if noise_type.strip() not in classes:
            raise ValueError(f"unknown noise_type {noise_type!r}; expected one of {sorted(classes)}")
        params["action_noise"] = classes[noise_type.strip()](
            np.zeros(n_actions), noise_std * np.ones(n_actions)
        )
    return TrainingSetup(n_timesteps, n_envs, env_wrapper, env_kwargs, params)


def build_parser() -> argparse.ArgumentParser:
    """The ``python -m sb3_dsach train`` argument parser."""
    parser = argparse.ArgumentParser(
        prog="sb3-dsach train",
        description="Train DSACH / DSAC / DSACLag / SAC with atomic checkpoints (model + replay buffer) and --resume.",
    )
    parser.add_argument(
        "--algo", default="dsach", choices=sorted(ALGORITHMS), help="algorithm (default: %(default)s)"
    )
    parser.add_argument(
        "--env",
        default="multilane-v0",
        help="gymnasium env id (default: %(default)s, registered by sb3_dsach)",
    )
    parser.add_argument(
        "--conf-file",
        default=None,
        help="rl-zoo3 style YAML hyper-parameters (entry named like --env, else 'default'), a path or "
        "the name of a bundled file (dsach_tuned); default: the bundled sb3_dsach/zoo_configs/<algo>.yml",
    )
    parser.add_argument(
        "--hyperparams",
        "-params",
        nargs="+",
        default=None,
        metavar="KEY:VALUE",
        help="override hyper-parameters, e.g. learning_starts:1000 batch_size:64",
    )
    parser.add_argument(
        "--timesteps", type=int, default=None, help="total env steps (default: n_timesteps of the config)"
    )
    parser.add_argument(
        "--seed", type=int, default=0, help="random seed of env and networks (default: %(default)s)"
    )
    parser.add_argument(
        "--out", "--log-dir", dest="log_dir", default=None, help="run folder (default: runs/<algo>_<env>_seed<seed>)"
    )
    parser.add_argument(
        "--checkpoint-freq",
        type=int,
        default=50_000,
        help="env steps between atomic checkpoints of model + replay buffer, 0: none (default: %(default)s)",
    )
    parser.add_argument(
        "--keep-checkpoints", type=int, default=2, help="checkpoints kept on disk (default: %(default)s)"
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --log-dir from its last valid checkpoint, up to the same total --timesteps "
        "(starts it when it has no checkpoint yet)",
    )
    parser.add_argument(
        "--init-model",
        "--trained-agent",
        "-i",
        dest="init_model",
        default=None,
        metavar="MODEL.zip",
        help="start the run from a saved model's networks, optimiser states, entropy coefficient and "
        "DSACH's cost_scale (same algorithm and networks), with this run's hyper-parameters, an empty replay buffer and "
        "step 0; ignored when --resume finds a checkpoint",
    )
    parser.add_argument(
        "--demonstrations",
        type=int,
        default=0,
        metavar="N",
        help="before learning, store N env steps of a scripted driver in the replay buffer and hand them to "
        "DSACH's demonstration_weight term (multilane-v0; beyond the paper, sb3_dsach.workflow.demonstrations; "
        "0: none; --resume takes them, with the driver labels, from the checkpoint) (default: %(default)s)",
    )
    parser.add_argument(
        "--driver-labels",
        type=int,
        default=0,
        metavar="K",
        help="every K env steps the scripted driver labels the learner's own states with its action, and the "
        "pairs join DSACH's demonstration_weight term (DAgger; multilane-v0 with --vec-env dummy, which auto "
        "picks; checkpoints keep the labels; 0: off) (default: %(default)s)",
    )
    parser.add_argument(
        "--brake-label-repeat",
        type=int,
        default=1,
        metavar="R",
        help="with --driver-labels: a label where the driver brakes (desired deceleration >= 0.5 m/s^2) joins "
        "the cloning set R times (beyond DAgger; 1: every label once) (default: %(default)s)",
    )
    parser.add_argument(
        "--label-lane",
        choices=("held", "ego"),
        default="held",
        help="with --driver-labels: the lane the labelling driver's rules read, the lane it chose itself "
        "(held) or the lane the learner's ego is in at each label (ego; the driver's lane_from_ego) "
        "(default: %(default)s)",
    )
    parser.add_argument(
        "--demonstration-noise",
        type=float,
        nargs="+",
        default=[0.0],
        metavar="SIGMA",
        help="with --demonstrations: drive the scripted driver's action plus Gaussian noise of this standard "
        "deviation (policy scale [-1, 1]; one number, or one per action entry), and clone its noise-free "
        "action in the states reached (DART's noise injection; beyond the paper) (default: 0, no noise)",
    )
    parser.add_argument(
        "--demonstration-driver",
        default="idm",
        help="the scripted driver of --demonstrations (sb3_dsach.envs.scripted) (default: %(default)s)",
    )
    parser.add_argument(
        "--eval-freq",
        type=int,
        default=0,
        help="evaluate every N env steps (0: never): multilane-v0 uses sb3_dsach.workflow.callbacks.ScenarioEvalCallback "
        "(eval_curve.csv), other envs SB3's EvalCallback (evaluations.npz) (default: %(default)s)",
    )
    parser.add_argument(
        "--eval-episodes",
        type=int,
        default=5,
        help="episodes (scenarios) per evaluation (default: %(default)s)",
    )
    parser.add_argument(
        "--vec-env",
        default="auto",
        choices=["auto", "batched", "dummy", "subproc"],
        help="VecEnv type: batched = sb3_dsach.MultiLaneVecEnv (multilane-v0 only, all scenes in one numpy "
        "pass), dummy / subproc = SB3's; auto: batched for multilane-v0 with n_envs > 1 and no env_wrapper, "
        "else dummy (default: %(default)s)",
    )
    parser.add_argument("--device", default="auto", help="torch device (default: %(default)s)")
    parser.add_argument(
        "--threads", "--num-threads", dest="num_threads", type=int, default=-1,
        help="torch CPU threads (-1: torch's default)",
    )  # fmt: skip
    parser.add_argument("--no-tensorboard", action="store_true", help="do not write TensorBoard events")
    parser.add_argument(
        "--progress", "--progress-bar", dest="progress_bar", action=argparse.BooleanOptionalAction, default=False,
        help="show a progress bar (tqdm + rich; default: off, the logger prints)",
    )  # fmt: skip
    parser.add_argument("--verbose", type=int, default=1, help="0: quiet, 1: training logs")
    return parser


def fit_init_observation(setup: TrainingSetup, env_id: str, init_model: str | os.PathLike | None) -> bool:
    """Turn ``conflict_observation`` on for a multilane-v0 run started from a saved model that reads
    it (98 floats) when the run's env config does not say, by the rule ``evaluate`` uses
    (:func:`sb3_dsach.workflow.evaluation.scenarios.observation_config`); True when it was turned on.
    A config that says otherwise is left alone (``warm_start`` then refuses to narrow the model),
    and so is an unreadable file (``warm_start`` names it in its one-line error)."""
    from sb3_dsach.envs.vec_env import MULTILANE_IDS
    from sb3_dsach.workflow.evaluation.scenarios import observation_config
    from sb3_dsach.workflow.models import saved_observation_size

    config = setup.env_kwargs.get("config", {})
    if init_model is None or env_id not in MULTILANE_IDS or not isinstance(config, dict):
        return False
    try:
        fitted = observation_config(config, saved_observation_size(init_model))
    except ValueError:
        return False
    if fitted == config:
        return False
    setup.env_kwargs["config"] = fitted
    return True


def resolve_vec_env(vec_env: str, env_id: str, setup: TrainingSetup) -> str:
    """``--vec-env auto`` -> ``batched`` for multilane-v0 with several scenes, no wrapper, no
    conflict observation, no ``c_yield`` and no ``path_footprint`` (which only the single-scene env
    computes), else ``dummy``."""
    from sb3_dsach.envs.vec_env import MULTILANE_IDS

    is_multilane = env_id in MULTILANE_IDS
    config = (setup.env_kwargs or {}).get("config") or {}
    single_scene_only = False
    if isinstance(config, dict):
        weights = config.get("cost_weights") or {}
        weights = weights if isinstance(weights, dict) else {}
        # c_yield and the footprint test are on for a number > 0 (a bad value: the env's validation names it)
        on = [weights.get(k, 0.0) for k in ("rho_yd", "path_footprint")]
        single_scene_only = bool(config.get("conflict_observation", False)) or any(
            isinstance(v, (int, float)) and v > 0.0 for v in on
        )
    if vec_env == "auto":
        batched = is_multilane and setup.n_envs > 1 and setup.env_wrapper is None and not single_scene_only
        return "batched" if batched else "dummy"
    if vec_env == "batched":
        if not is_multilane:
            raise ValueError(f"--vec-env batched steps multilane-v0 scenes only, got env {env_id!r}")
        if setup.env_wrapper is not None:
            raise ValueError("--vec-env batched cannot apply an env_wrapper (gym wrappers wrap single envs)")
    return vec_env


def _make_vec_env(
    env_id: str, setup: TrainingSetup, seed: int, monitor_dir: str | None, vec_env: str, append: bool
):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    vec_env = resolve_vec_env(vec_env, env_id, setup)
    if vec_env == "batched":
        from sb3_dsach.envs.vec_env import config_from_env_kwargs, make_multilane_vec_env

        return make_multilane_vec_env(
            setup.n_envs,
            seed=seed,
            config=config_from_env_kwargs(setup.env_kwargs),
            monitor_dir=monitor_dir,
            monitor_override_existing=not append,
        )
    spec = gym.spec(env_id)

    def make_env(**kwargs: Any) -> gym.Env:  # the spec travels to subprocesses, the registry need not
        return spec.make(**kwargs)

    return make_vec_env(
        make_env,
        n_envs=setup.n_envs,
        seed=seed,
        env_kwargs=setup.env_kwargs,
        monitor_dir=monitor_dir,
        monitor_kwargs={"override_existing": not append},
        wrapper_class=setup.env_wrapper,
        vec_env_cls=SubprocVecEnv if vec_env == "subproc" else DummyVecEnv,
    )


def _make_logger(log_dir: Path, start_step: int, verbose: int, tensorboard: bool):
    from stable_baselines3.common.logger import (
        CSVOutputFormat,
        HumanOutputFormat,
        Logger,
        TensorBoardOutputFormat,
    )

    name = "progress.csv" if start_step == 0 else f"progress_from_{start_step}.csv"
    formats: list[Any] = [CSVOutputFormat(str(log_dir / name))]
    if verbose >= 1:
        formats.append(HumanOutputFormat(sys.stdout))
    if tensorboard:
        formats.append(TensorBoardOutputFormat(str(log_dir / "tb")))
    return Logger(str(log_dir), formats)


def _eval_callback(args: argparse.Namespace, setup: TrainingSetup, log_dir: Path):
    every = max(args.eval_freq // setup.n_envs, 1)  # callbacks count vec-env steps
    if args.env == "multilane-v0":
        try:
            from sb3_dsach.workflow.callbacks import ScenarioEvalCallback
        except ImportError as error:
            print(
                f"[train] sb3_dsach.workflow.callbacks.ScenarioEvalCallback unavailable ({error}); using SB3's EvalCallback"
            )
        else:
            print(f"[train] scenario evaluation every {args.eval_freq} steps -> {log_dir / 'eval_curve.csv'}")
            return ScenarioEvalCallback(
                eval_freq=every,
                n_episodes=args.eval_episodes,
                log_dir=str(log_dir),
                best_model_save_path=str(log_dir),
                verbose=args.verbose,
            )
    from stable_baselines3.common.callbacks import EvalCallback

    eval_setup = TrainingSetup(1, 1, setup.env_wrapper, setup.env_kwargs)
    eval_env = _make_vec_env(args.env, eval_setup, args.seed + 1_000_003, None, "dummy", append=False)
    print(f"[train] SB3 EvalCallback every {args.eval_freq} steps -> {log_dir / 'evaluations.npz'}")
    return EvalCallback(
        eval_env,
        n_eval_episodes=args.eval_episodes,
        eval_freq=every,
        log_path=str(log_dir),
        best_model_save_path=str(log_dir),
        verbose=args.verbose,
    )


def train(
    args: argparse.Namespace,
    hyperparams: dict[str, Any] | None = None,
    callbacks: Sequence[BaseCallback] = (),
    model_path: str | os.PathLike | None = None,
) -> Any:
    """Run (or resume) one training run as described by parsed command-line ``args``; return the model.

    The package's own training path: ``sb3-dsach train``, the experiment grid (which runs it)
    and ``sb3-dsach demo`` all train here (``sb3-dsach zoo`` is rl-zoo3's loop).

    :param args: the options of :func:`build_parser` (``build_parser().parse_args([...])``)
    :param hyperparams: an rl-zoo3 style entry to train with instead of ``--conf-file``'s
        (``--hyperparams`` and ``--timesteps`` still override it)
    :param callbacks: SB3 callbacks called after the trainer's own (checkpoints, ``--eval-freq``)
    :param model_path: where the final model goes (default ``<run folder>/model.zip``)
    """
    from stable_baselines3.common.callbacks import CallbackList

    import sb3_dsach  # noqa: F401  (registers multilane-v0)
    from sb3_dsach.workflow.checkpoint import (
        AtomicCheckpointCallback,
        CheckpointError,
        RunLock,
        find_latest_checkpoint,
        list_checkpoints,
        load_checkpoint,
        remove_stale_temporaries,
    )

    for name in ("checkpoint_freq", "eval_freq"):
        if getattr(args, name) < 0:
            raise ValueError(f"--{name.replace('_', '-')} must be >= 0, got {getattr(args, name)}")
    if args.keep_checkpoints < 1:
        raise ValueError(f"--keep-checkpoints must be >= 1, got {args.keep_checkpoints}")
    if args.eval_episodes < 1:
        raise ValueError(f"--eval-episodes must be >= 1, got {args.eval_episodes}")
    if args.timesteps is not None and args.timesteps < 1:
        raise ValueError(f"--timesteps must be >= 1, got {args.timesteps}")
    demonstrations = getattr(args, "demonstrations", 0)
    if demonstrations < 0:
        raise ValueError(f"--demonstrations must be >= 0, got {demonstrations}")
    noise = list(getattr(args, "demonstration_noise", [0.0]))
    if not all(0.0 <= v < math.inf for v in noise):
        raise ValueError(f"--demonstration-noise must be finite numbers >= 0, got {noise}")
    if any(noise) and not demonstrations:
        raise ValueError(f"--demonstration-noise {noise} needs --demonstrations N")
    driver_labels = getattr(args, "driver_labels", 0)
    if driver_labels < 0:
        raise ValueError(f"--driver-labels must be >= 0, got {driver_labels}")
    brake_repeat = getattr(args, "brake_label_repeat", 1)
    if brake_repeat < 1:
        raise ValueError(f"--brake-label-repeat must be >= 1, got {brake_repeat}")
    if brake_repeat > 1 and not driver_labels:
        raise ValueError(f"--brake-label-repeat {brake_repeat} repeats driver labels: pass --driver-labels K")
    label_lane = getattr(args, "label_lane", "held")
    if label_lane != "held" and not driver_labels:
        raise ValueError(f"--label-lane {label_lane} sets the labelling driver's lane: pass --driver-labels K")
    init_model = getattr(args, "init_model", None)
    if init_model is not None and not Path(init_model).is_file():
        raise FileNotFoundError(f"--init-model {init_model!r} is not a file")
    algo_class = algorithm_class(args.algo)
    if args.num_threads > 0:
        import torch as th

        th.set_num_threads(args.num_threads)
    if args.env not in gym.envs.registry:
        raise ValueError(f"env {args.env!r} is not registered with gymnasium")

    if hyperparams is not None:
        conf_file = None
        hyperparams = dict(hyperparams)
    else:
        conf_file = resolve_conf_file(args.conf_file) if args.conf_file is not None else default_conf_file(args.algo)
        if conf_file is not None:
            hyperparams = read_hyperparams(conf_file, args.env)
            print(f"[train] hyper-parameters for {args.env} from {conf_file}")
        else:
            hyperparams = {"policy": "MlpPolicy"}
            print(f"[train] no --conf-file and no bundled {args.algo}.yml: {algo_class.__name__} defaults")
    hyperparams.update(parse_overrides(args.hyperparams))
    if args.timesteps is not None:
        hyperparams["n_timesteps"] = args.timesteps
    n_actions = None
    if hyperparams.get("noise_type") is not None:
        probe = gym.make(args.env)
        n_actions = int(np.prod(probe.action_space.shape))
        probe.close()
    setup = prepare_hyperparams(hyperparams, n_actions)
    if fit_init_observation(setup, args.env, init_model):
        print(f"[train] {init_model} reads the conflict observation (98 floats): env config conflict_observation=True")
    if demonstrations:
        _check_demonstrations(args, setup, "--demonstrations")
    weight = setup.algo_kwargs.get("demonstration_weight", 0.0)
    weighted = isinstance(weight, (int, float)) and not isinstance(weight, bool) and weight > 0.0
    if driver_labels:
        _check_demonstrations(args, setup, "--driver-labels")
        if not weighted:
            raise ValueError(f"--driver-labels feeds DSACH's demonstration_weight term: set it > 0, got {weight!r}")
        if args.vec_env == "auto":
            args.vec_env = "dummy"  # the driver reads each scene's gym env
        elif args.vec_env != "dummy":
            raise ValueError(f"--driver-labels reads each scene's state: it needs --vec-env dummy, got {args.vec_env!r}")
    elif weighted and not demonstrations:
        raise ValueError(
            f"demonstration_weight={weight!r} needs demonstrations: pass --demonstrations N or --driver-labels K"
        )

    log_dir = Path(args.log_dir or f"runs/{args.algo}_{args.env}_seed{args.seed}")
    checkpoint_dir = log_dir / CHECKPOINT_DIRNAME
    lock = RunLock(log_dir)  # held until this process ends
    info = None
    if args.resume:
        remove_stale_temporaries(checkpoint_dir)
        info = find_latest_checkpoint(checkpoint_dir, verbose=args.verbose)  # raises if all are corrupt
        if info is None and (log_dir / MODEL_NAME).exists():
            raise CheckpointError(
                f"--resume: {log_dir} holds a finished run ({MODEL_NAME}) without checkpoints to continue from"
            )
        if info is None:
            # Killed before its first checkpoint (or never started): the same command starts it,
            # so a scheduler can always pass --resume.
            print(f"[train] --resume: no checkpoint in {checkpoint_dir} yet; starting the run from step 0")
    elif list_checkpoints(checkpoint_dir) or (log_dir / MODEL_NAME).exists():
        raise CheckpointError(
            f"{log_dir} already holds a run (checkpoints or {MODEL_NAME}): pass --resume to continue it, "
            "or choose another --log-dir"
        )
    log_dir.mkdir(parents=True, exist_ok=True)
    start_step = info.timesteps if info is not None else 0

    if info is None:
        record = {
            "args": vars(args),
            "conf_file": str(conf_file) if conf_file else None,
            "hyperparams": hyperparams,
        }
        (log_dir / "config.yml").write_text(_dump_yaml(record))

    env = _make_vec_env(
        args.env, setup, args.seed + start_step, str(log_dir), args.vec_env, append=info is not None
    )
    tensorboard = not args.no_tensorboard and _has_tensorboard()
    if info is not None:
        model = load_checkpoint(info, algo_class, env=env, device=args.device, verbose=args.verbose)
        model.set_random_seed(args.seed + model.num_timesteps)
        print(
            f"[train] resumed from {info.manifest_path}: {model.num_timesteps} steps, "
            f"replay buffer {_buffer_size(model)} transitions"
        )
        restored = getattr(model, "demonstrations", None)
        if restored is not None:
            # the checkpoint's behaviour-cloning set: demonstrations and driver labels so far
            print(f"[train] behaviour-cloning set of {len(restored[0])} pairs from the checkpoint")
        elif demonstrations and float(getattr(model, "demonstration_weight", 0.0)) > 0.0:
            # a checkpoint without the set (written before checkpoints kept it): the same
            # demonstrations again for the behaviour-cloning term; the replay buffer has them already
            _add_demonstrations(model, args, setup, into_buffer=False)
            print(f"[train] {demonstrations} demonstration steps again for demonstration_weight")
    else:
        model = algo_class(
            env=env, seed=args.seed, verbose=args.verbose, device=args.device, **setup.algo_kwargs
        )
        if init_model is not None:
            from sb3_dsach.workflow.models import warm_start

            added = warm_start(model, init_model)
            print(f"[train] networks, optimiser states and entropy coefficient from {init_model}")
            if added:
                print(f"[train] the observation has {added} entries more than {init_model}'s: zero weights on them")
        if demonstrations:
            demo = _add_demonstrations(model, args, setup, into_buffer=True)
            print(
                f"[train] {demo['steps']} demonstration steps of the scripted {args.demonstration_driver!r} driver "
                f"in the replay buffer ({demo['episodes']} episodes ended, {demo['collisions']} collisions, "
                f"{demo['out_of_area']} out of area; mean reward {demo['mean_reward']:.3f}, cost {demo['mean_cost']:.4f})"
            )
    model.set_logger(_make_logger(log_dir, start_step, args.verbose, tensorboard))

    own_callbacks: list[BaseCallback] = []
    if args.checkpoint_freq > 0:
        own_callbacks.append(
            AtomicCheckpointCallback(
                save_freq=args.checkpoint_freq,
                save_path=checkpoint_dir,
                keep_last=args.keep_checkpoints,
                extra={"env": args.env, "algo": args.algo, "seed": args.seed},
                verbose=args.verbose,
            )
        )
    if args.eval_freq > 0:
        own_callbacks.append(_eval_callback(args, setup, log_dir))
    if driver_labels:
        from sb3_dsach.workflow.demonstrations import DriverLabelCallback

        own_callbacks.append(
            DriverLabelCallback(
                every=driver_labels,
                driver=args.demonstration_driver,
                driver_kwargs={"lane_from_ego": label_lane == "ego"},
                brake_repeat=brake_repeat,
            )
        )
        print(
            f"[train] the scripted {args.demonstration_driver!r} driver labels the learner's states every {driver_labels} env steps"
            + (f" (braking labels {brake_repeat} times)" if brake_repeat > 1 else "")
            + (" in the lane the ego is in" if label_lane == "ego" else "")
        )

    remaining = setup.n_timesteps - model.num_timesteps
    if remaining > 0:
        model.learn(
            remaining,
            callback=CallbackList([*own_callbacks, *callbacks]),
            reset_num_timesteps=info is None,
            progress_bar=args.progress_bar,
        )
    else:
        print(f"[train] already at {model.num_timesteps} >= {setup.n_timesteps} steps: nothing to train")
    model_path = Path(model_path) if model_path is not None else log_dir / MODEL_NAME
    model.save(model_path)
    env.close()
    model.logger.close()  # the run's progress.csv / TensorBoard files (the logger was made here)
    print(f"[train] {model.num_timesteps} steps; model saved to {model_path}")
    lock.release()
    return model


def _add_demonstrations(model: Any, args: argparse.Namespace, setup: TrainingSetup, into_buffer: bool) -> dict:
    """``--demonstrations``: the run's scripted-driver steps (its env config, its demonstration seeds)."""
    from sb3_dsach.workflow.demonstrations import add_demonstrations, demonstration_seed

    return add_demonstrations(
        model,
        args.demonstrations,
        env_id=args.env,
        env_kwargs=setup.env_kwargs,
        seed=demonstration_seed(args.seed),
        driver=args.demonstration_driver,
        into_buffer=into_buffer,
        action_noise=_demonstration_noise(args),
    )


def _demonstration_noise(args: argparse.Namespace) -> float | list[float]:
    """``--demonstration-noise``: one number for every action entry, or one per entry."""
    noise = list(getattr(args, "demonstration_noise", [0.0]))
    return noise[0] if len(noise) == 1 else noise


def _check_demonstrations(args: argparse.Namespace, setup: TrainingSetup, option: str) -> None:
    """``--demonstrations`` and ``--driver-labels`` need multilane-v0 (the scripted driver reads
    its state), a known driver and no ``env_wrapper`` (the driver acts on the bare env)."""
    from sb3_dsach.envs.scripted import SCRIPTED_DRIVERS
    from sb3_dsach.envs.vec_env import MULTILANE_IDS

    if args.env not in MULTILANE_IDS:
        raise ValueError(f"{option} drives multilane-v0 with a scripted driver, got env {args.env!r}")
    if args.demonstration_driver not in SCRIPTED_DRIVERS:
        raise ValueError(
            f"--demonstration-driver must be one of {sorted(SCRIPTED_DRIVERS)}, got {args.demonstration_driver!r}"
        )
    if setup.env_wrapper is not None:
        raise ValueError(f"{option} reads the bare env's states; the config's env_wrapper changes them")


def _buffer_size(model: Any) -> int | None:
    buffer = getattr(model, "replay_buffer", None)
    return None if buffer is None else int(buffer.size() * buffer.n_envs)  # size() counts rows of n_envs


def _has_tensorboard() -> bool:
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        print("[train] tensorboard is not installed: no TensorBoard events (pip install tensorboard)")
        return False
    return True


def _dump_yaml(record: dict[str, Any]) -> str:
    try:
        import yaml
    except ImportError:  # pragma: no cover
        return json.dumps(record, indent=2, default=str)
    return yaml.safe_dump(json.loads(json.dumps(record, default=str)), sort_keys=False)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``sb3-dsach train``."""
    args = build_parser().parse_args(argv)
    train(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
