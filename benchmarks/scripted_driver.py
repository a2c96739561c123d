"""The scripted driver (:mod:`sb3_dsach.envs.scripted`) on the held-out scenarios.

Runs ``make_scripted_driver(name, env)`` on ``held_out_seeds(episodes)`` with
``evaluation_config()`` (default scene: 400 m route, 60 s limit, one junction) and
reports the outcome rates, the mean cost per step and per cost term (``info["cost_terms"]``),
the mean speed, the lateral error to the lane the driver holds, the share of steps in
which each rule limited the acceleration, and the wall time.

    OMP_NUM_THREADS=1 python benchmarks/scripted_driver.py                # 50 scenarios, idm
    python benchmarks/scripted_driver.py --episodes 20 --set time_gap=3.0  # driver parameters
    python benchmarks/scripted_driver.py --config '{"crossing_flow_range": [400, 800]}'
    python benchmarks/scripted_driver.py --driver standstill --out benchmarks/results/standstill.json

Prints a summary and writes ``benchmarks/results/scripted_driver.json``.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import time
from collections import Counter, defaultdict
from pathlib import Path

import gymnasium as gym
import numpy as np

import sb3_dsach  # noqa: F401  (registers multilane-v0)
from sb3_dsach.envs.scripted import IDMDriver, make_scripted_driver
from sb3_dsach.workflow.evaluation import (
    HELD_OUT_SEED_BASE,
    VALIDATION_SEED_BASE,
    episode_outcome,
    evaluation_config,
    held_out_seeds,
)

ROOT = Path(__file__).resolve().parents[1]


def _parse_set(items: list[str]) -> dict[str, float | bool]:
    out: dict[str, float | bool] = {}
    for item in items:
        key, _, value = item.partition("=")
        if not value:
            raise SystemExit(f"--set takes key=value, got {item!r}")
        out[key] = value.lower() == "true" if value.lower() in ("true", "false") else float(value)
    return out


class StandStill(IDMDriver):
    """Baseline ``--driver standstill``: brakes to a standstill at once and holds its lane."""

    def desired_acceleration(self) -> float:
        self.last = {"reason": "stop"}
        return -1.5 if self._u.state[3] > 0.0 else 0.0


def run(name: str, episodes: int, driver_kwargs: dict, overrides: dict, seed_base: int = HELD_OUT_SEED_BASE) -> dict:
    """All episodes; returns the summary dict (also the JSON payload)."""
    config = evaluation_config(overrides=overrides)
    env = gym.make("multilane-v0", config=config)
    driver = StandStill(env, **driver_kwargs) if name == "standstill" else make_scripted_driver(name, env, **driver_kwargs)
    outcomes: Counter = Counter()
    terms: dict[str, float] = defaultdict(float)
    reasons: Counter = Counter()
    per_episode = []
    steps = 0
    cost = speed = 0.0
    lateral: list[float] = []
    start = time.perf_counter()
    for seed in held_out_seeds(episodes, base=seed_base):
        obs, info = env.reset(seed=seed)
        ep_cost, ep_steps = 0.0, 0
        while True:
            obs, _, terminated, truncated, info = env.step(driver(obs))
            ep_steps += 1
            ep_cost += info["cost"]
            speed += info["speed"]
            for key, value in info["cost_terms"].items():
                terms[key] += value
            reasons[driver.last["reason"].split()[0]] += 1
            u = env.unwrapped
            lateral.append(abs(u.state[1] - u.geometry.lane_centre(driver.lane)))
            if terminated or truncated:
                break
        last = {**info, "truncated": truncated, "episode": len(per_episode), "seed": seed, "step": ep_steps}
        outcome = episode_outcome(last)
        outcomes[outcome] += 1
        steps += ep_steps
        cost += ep_cost
        per_episode.append(
            {
                "seed": seed,
                "outcome": outcome,
                "time": round(float(u.time), 2),
                "distance": round(float(info["distance"]), 1),
                "cost_per_step": ep_cost / ep_steps,
            }
        )
    wall = time.perf_counter() - start
    lateral_arr = np.array(lateral)
    return {
        "driver": name,
        "driver_kwargs": driver_kwargs,
        "config_overrides": overrides,
        "episodes": episodes,
        "seeds": f"held_out_seeds({episodes}, base={seed_base})",
        "steps": steps,
        **{f"{o}_rate": outcomes[o] / episodes for o in ("arrival", "collision", "out_of_area", "timeout")},
        "collisions": outcomes["collision"],
        "mean_cost_per_step": cost / steps,
        "mean_cost_terms_per_step": {k: v / steps for k, v in terms.items()},
        "mean_speed": speed / steps,
        "mean_abs_lane_error": float(lateral_arr.mean()),
        "p99_abs_lane_error": float(np.percentile(lateral_arr, 99)),
        "rule_share": {k: v / steps for k, v in sorted(reasons.items())},
        "wall_s": wall,
        "steps_per_s": steps / wall,
        "per_episode": per_episode,
        "commit": _commit(),
        "python": platform.python_version(),
    }


def _commit() -> str | None:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
        )
    except OSError:
        return None
    return out.stdout.strip() or None


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--driver", default="idm", help="a scripted driver (idm) or the baseline 'standstill'")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="driver parameters")
    parser.add_argument("--config", default="{}", help="env config overrides (JSON)")
    parser.add_argument(
        "--seed-base", type=int, default=HELD_OUT_SEED_BASE,
        help=f"first scenario seed (held-out {HELD_OUT_SEED_BASE}; validation {VALIDATION_SEED_BASE})",
    )
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "scripted_driver.json"))
    args = parser.parse_args(argv)
    result = run(args.driver, args.episodes, _parse_set(args.set), json.loads(args.config), args.seed_base)
    terms = result["mean_cost_terms_per_step"]
    print(
        f"{args.driver} on {args.episodes} scenarios from seed {args.seed_base}: arrival {result['arrival_rate']:.0%}, "
        f"collision {result['collision_rate']:.0%}, out of area {result['out_of_area_rate']:.0%}, "
        f"timeout {result['timeout_rate']:.0%}"
    )
    print(
        f"cost per step {result['mean_cost_per_step']:.4f} ("
        + ", ".join(f"{k} {v:.4f}" for k, v in terms.items() if k != "c_space")
        + ")"
    )
    print(
        f"mean speed {result['mean_speed']:.2f} m/s, lane error mean {result['mean_abs_lane_error']:.3f} m "
        f"p99 {result['p99_abs_lane_error']:.3f} m; rules {result['rule_share']}; "
        f"{result['steps']} steps in {result['wall_s']:.1f} s"
    )
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
