"""How often a driver keeps too short a gap: the optional ``c_safe_gap`` cost it would pay.

    python docs/results/scripts/safe_gap_paid.py MODEL.zip|idm [--episodes 20] [--seed-base 11000000] [--long-route] [--out FILE.json]

Replays the evaluation (deterministic policy, reference selection as ``evaluate``; ``idm`` is the
scripted driver) on scenes with ``c_safe_gap`` on (``rho_sg`` 5; docs/environment.md). The term
does not change the dynamics, so the episodes are those of ``evaluate``. Reports the mean
``c_safe_gap`` per step, the share of steps in which it is > 0 (a gap shorter than the one the
ego needs to stop behind a leader braking at 4 m/s^2) and > 1, and the collisions.
"""

import argparse
import json

import numpy as np
from cost_trace import CostTermTrace

from sb3_dsach.workflow.evaluation.rollout import rollout_episode
from sb3_dsach.workflow.evaluation.scenarios import evaluation_config, held_out_seeds, make_env
from sb3_dsach.workflow.reference_selection import ReferenceSelector


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("model", help="a saved model (.zip) or 'idm' (the scripted driver)")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed-base", type=int, default=11_000_000)
    parser.add_argument("--long-route", action="store_true", help="the 12 km routes of evaluate --long-route")
    parser.add_argument("--out", default=None, help="write the summary here (JSON)")
    args = parser.parse_args()
    config = evaluation_config(long_route=args.long_route, overrides={"cost_weights": {"rho_sg": 5.0}})
    if args.model == "idm":
        from sb3_dsach.envs.scripted import make_scripted_driver

        env = CostTermTrace(make_env("multilane-v0", config), "c_safe_gap")
        agent, selector = make_scripted_driver("idm", env), None
    else:
        from sb3_dsach.workflow.models import load_model

        agent = load_model(args.model)
        env = CostTermTrace(make_env("multilane-v0", config, agent=agent), "c_safe_gap")
        selector = ReferenceSelector(agent, 10, 0.01, None)
    collisions = 0
    for episode, seed in enumerate(held_out_seeds(args.episodes, args.seed_base)):
        collisions += bool(rollout_episode(env, agent, seed, episode, selector)[-1]["crashed"])
    v = np.asarray(env.values)
    summary = {
        "model": args.model,
        "episodes": args.episodes,
        "seed_base": args.seed_base,
        "long_route": args.long_route,
        "steps": int(v.size),
        "mean_c_safe_gap_per_step": float(v.mean()),
        "share_of_steps_above_0": float((v > 0).mean()),
        "share_of_steps_above_1": float((v > 1).mean()),
        "collisions": collisions,
    }
    print(json.dumps(summary))
    if args.out:
        with open(args.out, "w") as f:
            json.dump(summary, f, indent=2)


if __name__ == "__main__":
    main()
