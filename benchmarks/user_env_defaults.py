"""DSACH's constructor defaults on envs this project did not write, against SB3 SAC's (issue 13).

Every arm trains for the same number of environment steps with the same seeds and the same
hidden sizes, then evaluates its deterministic policy on fixed reset seeds. The cost is in
``info["cost"]`` (``sb3_dsach.wrappers``); SAC ignores it, DSACH trains on it.

Envs:

- ``pendulum``: gymnasium ``Pendulum-v1`` with ``PendulumCost(5.0)`` (cost 1 per step with
  ``|theta_dot| > 5`` rad/s; the swing-up needs about 7.7, so reward and cost conflict).
- ``highway``: highway-env's ``highway-fast-v0`` with continuous actions, 20 vehicles at twice
  the default density, 20 s episodes, and a crash cost (``crash_cost``: 1 on the step of a
  collision, which also ends the episode);
- ``highway_sparse``: the same at the default density (crashes rare in training).

Arms (``--arms``):

- ``sac``: SB3 ``SAC("MlpPolicy", env)``, its own defaults;
- ``dsach``: ``DSACH("MlpPolicy", env)``, the package defaults;
- ``dsach_paper``: the paper's values (critic lr 1e-4, ``policy_delay=2``, no budget, raw costs
  and raw ``g_c``), i.e. DSACH's defaults before issue 13;
- ``dsach_nobudget``, ``dsach_rawcost``, ``dsach_gradnorm``, ``dsach_rho0``, ``dsach_lam4``,
  ``dsach_budget0``, ``dsach_budget1``: the defaults with one setting changed
  (``cost_budget=None``, ``normalize_cost=False``, ``normalize_cost_gradient=True``,
  ``harmonic_rho=0``, ``cost_weight=4``, ``cost_budget=0``, ``cost_budget=1``).

``--cost-scale K`` multiplies the training cost by K (the ``x100`` check of cost-unit invariance);
evaluation always reports the cost in the original units.

Usage::

    OMP_NUM_THREADS=1 nohup python benchmarks/user_env_defaults.py run --env pendulum \\
        --arms sac dsach --seeds 0 1 --steps 15000 --workers 2 &
    python benchmarks/user_env_defaults.py summary

Results: ``benchmarks/results/user_env/<env>_<arm>[_x<K>]_seed<k>.json`` (curve, final
evaluation, the DSACH ``train/`` diagnostics at each evaluation point, wall time).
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

RESULTS = Path(__file__).resolve().parent / "results" / "user_env"
ENVS = ("pendulum", "highway", "highway_sparse")
PAPER = dict(
    learning_rate=1e-4,
    actor_learning_rate=3e-4,
    alpha_learning_rate=3e-4,
    policy_delay=2,
    cost_budget=None,
    normalize_cost=False,
    normalize_cost_gradient=False,
)
ARMS: dict[str, dict[str, Any]] = {
    "sac": {},
    "dsach": {},
    "dsach_paper": PAPER,
    "dsach_nobudget": dict(cost_budget=None),
    "dsach_rawcost": dict(normalize_cost=False),
    "dsach_gradnorm": dict(normalize_cost_gradient=True),
    "dsach_rho0": dict(harmonic_rho=0.0),
    "dsach_lam4": dict(cost_weight=4.0),
    "dsach_budget0": dict(cost_budget=0.0),
    "dsach_budget1": dict(cost_budget=1.0),
}
HIGHWAY_CONFIGS = {
    # twice highway-env's default density: a crash in about 1 of 7 noisy constant-speed episodes
    "highway": {"action": {"type": "ContinuousAction"}, "vehicles_count": 20, "duration": 20, "vehicles_density": 2},
    # the default density: crashes are rare in training (seed 0 saw none in 6000 steps)
    "highway_sparse": {"action": {"type": "ContinuousAction"}, "vehicles_count": 20, "duration": 20},
}
TRAIN_KEYS = (
    "grad_cosine",
    "harmonic_w",
    "conflict_fraction",
    "cost_over_budget",
    "cost_grad_scale",
    "cost_scale",
    "q_cost",
    "q_reward",
    "ent_coef",
)


class ScaledCost:
    """``scale * base(...)``: the same cost in other units."""

    def __init__(self, base, scale: float):
        self.base, self.scale = base, float(scale)

    def __call__(self, *args: Any) -> float:
        return self.scale * float(self.base(*args))


def make_env(env_name: str, cost_scale: float = 1.0):
    import gymnasium as gym

    from sb3_dsach.wrappers import CostWrapper, PendulumCost, crash_cost

    if env_name == "pendulum":
        return CostWrapper(gym.make("Pendulum-v1"), ScaledCost(PendulumCost(5.0), cost_scale))
    if env_name in HIGHWAY_CONFIGS:
        import highway_env  # noqa: F401  (registers the scenes)

        env = gym.make("highway-fast-v0", config=HIGHWAY_CONFIGS[env_name])
        return CostWrapper(env, ScaledCost(crash_cost, cost_scale))
    raise ValueError(f"unknown env {env_name!r}, expected one of {ENVS}")


def make_model(arm: str, env, seed: int, net_arch: list[int] | None):
    from stable_baselines3 import SAC

    from sb3_dsach import DSACH

    kwargs: dict[str, Any] = dict(seed=seed, device="cpu")
    if net_arch:  # the same hidden sizes for both algorithms; each keeps its activation
        kwargs["policy_kwargs"] = dict(net_arch=list(net_arch))
    if arm == "sac":
        return SAC("MlpPolicy", env, **kwargs)
    if arm in ARMS:
        return DSACH("MlpPolicy", env, **ARMS[arm], **kwargs)
    raise ValueError(f"unknown arm {arm!r}, expected one of {sorted(ARMS)}")


def evaluate(model, env_name: str, episodes: int, seed: int) -> dict[str, float]:
    """Deterministic episodes, cost in the original units: mean return, episode cost, crash/violation share."""
    env = make_env(env_name)
    returns, costs, lengths = [], [], []
    for ep in range(episodes):
        obs, _ = env.reset(seed=10_000 + 100 * seed + ep)
        done, ret, cost, steps = False, 0.0, 0.0, 0
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            ret += float(reward)
            cost += info["cost"]
            steps += 1
            done = terminated or truncated
        returns.append(ret)
        costs.append(cost)
        lengths.append(steps)
    return {
        "return_mean": float(np.mean(returns)),
        "cost_mean": float(np.mean(costs)),
        "episodes_with_cost": float(np.mean([c > 0 for c in costs])),
        "length_mean": float(np.mean(lengths)),
    }


def run_name(env_name: str, arm: str, cost_scale: float, seed: int) -> str:
    scale = "" if cost_scale == 1.0 else f"_x{cost_scale:g}"
    return f"{env_name}_{arm}{scale}_seed{seed}"


def run_one(
    env_name: str,
    arm: str,
    seed: int,
    steps: int,
    cost_scale: float,
    eval_every: int,
    eval_episodes: int,
    net_arch: list[int] | None,
) -> dict[str, Any]:
    import torch as th

    th.set_num_threads(1)
    env = make_env(env_name, cost_scale)
    model = make_model(arm, env, seed, net_arch)
    curve = []
    start = time.perf_counter()
    done_steps = 0
    while done_steps < steps:
        chunk = min(eval_every, steps - done_steps)
        model.learn(chunk, reset_num_timesteps=False)
        done_steps += chunk
        point: dict[str, Any] = {"timesteps": done_steps, **evaluate(model, env_name, 5, seed)}
        values = model.logger.name_to_value
        point["train"] = {k: float(values[f"train/{k}"]) for k in TRAIN_KEYS if f"train/{k}" in values}
        curve.append(point)
    train_seconds = time.perf_counter() - start
    final = evaluate(model, env_name, eval_episodes, seed)
    hyper = {} if arm == "sac" else {
        k: getattr(model, k)
        for k in (
            "harmonic_rho",
            "cost_weight",
            "cost_budget",
            "normalize_cost",
            "normalize_cost_gradient",
            "learning_rate",
            "actor_learning_rate",
            "alpha_learning_rate",
            "policy_delay",
        )
    }
    result = {
        "env": env_name,
        "arm": arm,
        "seed": seed,
        "steps": steps,
        "cost_scale": cost_scale,
        "final_eval_episodes": eval_episodes,
        "final": final,
        "curve": curve,
        "wall_seconds": train_seconds,
        "net_arch": net_arch or "default",
        "env_config": HIGHWAY_CONFIGS.get(env_name),
        "hyperparameters": hyper,
    }
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"{run_name(env_name, arm, cost_scale, seed)}.json").write_text(json.dumps(result, indent=1))
    return result


def load_runs(results_dir: Path = RESULTS) -> dict[tuple[str, str, float], list[dict[str, Any]]]:
    rows: dict[tuple[str, str, float], list[dict[str, Any]]] = {}
    for path in sorted(results_dir.glob("*.json")):
        data = json.loads(path.read_text())
        rows.setdefault((data["env"], data["arm"], data["cost_scale"]), []).append(data)
    return rows


def summary(results_dir: Path = RESULTS) -> str:
    rows = load_runs(results_dir)
    lines = [
        "| env | arm | cost x | seeds | steps | return (mean ± std over seeds) | % of SAC | episode cost | "
        "episodes with cost | per seed (return / cost) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for env_name in ENVS:
        sac = rows.get((env_name, "sac", 1.0))
        sac_ret = np.mean([r["final"]["return_mean"] for r in sac]) if sac else None
        for (env_key, arm, scale), runs in sorted(rows.items(), key=lambda kv: (kv[0][0], list(ARMS).index(kv[0][1]), kv[0][2])):
            if env_key != env_name:
                continue
            runs = sorted(runs, key=lambda r: r["seed"])
            ret = np.array([r["final"]["return_mean"] for r in runs])
            cost = np.array([r["final"]["cost_mean"] for r in runs])
            share = np.mean([r["final"]["episodes_with_cost"] for r in runs])
            pct = "-" if sac_ret is None else f"{_percent_of(ret.mean(), sac_ret):.0f} %"
            per_seed = ", ".join(f"{r['final']['return_mean']:.1f} / {r['final']['cost_mean']:.2f}" for r in runs)
            lines.append(
                f"| {env_name} | {arm} | {scale:g} | {','.join(str(r['seed']) for r in runs)} | {runs[0]['steps']} | "
                f"{ret.mean():.1f} ± {ret.std():.1f} | {pct} | {cost.mean():.2f} ± {cost.std():.2f} | "
                f"{100 * share:.0f} % | {per_seed} |"
            )
    return "\n".join(lines)


def _percent_of(value: float, reference: float) -> float:
    """``value`` as a share of ``reference``; for negative returns (Pendulum) ``reference / value``,
    so that a return twice as negative counts as 50 %."""
    if reference < 0:
        return 100.0 * reference / value if value < 0 else 100.0
    return 100.0 * value / reference


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run")
    run.add_argument("--env", choices=ENVS, required=True)
    run.add_argument("--arms", nargs="+", default=["sac", "dsach"], choices=list(ARMS))
    run.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    run.add_argument("--steps", type=int, default=15_000)
    run.add_argument("--cost-scale", type=float, default=1.0)
    run.add_argument("--eval-every", type=int, default=5_000)
    run.add_argument("--eval-episodes", type=int, default=20)
    run.add_argument("--workers", type=int, default=2)
    run.add_argument("--net-arch", type=int, nargs="*", default=[64, 64])
    sub.add_parser("summary")
    args = parser.parse_args()
    if args.command == "summary":
        print(summary())
        return
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    jobs = [(a, s) for s in args.seeds for a in args.arms]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        futures = [
            pool.submit(
                run_one, args.env, a, s, args.steps, args.cost_scale, args.eval_every, args.eval_episodes,
                args.net_arch,
            )
            for a, s in jobs
        ]
        for fut in as_completed(futures):
            res = fut.result()
            print(
                f"{res['env']} {res['arm']} x{res['cost_scale']:g} seed {res['seed']}: "
                f"return {res['final']['return_mean']:.1f}, cost {res['final']['cost_mean']:.2f}, "
                f"{res['wall_seconds']:.0f} s",
                flush=True,
            )
    print(summary())


if __name__ == "__main__":
    main()
