"""How far a model's actions are from the rule-based driver's in the model's *own* states.

    python docs/results/scripts/driver_disagreement.py MODEL.zip [--episodes 20] [--seed-base 11000000] [--long-route] [--out FILE.json]

Replays the evaluation (deterministic policy, reference selection as ``evaluate``) and at every
step asks the scripted driver (``sb3_dsach.envs.scripted``, ``follow_reference=True``; it reads
the env's state and changes nothing) what it would do there. Reports the mean squared distance
``||mu(s) - a_driver(s)||^2`` (the behaviour-cloning loss of ``demonstration_weight``, here on the
learner's states, not the driver's), per action dimension, over all steps and over the 3 s
before each collision; and the share of those pre-crash steps where the driver brakes harder
(its ``a[0]`` more than 0.5 below the model's).
"""

import argparse
import json

import numpy as np

from sb3_dsach.envs.scripted import make_scripted_driver
from sb3_dsach.workflow.evaluation.rollout import rollout_episode
from sb3_dsach.workflow.evaluation.scenarios import evaluation_config, held_out_seeds, make_env
from sb3_dsach.workflow.models import load_model
from sb3_dsach.workflow.reference_selection import ReferenceSelector


def summarise(diff: np.ndarray) -> dict[str, float]:
    """Mean squared distance (sum over the action's dimensions) and per dimension, of rows ``mu - a_d``."""
    if len(diff) == 0:
        return {"steps": 0}
    sq = diff**2
    return {
        "steps": int(len(diff)),
        "mean_sq_distance": float(sq.sum(axis=1).mean()),
        "mean_sq_a0": float(sq[:, 0].mean()),
        "mean_sq_a1": float(sq[:, 1].mean()),
        "share_driver_brakes_harder": float(np.mean(diff[:, 0] > 0.5)),
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("model")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed-base", type=int, default=11_000_000)
    parser.add_argument("--long-route", action="store_true")
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    model = load_model(args.model)
    env = make_env("multilane-v0", evaluation_config(long_route=args.long_route), agent=model)
    driver = make_scripted_driver("idm", env, follow_reference=True)
    selector = ReferenceSelector(model, 10, 0.01, None)
    diffs: list[np.ndarray] = []
    episode_diffs: list[np.ndarray] = []

    def agent(obs):
        mu, _ = model.predict(obs, deterministic=True)
        a_d = np.asarray(driver(obs), dtype=np.float64)
        episode_diffs.append(np.asarray(mu, dtype=np.float64).reshape(-1) - a_d)
        return mu

    before_crash: list[np.ndarray] = []
    for i, seed in enumerate(held_out_seeds(args.episodes, args.seed_base)):
        episode_diffs.clear()
        records = rollout_episode(env, agent, seed, episode=i, selector=selector)
        d = np.asarray(episode_diffs).reshape(-1, 2)
        diffs.append(d)
        if records[-1]["crashed"]:
            before_crash.append(d[-30:])
    out = {
        "model": args.model,
        "episodes": args.episodes,
        "seed_base": args.seed_base,
        "long_route": args.long_route,
        "collisions": len(before_crash),
        "all_steps": summarise(np.concatenate(diffs)),
        "3s_before_collisions": summarise(np.concatenate(before_crash) if before_crash else np.zeros((0, 2))),
    }
    text = json.dumps(out, indent=2)
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    main()
