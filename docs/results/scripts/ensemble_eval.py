"""A min-a0 ensemble of saved models on evaluation scenarios (a diagnostic, not a shipped option).

    python docs/results/scripts/ensemble_eval.py MODEL [MODEL ...] --out METRICS.json
        [--seed-base 11000000] [--episodes 50] [--long-route]

The ensemble drives with the first model's action, its first entry (multilane-v0: the change of
the longitudinal acceleration, a0) replaced by the least a0 of all members: it brakes where any
member brakes. Everything else (the reference selection by the critics, the observation) is the
first model's. It asks whether the members' mistakes are the same: if each member misses
different states, the ensemble's collisions are fewer than each member's on the same routes.
The metrics file is ``evaluate``'s, with ``members`` added.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np


def min_longitudinal(actions: list[np.ndarray]) -> np.ndarray:
    """The first member's actions with entry 0 replaced by the least entry 0 over the members."""
    stacked = np.stack([np.asarray(a, dtype=np.float64) for a in actions])
    if stacked.ndim < 2 or stacked.shape[-1] < 1:
        raise ValueError(f"actions must have at least one entry each, got shape {stacked.shape[1:]}")
    out = np.array(actions[0], copy=True)
    out[..., 0] = stacked[..., 0].min(axis=0)
    return out


class MinLongitudinalEnsemble:
    """The first model with ``predict`` returning :func:`min_longitudinal` of all members' actions."""

    def __init__(self, models: list[Any]) -> None:
        if not models:
            raise ValueError("the ensemble needs at least one model")
        self.model, self.members = models[0], list(models)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.__dict__["model"], name) if "model" in self.__dict__ else super().__getattribute__(name)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        actions = [m.predict(observation, state, episode_start, deterministic)[0] for m in self.members]
        return min_longitudinal(actions), state


def main() -> None:
    import torch as th

    from sb3_dsach.workflow.evaluation import evaluate_policy_scenarios, evaluation_config, held_out_seeds
    from sb3_dsach.workflow.models import load_model

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("models", nargs="+")
    p.add_argument("--seed-base", type=int, default=11_000_000)
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--long-route", action="store_true")
    p.add_argument("--out", required=True)
    a = p.parse_args()
    th.set_num_threads(1)
    agent = MinLongitudinalEnsemble([load_model(m) for m in a.models])
    start = time.time()
    result = evaluate_policy_scenarios(
        agent, seeds=held_out_seeds(a.episodes, a.seed_base), env_config=evaluation_config(a.long_route), progress=False
    )
    metrics = {**result.metrics, "members": a.models, "wall_time_s": round(time.time() - start, 1)}
    with open(a.out, "w") as f:
        json.dump(metrics, f, indent=1, default=float)
    crashed = [e["seed"] for e in metrics["per_episode"] if e["outcome"] == "collision"]
    print(f"arrival {metrics['arrival_rate']:.2f}, {len(crashed)} collisions in {metrics['km_driven']:.0f} km: {crashed}")


if __name__ == "__main__":
    main()
