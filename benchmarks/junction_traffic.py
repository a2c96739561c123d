"""Is the junction live? Crossing traffic on the held-out scenarios and on long routes.

Measures, at the default flows (issue 9):

- crossings per minute of simulated time (crossing vehicles that cleared the main road),
  on the held-out 400 m scenarios;
- the share of those episodes in which a *moving* crossing vehicle passes through the
  ego's path (its lane band) less than ``--ahead`` metres in front of the ego;
- overlaps between crossing and main-road vehicles (should be 0: every junction
  collision is then the ego's own), on the held-out scenarios and on ``--routes`` long
  routes (``evaluation_config(long_route=True)``, 12 km each).

The ego is driven by the scripted driver (``--driver idm``, the default) or holds its
speed (``--driver constant``). Example::

    python benchmarks/junction_traffic.py --episodes 50 --routes 50 --out benchmarks/results/junction_traffic.json
"""

from __future__ import annotations

import argparse
import json
import os
import time

import gymnasium as gym
import numpy as np

import sb3_dsach  # noqa: F401  (registers multilane-v0)
from sb3_dsach.envs.rewards import rectangles_overlap
from sb3_dsach.envs.traffic import CLEN, CS, CV, CWID
from sb3_dsach.workflow.evaluation import (
    HELD_OUT_SEED_BASE,
    VALIDATION_SEED_BASE,
    evaluation_config,
    held_out_seeds,
)


def crossing_main_overlaps(env) -> int:
    """Pairs (crossing vehicle, main-road vehicle) whose rectangles overlap now."""
    tr = env.traffic
    if not tr.n_cross or not tr.n_main:
        return 0
    xs, ys, hs, _, ls, ws = tr.vehicles()
    n = tr.n_main
    dx, dy = xs[None, n:] - xs[:n, None], ys[None, n:] - ys[:n, None]
    c, s = np.cos(hs[:n])[:, None], np.sin(hs[:n])[:, None]
    xe, ye = dx * c + dy * s, -dx * s + dy * c
    hit = rectangles_overlap(xe, ye, hs[None, n:] - hs[:n, None], ls[None, n:], ws[None, n:], ls[:n, None], ws[:n, None])
    return int(hit.sum())


def crossing_in_path(env, ahead: float) -> bool:
    """Is a moving crossing vehicle inside the ego's lane band, 0 .. ``ahead`` m in front of it?"""
    tr = env.traffic
    if not tr.n_cross:
        return False
    c = tr.cross
    xs, ys, _, _, _, _ = tr.vehicles()
    n = tr.n_main
    cx, cy = xs[n:], ys[n:]
    x, y = env.state[0], env.state[1]
    g = env.geometry
    y_c = g.lane_centre(g.ego_lane_of(y))
    ext = 0.5 * (c[CLEN] + c[CWID])
    band = np.abs(cy - y_c) < 0.5 * g.lane_width + ext
    dx = cx - x
    return bool(np.any(band & (dx > 0.0) & (dx < ahead) & (c[CV] > 0.5) & (c[CS] > -1e9)))


def make_driver(name: str, env):
    if name == "constant":
        return lambda obs: np.zeros(2)
    from sb3_dsach.envs.scripted import make_scripted_driver

    return make_scripted_driver(name, env)


def run(config: dict, seeds: list[int], driver_name: str, ahead: float) -> dict:
    env = gym.make("multilane-v0", config=config).unwrapped
    sim_time = 0.0
    crossings = overlaps = in_path_episodes = ego_collisions = steps = 0
    km = 0.0
    t0 = time.perf_counter()
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        driver = make_driver(driver_name, env)
        seen = False
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(driver(obs))
            done = terminated or truncated
            steps += 1
            overlaps += crossing_main_overlaps(env)
            seen = seen or crossing_in_path(env, ahead)
        ego_collisions += int(info["crashed"])
        sim_time += env.time
        crossings += env.traffic.crossings
        in_path_episodes += int(seen)
        km += info["distance"] / 1000.0
    return {
        "episodes": len(seeds),
        "driver": driver_name,
        "simulated_minutes": sim_time / 60.0,
        "crossings": crossings,
        "crossings_per_minute": crossings / max(sim_time / 60.0, 1e-9),
        "episodes_with_crossing_in_path": in_path_episodes / len(seeds),
        "path_window_m": ahead,
        "crossing_main_overlap_steps": overlaps,
        "ego_collisions": ego_collisions,
        "km_driven": km,
        "steps": steps,
        "wall_s": time.perf_counter() - t0,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=50, help="held-out 400 m scenarios")
    parser.add_argument("--routes", type=int, default=0, help="12 km long routes (0: skip)")
    parser.add_argument("--driver", default="idm", help="'idm' (scripted) or 'constant'")
    parser.add_argument("--ahead", type=float, default=30.0, help="[m] path window in front of the ego")
    parser.add_argument("--seed-base", type=int, default=HELD_OUT_SEED_BASE, help="first scenario seed "
                        f"(held-out {HELD_OUT_SEED_BASE}; validation {VALIDATION_SEED_BASE})")
    parser.add_argument("--out", default=None, help="write the results as JSON here")
    args = parser.parse_args()
    seeds = held_out_seeds(args.episodes, base=args.seed_base)
    result = {"short": run(evaluation_config(), seeds, args.driver, args.ahead)}
    print(json.dumps(result["short"], indent=1))
    if args.routes:
        seeds = held_out_seeds(args.routes, base=args.seed_base)  # as `evaluate --long-route`
        result["long"] = run(evaluation_config(long_route=True), seeds, args.driver, args.ahead)
        print(json.dumps(result["long"], indent=1))
    if args.out:
        os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
        with open(args.out, "w") as f:
            json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
