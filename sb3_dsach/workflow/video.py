"""Videos of a saved policy on held-out scenarios (``python -m sb3_dsach record``).

Frames come from highway-env's renderer (``render_mode="rgb_array"``, headless; do
not set ``SDL_VIDEODRIVER=dummy``), the mp4 files from gymnasium's ``RecordVideo``
(moviepy). With reference selection on (the default), the env draws the current
reference path and the three action-preference bars (left, keep, right) in the
bottom-right corner, as in the paper's Figure 3. A few frames of each episode are
also written as PNG files, to look at without a video player.
"""

from __future__ import annotations

import argparse
import glob
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from sb3_dsach.workflow.cli_options import (
    add_cost_shield_argument,
    add_model_run_arguments,
    model_from_args,
    shield_from_args,
)
from sb3_dsach.workflow.evaluation import (
    ENV_ID,
    compute_metrics,
    episode_outcome,
    evaluation_config,
    fit_observation,
    held_out_seeds,
    rollout_episode,
)
from sb3_dsach.workflow.reference_selection import ReferenceSelector

__all__ = ["main", "record_videos"]


def record_videos(
    agent: Any,
    out_dir: str,
    n_episodes: int = 2,
    seeds: Sequence[int] | None = None,
    env_config: dict[str, Any] | None = None,
    reference_selection: bool = True,
    selection_period: int = 10,
    max_steps: int | None = None,
    frame_every: int = 100,
    name_prefix: str = "multilane",
    env_id: str = ENV_ID,
) -> dict[str, Any]:
    """Record one mp4 per episode into ``out_dir`` and PNG frames into ``out_dir/frames``.

    :param agent: an SB3 model or a callable obs -> action.
    :param seeds: one per episode; default the first held-out seeds.
    :param frame_every: also save every ``frame_every``-th frame (and the first and last) as PNG.
    :return: ``{"videos": [...], "frames": [...], "episodes": [per-episode summaries]}``.
    """
    import gymnasium as gym
    import matplotlib.image
    from gymnasium.wrappers import RecordVideo

    import sb3_dsach  # noqa: F401  (registers multilane-v0)

    if int(frame_every) != frame_every or frame_every < 1:
        raise ValueError(f"frame_every must be an integer >= 1, got {frame_every!r}")
    seeds = list(seeds) if seeds is not None else held_out_seeds(n_episodes)
    config = fit_observation(agent, dict(env_config) if env_config is not None else evaluation_config())
    env = gym.make(env_id, config=config, render_mode="rgb_array")
    fps = int(round(float(env.unwrapped.config.get("policy_frequency", 10))))
    env = RecordVideo(
        env,
        video_folder=out_dir,
        episode_trigger=lambda _: True,
        name_prefix=name_prefix,
        fps=fps,
        disable_logger=True,
    )
    os.makedirs(
        os.path.join(out_dir, "frames"), exist_ok=True
    )  # after RecordVideo: it warns on existing folders
    selector = (
        ReferenceSelector(agent, period=selection_period)
        if reference_selection and hasattr(agent, "policy")
        else None
    )
    frames: list[str] = []
    summaries = []

    def save_frame(episode: int, step: int) -> None:
        if not env.recorded_frames:
            return
        frame = np.asarray(env.recorded_frames[-1])
        path = os.path.join(out_dir, "frames", f"{name_prefix}-episode-{episode}-step-{step:05d}.png")
        matplotlib.image.imsave(path, frame)
        frames.append(path)

    try:
        for episode, seed in enumerate(seeds):

            def on_step(record: dict[str, Any], episode: int = episode) -> None:
                if record["step"] == 1 or record["step"] % frame_every == 0:
                    save_frame(episode, record["step"])

            records = rollout_episode(env, agent, seed, episode, selector, max_steps, on_step)
            if records[-1]["step"] % frame_every != 0:
                save_frame(episode, records[-1]["step"])
            summaries.append(
                {
                    "episode": episode,
                    "seed": seed,
                    "steps": len(records),
                    "outcome": episode_outcome(records[-1]),
                    "distance_m": records[-1]["x"],
                    "lane_changes": compute_metrics(records)["per_episode"][0]["lane_changes"],
                }
            )
    finally:
        env.close()  # writes the last episode's mp4
    # RecordVideo names episode i's file "<prefix>-episode-<i>.mp4" (episode ids count resets from 0)
    videos = [os.path.join(out_dir, f"{name_prefix}-episode-{i}.mp4") for i in range(len(seeds))]
    missing = [v for v in videos if not os.path.isfile(v)]
    if missing:
        raise RuntimeError(
            f"RecordVideo did not write {missing} (found {sorted(glob.glob(os.path.join(out_dir, '*.mp4')))})"
        )
    return {"videos": videos, "frames": frames, "episodes": summaries}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sb3-dsach record",
        description="Record mp4 videos (and PNG frames) of a saved model on held-out multilane-v0 scenarios.",
    )
    parser.add_argument("model", nargs="?", help="saved model (.zip); or --pretrained")
    parser.add_argument("--episodes", type=int, default=2)
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--no-reference-selection", action="store_true", help="no action preferences / bars")
    parser.add_argument("--frame-every", type=int, default=100, help="save every N-th frame as PNG")
    add_cost_shield_argument(parser)
    add_model_run_arguments(parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m sb3_dsach record``."""
    parser = build_parser()
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(args.threads)  # more threads only add OpenMP overhead for batch-1 inference
    model, _ = model_from_args(args, parser)
    model = shield_from_args(model, args)
    result = record_videos(
        model,
        args.out,
        seeds=held_out_seeds(args.episodes, args.seed_base),
        env_config=evaluation_config(False, args.env_config),
        reference_selection=not args.no_reference_selection,
        max_steps=args.max_steps,
        frame_every=args.frame_every,
    )
    for summary, video in zip(result["episodes"], result["videos"]):
        print(
            f"episode {summary['episode']} (seed {summary['seed']}): {summary['outcome']} after "
            f"{summary['steps']} steps, {summary['distance_m']:.0f} m -> {video}"
        )
    print(f"{len(result['frames'])} PNG frames in {os.path.join(args.out, 'frames')}")
    return 0
