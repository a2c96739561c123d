"""``make demo`` / ``python -m sb3_dsach demo --out demo_output``: the whole workflow, briefly.

1. trains DSAC-H on ``multilane-v0`` (the training scene: a short route with one
   junction and random reference redraws) for a short budget, evaluating on a few
   validation scenarios along the way (:class:`~sb3_dsach.workflow.callbacks.ScenarioEvalCallback`);
2. evaluates the final policy on held-out scenarios (seeds 10_000_000 + i) with
   reference selection;
3. draws the training curves and the statistics figures;
4. records one video with the reference path and the action-preference bars.

Everything goes under ``--out``; the last lines printed say where. The default
budget is sized to finish within 15 minutes on 2 CPU cores: it shows the workflow,
not the paper's result (that needs the full 2e5-iteration budget, see
docs/workflow.md).
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import shutil
import time
from collections.abc import Sequence
from typing import Any

#: default training budget in environment steps (see docs/workflow.md for the timing)
DEFAULT_TIMESTEPS = 100_000
#: wall-clock cap on the training part (the whole demo then stays under 15 minutes)
DEFAULT_MAX_TRAIN_MINUTES = 11.0

__all__ = ["DEFAULT_MAX_TRAIN_MINUTES", "DEFAULT_TIMESTEPS", "demo_hyperparameters", "main", "run_demo"]


def demo_hyperparameters(timesteps: int) -> dict[str, Any]:
    """DSACH arguments of the demo: the paper's values except the update ratio and warm-up.

    The paper takes one gradient step per 20 env steps over 2e5 iterations (4e6 env
    steps, 2e5 gradient steps); the demo takes one per 10 env steps, so that its
    budget gets 10_000 gradient steps, with a replay buffer that holds the whole run
    and a warm-up of 5 % of it (paper: 1e4 transitions).
    """
    return {
        "learning_rate": 1e-4,  # critics (paper)
        "actor_learning_rate": 3e-4,  # paper
        "alpha_learning_rate": 3e-4,  # paper
        "buffer_size": max(int(timesteps), 1_000),
        "learning_starts": max(min(int(0.05 * timesteps), 10_000), 100),
        "batch_size": 256,  # paper
        "gamma": 0.99,  # paper
        "tau": 0.005,  # paper
        "train_freq": 10,  # env steps per gradient step (paper: 20)
        "gradient_steps": 1,
        "policy_delay": 2,  # paper
        "harmonic_rho": 0.9,  # paper
        "cost_weight": 1.0,  # lambda, paper
    }


def run_demo(
    out: str,
    timesteps: int = DEFAULT_TIMESTEPS,
    seed: int = 0,
    eval_episodes: int = 10,
    eval_freq: int | None = None,
    curve_episodes: int = 5,
    video_max_steps: int | None = 600,
    device: str = "auto",
    progress: bool = True,
    max_train_minutes: float | None = DEFAULT_MAX_TRAIN_MINUTES,
    threads: int = 1,
) -> dict[str, Any]:
    """Train, evaluate, plot and record; returns the paths written and the metrics.

    ``threads``: torch CPU threads (1 is fastest for these small networks and robust when
    other processes share the cores: oversubscribed OpenMP threads slow training ~10x).
    ``max_train_minutes``: stop training earlier than ``timesteps`` if this wall-clock time is used up.
    """
    import torch

    if int(timesteps) != timesteps or timesteps < 1:
        raise ValueError(f"timesteps must be an integer >= 1, got {timesteps!r}")
    if seed >= 10_000_000:
        raise ValueError(f"training seed {seed} must be below 10_000_000 (the held-out scenario seeds)")
    previous_threads = torch.get_num_threads()
    torch.set_num_threads(int(threads))
    try:
        return _train_evaluate_plot_record(
            out, timesteps, seed, eval_episodes, eval_freq, curve_episodes, video_max_steps, device, progress,
            max_train_minutes,
        )  # fmt: skip
    finally:
        torch.set_num_threads(previous_threads)


def _train_evaluate_plot_record(
    out: str,
    timesteps: int,
    seed: int,
    eval_episodes: int,
    eval_freq: int | None,
    curve_episodes: int,
    video_max_steps: int | None,
    device: str,
    progress: bool,
    max_train_minutes: float | None,
) -> dict[str, Any]:
    from sb3_dsach.workflow import training
    from sb3_dsach.workflow.callbacks import ScenarioEvalCallback, StopTrainingOnWallClock
    from sb3_dsach.workflow.evaluation import (
        HELD_OUT_SEED_BASE,
        evaluate_policy_scenarios,
        evaluation_config,
        format_metrics,
        write_results,
    )
    from sb3_dsach.workflow.plots import plot_statistics, plot_training_curves
    from sb3_dsach.workflow.video import record_videos

    paths = {name: os.path.join(out, name) for name in ("train", "eval", "figures", "video")}
    for name in ("train", "eval", "figures"):  # video/: RecordVideo makes it (and warns if it exists)
        os.makedirs(paths[name], exist_ok=True)
    # A second `make demo` starts a new curve, new TensorBoard events and new frames instead of
    # appending to the old ones.
    stale = [os.path.join(paths["train"], "eval_curve.csv")]
    stale += glob.glob(os.path.join(paths["video"], "frames", "*.png"))
    for path in stale:
        if os.path.exists(path):
            os.remove(path)
    shutil.rmtree(os.path.join(paths["train"], "tb"), ignore_errors=True)
    timings: dict[str, float] = {}

    start = time.time()
    # train/ is a run folder of `sb3-dsach train`, without checkpoints; the model goes to out/.
    args = training.build_parser().parse_args(
        ["--algo", "dsach", "--env", "multilane-v0", "--seed", str(seed), "--out", paths["train"],
         "--checkpoint-freq", "0", "--device", device, "--verbose", "0",
         "--progress" if progress else "--no-progress"]
    )  # fmt: skip
    callback = ScenarioEvalCallback(
        eval_freq=eval_freq or max(int(timesteps) // 6, 1),
        n_episodes=curve_episodes,
        log_dir=paths["train"],
        verbose=1,
    )
    callbacks = [callback]
    limit = None
    if max_train_minutes is not None:
        limit = StopTrainingOnWallClock(60.0 * max_train_minutes, verbose=1)
        callbacks.append(limit)
    print(f"[demo] training DSACH on multilane-v0 for {timesteps} env steps (logs: {paths['train']})")
    model_path = os.path.join(out, "model.zip")
    hyperparams = {"n_timesteps": int(timesteps), **demo_hyperparameters(timesteps)}
    model = training.train(args, hyperparams=hyperparams, callbacks=callbacks, model_path=model_path)
    if limit is not None and limit.stopped_early:
        callback.evaluate()  # the curve's last point at the step where training stopped
    timings["train_s"] = time.time() - start

    start = time.time()
    print(f"[demo] evaluating on {eval_episodes} held-out scenarios")
    result = evaluate_policy_scenarios(
        model, n_episodes=eval_episodes, env_config=evaluation_config(), progress=progress
    )
    extra = {
        "model": model_path,
        "algo": "dsach",
        "timesteps_trained": int(model.num_timesteps),
        "seeds": [HELD_OUT_SEED_BASE, HELD_OUT_SEED_BASE + eval_episodes - 1],
        "reference_selection": True,
        "env_config": evaluation_config(),
    }
    files = write_results(result, paths["eval"], extra)
    print(format_metrics(result.metrics))
    timings["evaluate_s"] = time.time() - start

    start = time.time()
    curves = plot_training_curves(
        [paths["train"]], ["DSAC-H (demo)"], os.path.join(paths["figures"], "training_curves.png")
    )
    figures = [curves, *plot_statistics(paths["eval"], paths["figures"])]
    video = record_videos(model, paths["video"], n_episodes=1, max_steps=video_max_steps)
    timings["figures_and_video_s"] = time.time() - start

    summary = {
        "model": model_path,
        "eval_curve": callback.curve_path,
        "metrics": files["metrics"],
        "steps": files["steps"],
        "figures": figures,
        "videos": video["videos"],
        "frames": video["frames"],
        "timesteps_trained": int(model.num_timesteps),
        "gradient_steps": int(model._n_updates),
        "stopped_by_wall_clock": bool(limit is not None and limit.stopped_early),
        "timings_s": {k: round(v, 1) for k, v in timings.items()},
        "metrics_summary": {k: v for k, v in result.metrics.items() if k != "per_episode"},
    }
    with open(os.path.join(out, "summary.json"), "w") as fh:
        json.dump(summary, fh, indent=2)
        fh.write("\n")
    return summary


def build_parser() -> argparse.ArgumentParser:
    from sb3_dsach.workflow.cli_options import add_progress_argument, add_threads_argument

    parser = argparse.ArgumentParser(
        prog="sb3-dsach demo",
        description="Train DSAC-H briefly on multilane-v0, evaluate it, plot, record a video.",
    )
    parser.add_argument("--out", default="demo_output", help="output directory (default demo_output)")
    parser.add_argument(
        "--timesteps", type=int, default=DEFAULT_TIMESTEPS, help=f"env steps (default {DEFAULT_TIMESTEPS})"
    )
    parser.add_argument("--seed", type=int, default=0, help="training seed (< 10_000_000)")
    parser.add_argument(
        "--eval-episodes", type=int, default=10, help="held-out scenarios for the final evaluation"
    )
    parser.add_argument("--eval-freq", type=int, default=None, help="steps between training-time evaluations")
    parser.add_argument(
        "--max-train-minutes",
        type=float,
        default=DEFAULT_MAX_TRAIN_MINUTES,
        help=f"stop training after this wall-clock time (default {DEFAULT_MAX_TRAIN_MINUTES}; 0: no limit)",
    )
    add_threads_argument(parser, 1, "torch CPU threads (default 1)")
    parser.add_argument("--device", default="auto")
    add_progress_argument(parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m sb3_dsach demo``."""
    args = build_parser().parse_args(argv)
    summary = run_demo(
        args.out,
        args.timesteps,
        args.seed,
        args.eval_episodes,
        args.eval_freq,
        device=args.device,
        progress=args.progress,
        max_train_minutes=args.max_train_minutes or None,
        threads=args.threads,
    )
    print(
        f"\n[demo] trained {summary['timesteps_trained']} env steps ({summary['gradient_steps']} gradient steps"
        + (", stopped by the wall-clock limit)" if summary["stopped_by_wall_clock"] else ")")
    )
    print("[demo] done in " + ", ".join(f"{k} {v:.0f} s" for k, v in summary["timings_s"].items()))
    print(f"  model          {summary['model']}")
    print(
        f"  training curve {summary['eval_curve']}  (TensorBoard: tensorboard --logdir {os.path.join(args.out, 'train')})"
    )
    print(f"  metrics        {summary['metrics']}")
    print(f"  per-step CSV   {summary['steps']}")
    print(f"  figures        {os.path.dirname(summary['figures'][0])}/ ({len(summary['figures'])} PNG)")
    print(f"  video          {summary['videos'][0]}  (frames: {os.path.dirname(summary['frames'][0])}/)")
    print(f"  summary        {os.path.join(args.out, 'summary.json')}")
    return 0
