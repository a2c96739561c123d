"""Learning benchmark on Pendulum-v1: SB3 SAC vs DSAC vs DSACH (cost 0 and a speed cost).

Every run trains for the same number of environment steps with the same collection
schedule (``train_freq=1, gradient_steps=1, batch_size=256, learning_starts=100``,
SB3's SAC defaults), then evaluates the final deterministic policy on 20 episodes of
Pendulum-v1 with ``PendulumCost(limit)`` (cost 1 per step with ``|theta_dot| > limit``)
so that every algorithm gets an episode cost, whether it saw costs or not.

Configurations (each algorithm at its package defaults otherwise):

- ``sac``: SB3 SAC (lr 3e-4, ``[256, 256]`` ReLU nets)
- ``dsac``: DSAC (critic lr 1e-4, actor/alpha lr 3e-4, ``[256]*3`` GELU, policy delay 2)
- ``dsac_lr3e-4``: DSAC with critic lr 3e-4 (SAC's learning rate)
- ``dsac_sac_rates``: DSAC with SAC's update budget (lr 3e-4 everywhere, ``policy_delay=1``)
- ``dsach_cost0``: DSACH on Pendulum with cost 0 everywhere
- ``dsach_cost``: DSACH on Pendulum with ``PendulumCost(limit)``
- ``dsach_cost0_sac_rates``, ``dsach_cost_sac_rates``: the same with SAC's update budget

Usage::

    nice -n 10 python benchmarks/learning.py run --steps 20000 --seeds 0 1 2 --workers 2
    python benchmarks/learning.py summary        # markdown table from the saved JSON files

Results: ``benchmarks/results/learning/<config>_seed<k>.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results" / "learning"
CONFIGS = (
    "sac",
    "dsac",
    "dsac_lr3e-4",
    "dsac_sac_rates",
    "dsach_cost0",
    "dsach_cost",
    "dsach_cost0_sac_rates",
    "dsach_cost_sac_rates",
)
SAC_RATES = dict(learning_rate=3e-4, actor_learning_rate=3e-4, alpha_learning_rate=3e-4, policy_delay=1)
PAPER_RATES = dict(learning_rate=1e-4, actor_learning_rate=3e-4, alpha_learning_rate=3e-4, policy_delay=2)
COMMON = dict(
    learning_starts=100, batch_size=256, train_freq=1, gradient_steps=1, buffer_size=1_000_000, device="cpu"
)


def _zero_cost(*_: Any) -> float:
    return 0.0


def make_env(config: str, limit: float):
    import gymnasium as gym

    from sb3_dsach.wrappers import CostWrapper, PendulumCost

    cost_fn = _zero_cost if config.startswith("dsach_cost0") else PendulumCost(limit)
    return CostWrapper(gym.make("Pendulum-v1"), cost_fn)


def make_model(config: str, env, seed: int, net_arch: list[int] | None = None):
    from stable_baselines3 import SAC

    from sb3_dsach import DSAC, DSACH

    kwargs: dict[str, Any] = dict(seed=seed, **COMMON)
    if net_arch:  # same hidden sizes for every algorithm; each keeps its activation (SAC ReLU, DSAC GELU)
        kwargs["policy_kwargs"] = dict(net_arch=list(net_arch))
    if config == "sac":
        return SAC("MlpPolicy", env, **kwargs)
    if config == "dsac":
        return DSAC("MlpPolicy", env, **kwargs)
    if config == "dsac_lr3e-4":
        return DSAC("MlpPolicy", env, learning_rate=3e-4, **kwargs)
    if config == "dsac_sac_rates":  # SAC's update budget: lr 3e-4 everywhere, actor/alpha/targets every step
        return DSAC("MlpPolicy", env, **SAC_RATES, **kwargs)
    # DSACH as it was when these results were recorded: the paper's values, raw costs, no budget
    # (its constructor defaults changed with issue 13, see benchmarks/user_env_defaults.py)
    paper_cost = dict(cost_budget=None, normalize_cost=False)
    if config in ("dsach_cost0", "dsach_cost"):
        return DSACH("MlpPolicy", env, **PAPER_RATES, **paper_cost, **kwargs)
    if config in ("dsach_cost0_sac_rates", "dsach_cost_sac_rates"):
        return DSACH("MlpPolicy", env, **SAC_RATES, **paper_cost, **kwargs)
    raise ValueError(f"unknown config {config!r}, expected one of {CONFIGS}")


def evaluate(model, limit: float, episodes: int, seed: int) -> dict[str, float]:
    """Deterministic episodes on Pendulum with the speed cost: mean return and mean episode cost."""
    env = make_env("dsach_cost", limit)
    returns, costs = [], []
    for ep in range(episodes):
        obs, _ = env.reset(seed=10_000 + 100 * seed + ep)
        done, ret, cost = False, 0.0, 0.0
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            ret += float(reward)
            cost += info["cost"]
            done = terminated or truncated
        returns.append(ret)
        costs.append(cost)
    return {"return_mean": float(np.mean(returns)), "cost_mean": float(np.mean(costs))}


def run_one(
    config: str,
    seed: int,
    steps: int,
    limit: float,
    eval_every: int,
    eval_episodes: int,
    net_arch: list[int] | None,
) -> dict[str, Any]:
    import torch as th

    th.set_num_threads(1)
    env = make_env(config, limit)
    model = make_model(config, env, seed, net_arch)
    curve = []
    start = time.perf_counter()
    done_steps = 0
    while done_steps < steps:
        chunk = min(eval_every, steps - done_steps)
        model.learn(chunk, reset_num_timesteps=False)
        done_steps += chunk
        point = evaluate(model, limit, 5, seed)
        curve.append({"timesteps": done_steps, **point})
    train_seconds = time.perf_counter() - start
    final = evaluate(model, limit, eval_episodes, seed)
    result = {
        "config": config,
        "seed": seed,
        "steps": steps,
        "cost_limit": limit,
        "final_eval_episodes": eval_episodes,
        "final": final,
        "curve": curve,
        "wall_seconds": train_seconds,
        "settings": {**{k: v for k, v in COMMON.items() if k != "device"}, "net_arch": net_arch or "default"},
    }
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"{config}_seed{seed}.json").write_text(json.dumps(result, indent=1))
    return result


def summary(results_dir: Path = RESULTS) -> str:
    rows = {}
    for path in sorted(results_dir.glob("*.json")):
        data = json.loads(path.read_text())
        rows.setdefault(data["config"], []).append(data)
    lines = [
        "| config | seeds | steps | nets | final return (mean ± std over seeds) | episode cost (mean ± std) | wall s / run |",
        "|---|---|---|---|---|---|---|",
    ]
    for config in CONFIGS:
        runs = rows.get(config, [])
        if not runs:
            continue
        ret = np.array([r["final"]["return_mean"] for r in runs])
        cost = np.array([r["final"]["cost_mean"] for r in runs])
        wall = np.mean([r["wall_seconds"] for r in runs])
        seeds = ",".join(str(r["seed"]) for r in sorted(runs, key=lambda r: r["seed"]))
        lines.append(
            f"| {config} | {seeds} | {runs[0]['steps']} | {runs[0]['settings'].get('net_arch', 'default')} | {ret.mean():.1f} ± {ret.std():.1f} | "
            f"{cost.mean():.1f} ± {cost.std():.1f} | {wall:.0f} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run")
    run.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=CONFIGS)
    run.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    run.add_argument("--steps", type=int, default=20_000)
    run.add_argument("--limit", type=float, default=5.0, help="PendulumCost limit on |theta_dot| (rad/s)")
    run.add_argument("--eval-every", type=int, default=5_000)
    run.add_argument("--eval-episodes", type=int, default=20)
    run.add_argument("--workers", type=int, default=2)
    run.add_argument(
        "--net-arch",
        type=int,
        nargs="*",
        default=None,
        help="hidden sizes for all algorithms (default: each one's own)",
    )
    sub.add_parser("summary")
    args = parser.parse_args()

    if args.command == "summary":
        print(summary())
        return
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    jobs = [(c, s) for s in args.seeds for c in args.configs]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        futures = {
            pool.submit(
                run_one, c, s, args.steps, args.limit, args.eval_every, args.eval_episodes, args.net_arch
            ): (c, s)
            for c, s in jobs
        }
        for fut in as_completed(futures):
            res = fut.result()
            print(
                f"{res['config']} seed {res['seed']}: return {res['final']['return_mean']:.1f}, "
                f"cost {res['final']['cost_mean']:.1f}, {res['wall_seconds']:.0f} s",
                flush=True,
            )
    print(summary())


if __name__ == "__main__":
    main()
