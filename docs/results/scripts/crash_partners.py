"""What each collision of a model hits: the other vehicle's kind and where it was.

    python docs/results/scripts/crash_partners.py MODEL.zip [--episodes 50] [--seed-base 11000000] [--long-route]

Replays the evaluation (deterministic policy, reference selection as ``evaluate``; the same
episodes as its steps.csv) and, at each crash, takes the traffic vehicle that the collision
test overlaps (``Traffic.vehicles``, ``rewards.rectangles_overlap``): its kind (same direction,
oncoming, crossing), its position in the ego's frame (ahead / behind / beside), its speed
against the ego's, and whether it was changing lanes (heading off the road axis); and the mean
``c_safe_gap`` (docs/environment.md, scored with ``rho_sg`` 5, which does not change the
episodes) over the 3 s before the crash: a gap too short to stop in. Prints one JSON line per
crash and a summary.
"""

import argparse
import json
import math
from collections import Counter

import numpy as np
from cost_trace import CostTermTrace

from sb3_dsach.envs.rewards import rectangles_overlap
from sb3_dsach.workflow.evaluation.rollout import rollout_episode
from sb3_dsach.workflow.evaluation.scenarios import evaluation_config, held_out_seeds, make_env
from sb3_dsach.workflow.models import load_model
from sb3_dsach.workflow.reference_selection import ReferenceSelector


def partner(env) -> dict:
    u = env.unwrapped
    x, y, phi, speed = u.state[0], u.state[1], u.state[2], u.state[3]
    xs, ys, hs, vs, ls, ws, direction, _ = u.traffic.vehicles(kinds_for_ego_x=x)
    c, s = math.cos(phi), math.sin(phi)
    dx, dy = xs - x, ys - y
    x_e, y_e = dx * c + dy * s, -dx * s + dy * c
    # the vehicle the collision test hit (the nearest of them); the nearest one if none overlaps
    hit = rectangles_overlap(x_e, y_e, hs - phi, ls, ws, u.config["ego_length"], u.config["ego_width"])
    d2 = np.where(hit, 0.0, 1e9) + x_e * x_e + y_e * y_e
    k = int(np.argmin(d2))
    kind = "same direction" if direction[k] > 0 else ("oncoming" if direction[k] < 0 else "crossing")
    heading = float(hs[k]) if direction[k] > 0 else None
    if kind == "crossing":
        where = "crossing"
    elif abs(y_e[k]) < 1.5:
        where = "ahead" if x_e[k] > 0 else "behind"
    else:
        where = "beside"
    return {
        "kind": kind,
        "where": where,
        "x_e": float(x_e[k]),
        "y_e": float(y_e[k]),
        "partner_speed": float(vs[k]),
        "ego_speed": float(speed),
        "partner_changing_lane": heading is not None and abs(heading) > 0.02,
        "overlap_found": bool(hit[k]),
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("model")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed-base", type=int, default=11_000_000)
    parser.add_argument("--long-route", action="store_true", help="the 12 km routes of evaluate --long-route")
    args = parser.parse_args()
    model = load_model(args.model)
    # c_safe_gap on (it does not change the dynamics): was the ego tailgating before the crash?
    config = evaluation_config(long_route=args.long_route, overrides={"cost_weights": {"rho_sg": 5.0}})
    # the crash step and the 29 steps before it (the committed crash_partners files' window)
    env = CostTermTrace(make_env("multilane-v0", config, agent=model), "c_safe_gap", window=30)
    selector = ReferenceSelector(model, 10, 0.01, None)
    crashes = []

    def on_step(record):
        if record["crashed"]:
            crashes.append({"seed": record["seed"], "x": record["x"], **partner(env)})
            before = list(env.values)[:-1]  # the last 2.9 s before the crash step
            crashes[-1]["safe_gap_cost_3s_before"] = float(sum(before) / max(len(before), 1))
            print(json.dumps(crashes[-1]))

    for episode, seed in enumerate(held_out_seeds(args.episodes, args.seed_base)):
        env.values.clear()
        rollout_episode(env, model, seed, episode, selector, None, on_step)
    summary = Counter((c["kind"], c["where"], c["partner_changing_lane"]) for c in crashes)
    tailgating = sum(c["safe_gap_cost_3s_before"] > 0.5 for c in crashes)
    print(json.dumps({
        "crashes": len(crashes),
        "by (kind, where, partner changing lane)": {str(k): v for k, v in summary.items()},
        "mean c_safe_gap > 0.5 in the 3 s before": tailgating,
    }))  # fmt: skip


if __name__ == "__main__":
    main()
