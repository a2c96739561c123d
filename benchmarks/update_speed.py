"""Seconds per gradient step of SB3 SAC, DSAC and DSACH, measured in one run, as ratios to SAC.

All models use the same networks (actor and critics ``[256, 256, 256]`` with GELU),
batch 256, Pendulum-v1 (with a cost in ``info``), a buffer pre-filled with 2,000
random transitions. One "gradient step" is one iteration of ``train()``: SAC updates
critic and actor every step; DSAC/DSACH update the critics every step and the actor,
temperature and targets every ``policy_delay = 2`` steps (the paper's value; DSAC's default,
set explicitly for DSACH, whose default for a user's env is 1). DSACH with
``policy_delay=1`` is reported too, to show the per-step cost of the harmonic actor step.

The models are timed in interleaved rounds (SAC, DSAC, DSACH, ... repeated) and the
median per round is reported, so background load affects all of them alike.
A second table splits DSACH's step into its parts.

Usage::

    python benchmarks/update_speed.py [--threads 2] [--rounds 7] [--steps 40]

Writes ``benchmarks/results/update_speed_<threads>threads.json``.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from collections import defaultdict
from pathlib import Path

import gymnasium as gym
import torch as th
from stable_baselines3 import SAC

from sb3_dsach import DSAC, DSACH
from sb3_dsach.wrappers import CostWrapper, PendulumCost

RESULTS_DIR = Path(__file__).resolve().parent / "results"
NET = dict(net_arch=[256, 256, 256], activation_fn=th.nn.GELU)


def build(name: str, batch_size: int, fill: int):
    env = CostWrapper(gym.make("Pendulum-v1"), PendulumCost(5.0))
    common = dict(batch_size=batch_size, learning_starts=fill, seed=0, device="cpu", policy_kwargs=NET)
    if name == "SAC":
        model = SAC("MlpPolicy", env, **common)
    elif name == "DSAC":
        model = DSAC("MlpPolicy", env, **common)
    elif name == "DSACH":
        model = DSACH("MlpPolicy", env, policy_delay=2, **common)
    elif name == "DSACH (policy_delay=1)":
        model = DSACH("MlpPolicy", env, policy_delay=1, **common)
    else:
        raise ValueError(name)
    model.learn(fill)  # random transitions only: learning starts after `fill` steps
    return model


def time_train(model, steps: int, batch_size: int) -> float:
    start = time.perf_counter()
    model.train(steps, batch_size)
    return (time.perf_counter() - start) / steps


def dsach_breakdown(model: DSACH, steps: int, batch_size: int) -> dict[str, float]:
    """Mean seconds per call of DSACH's parts, by wrapping its methods with timers."""
    import sb3_dsach.dsach.dsach as dsac_h_module

    totals: dict[str, float] = defaultdict(float)
    counts: dict[str, int] = defaultdict(int)

    def timed(name, fn):
        def wrapper(*args, **kwargs):
            t0 = time.perf_counter()
            out = fn(*args, **kwargs)
            totals[name] += time.perf_counter() - t0
            counts[name] += 1
            return out

        return wrapper

    patched = {
        "_critic_step": "critic_step",
        "_actor_step": "actor_step",
        "actor_gradients": "actor_gradients (forward + 2 grads)",
        "_temperature_step": "temperature_step",
    }
    for attr, label in patched.items():
        setattr(model, attr, timed(label, getattr(model, attr)))
    model.replay_buffer.sample = timed("replay sample", model.replay_buffer.sample)
    solve = dsac_h_module.solve_harmonic
    dsac_h_module.solve_harmonic = timed("solve_harmonic", solve)
    try:
        start = time.perf_counter()
        model.train(steps, batch_size)
        total = time.perf_counter() - start
    finally:  # remove the instance-level wrappers
        for attr in patched:
            del model.__dict__[attr]
        del model.replay_buffer.__dict__["sample"]
        dsac_h_module.solve_harmonic = solve
    parts = {name: totals[name] / steps for name in totals}  # seconds per gradient step
    parts["total"] = total / steps
    return parts


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--steps", type=int, default=40, help="gradient steps per timing")
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--fill", type=int, default=2_000)
    args = parser.parse_args()
    th.set_num_threads(args.threads)

    names = ["SAC", "DSAC", "DSACH", "DSACH (policy_delay=1)"]
    models = {name: build(name, args.batch_size, args.fill) for name in names}
    for model in models.values():  # warm-up (allocator, oneDNN kernels)
        model.train(10, args.batch_size)
    samples: dict[str, list[float]] = {name: [] for name in names}
    for _ in range(args.rounds):
        for name in names:
            samples[name].append(time_train(models[name], args.steps, args.batch_size))
    median = {name: statistics.median(v) for name, v in samples.items()}
    breakdown = dsach_breakdown(models["DSACH"], 4 * args.steps, args.batch_size)

    lines = [
        f"torch {th.__version__}, {args.threads} threads, batch {args.batch_size}, nets [256, 256, 256] GELU, "
        f"{args.rounds} interleaved rounds x {args.steps} steps, {platform.processor() or platform.machine()}",
        "",
        "| algorithm | ms / gradient step (median) | ratio to SAC |",
        "|---|---|---|",
    ]
    for name in names:
        lines.append(f"| {name} | {1e3 * median[name]:.2f} | {median[name] / median['SAC']:.2f} |")
    lines += ["", "| DSACH part | ms / gradient step | share |", "|---|---|---|"]
    for part, sec in sorted(breakdown.items(), key=lambda kv: -kv[1]):
        lines.append(f"| {part} | {1e3 * sec:.2f} | {sec / breakdown['total']:.0%} |")
    print("\n".join(lines))
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    (RESULTS_DIR / f"update_speed_{args.threads}threads.json").write_text(
        json.dumps(
            {
                "args": vars(args),
                "torch": th.__version__,
                "samples_s": samples,
                "median_s": median,
                "dsach_parts_s": breakdown,
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
