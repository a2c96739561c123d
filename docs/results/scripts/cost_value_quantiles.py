"""Where a cost budget would cut: the quantiles of a DSAC-H model's ``Q_c(s, pi(s))`` in driving.

    python docs/results/scripts/cost_value_quantiles.py MODEL.zip [--episodes 10] [--seed-base 11000000]
        [--budgets 0.1 0.3 0.5 0.6 0.7 0.8 1.0]

Replays the evaluation (deterministic policy, reference selection as ``evaluate``; the same
episodes as its steps.csv), scores every step's (observation, action) with the model's cost
critic (``policy.cost_value``: the cost twins as the algorithm takes them, in the critic's
units, which are those of ``cost_budget`` when the model normalises its cost) and prints the
quantiles and, for each budget, the fraction of states over it: the states whose cost gradient
the actor's hinge ``max(Q_c - budget, 0)`` keeps.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch as th
from policy_trace import recorded_episodes

from sb3_dsach.workflow.evaluation.scenarios import evaluation_config, held_out_seeds, make_env
from sb3_dsach.workflow.models import load_model

QUANTILES = (0.1, 0.25, 0.5, 0.75, 0.9, 0.95, 0.99)


def budget_table(q_c: np.ndarray, budgets) -> dict[str, object]:
    """Quantiles of ``q_c`` and the fraction of its entries above each budget."""
    q_c = np.asarray(q_c, dtype=np.float64).reshape(-1)
    if q_c.size == 0:
        raise ValueError("need at least one Q_c value, got none")
    return {
        "states": int(q_c.size),
        "quantiles": {f"{p:g}": float(np.quantile(q_c, p)) for p in QUANTILES},
        "over_budget": {f"{b:g}": float(np.mean(q_c > b)) for b in budgets},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--seed-base", type=int, default=11_000_000)
    parser.add_argument("--budgets", type=float, nargs="+", default=[0.1, 0.3, 0.5, 0.6, 0.7, 0.8, 1.0])
    args = parser.parse_args()
    model = load_model(args.model)
    if not hasattr(model.policy, "cost_value"):
        raise SystemExit(
            f"cost_value_quantiles.py: {args.model} has no cost critic (a {type(model).__name__})"
        )
    env = make_env("multilane-v0", evaluation_config(), agent=model)
    seeds = held_out_seeds(args.episodes, args.seed_base)
    seen = [pair for _, pairs in recorded_episodes(model, env, seeds) for pair in pairs]
    obs = th.as_tensor(np.stack([s[0] for s in seen]), device=model.policy.device)
    actions = th.as_tensor(np.stack([s[1] for s in seen]), device=model.policy.device)
    with th.no_grad():
        q_c = model.policy.cost_value(obs, actions).cpu().numpy()
    print(json.dumps({"model": args.model, "episodes": args.episodes, **budget_table(q_c, args.budgets)}))


if __name__ == "__main__":
    main()
