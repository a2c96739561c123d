"""Before the ego leaves the road: is it over its cost budget, and what do the critics say about steering?

    python docs/results/scripts/preexit_critics.py MODEL.zip --seeds S [S ...] [--long-route] [--window 60] [--out FILE.json]

Replays the evaluation episodes of the given scenario seeds (deterministic policy, reference
selection as ``evaluate``: the same episodes as its steps.csv, whose ``seed`` column names
them). For the ``--window`` steps before an out-of-area end, and for every 25th earlier step
(baseline), it scores on the observation the policy saw, at the policy's action:

* ``Q_c`` against the model's budget (``model.cost_threshold()``): the share of states over it,
  where ``cost_gradient_scope='state'`` drops the reward's action gradient;
* the steering parts of the two action gradients, ``dQ_r/da1`` and ``dQ_c/da1``, as shares of
  their rows' lengths (how much each critic has to say about steering), their sizes, and the
  share of states where the two steer the same way (``+dQ_r/da1`` against ``-dQ_c/da1``);
* the policy's own steering action ``a[1]`` and the mean sign of the reward's steering wish.

Prints one JSON summary (per episode: its end, and the two groups of states).
"""

import argparse
import json

import numpy as np
import torch as th
from policy_trace import recorded_episodes

from sb3_dsach.workflow.evaluation.scenarios import evaluation_config, make_env
from sb3_dsach.workflow.models import load_model


def score(model, obs: np.ndarray, actions: np.ndarray) -> dict[str, np.ndarray]:
    """Per state: Q_c, and the steering share of dQ_r/da and of dQ_c/da at the policy's action."""
    policy = model.policy
    o = th.as_tensor(obs, dtype=th.float32, device=policy.device)
    a_r = th.as_tensor(actions, dtype=th.float32, device=policy.device).requires_grad_(True)
    d_r = th.autograd.grad(policy.reward_value(o, a_r).sum(), a_r)[0]
    a_c = a_r.detach().clone().requires_grad_(True)
    q_c = policy.cost_value(o, a_c)
    d_c = th.autograd.grad(q_c.sum(), a_c)[0]

    def steering_share(d: th.Tensor) -> np.ndarray:
        return (d[:, 1].abs() / d.norm(dim=1).clamp_min(1e-30)).cpu().numpy()

    return {
        "q_c": q_c.detach().cpu().numpy(),
        "steer_share_r": steering_share(d_r),
        "steer_share_c": steering_share(d_c),
        "d_r1": d_r[:, 1].cpu().numpy(),
        "d_c1": d_c[:, 1].cpu().numpy(),
        "a1": actions[:, 1],
    }


def summarise(s: dict[str, np.ndarray], threshold: float) -> dict[str, float]:
    return {
        "states": int(len(s["q_c"])),
        "over_budget_share": float(np.mean(s["q_c"] > threshold)),
        "median_q_c_over_threshold": float(np.median(s["q_c"]) / threshold),
        "median_steer_share_r": float(np.median(s["steer_share_r"])),
        "median_steer_share_c": float(np.median(s["steer_share_c"])),
        "median_abs_dQr_da1": float(np.median(np.abs(s["d_r1"]))),
        "median_abs_dQc_da1": float(np.median(np.abs(s["d_c1"]))),
        # the reward wants +dQ_r/da1, the cost -dQ_c/da1: the share where they steer the same way
        "steer_agree_share": float(np.mean(np.sign(s["d_r1"]) == -np.sign(s["d_c1"]))),
        "mean_policy_a1": float(np.mean(s["a1"])),
        "reward_steer_sign_mean": float(np.mean(np.sign(s["d_r1"]))),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model")
    parser.add_argument(
        "--seeds", type=int, nargs="+", required=True, help="scenario seeds (steps.csv 'seed')"
    )
    parser.add_argument(
        "--window", type=int, default=60, help="steps before an out-of-area end that are scored"
    )
    parser.add_argument("--long-route", action="store_true", help="the 12 km routes of evaluate --long-route")
    parser.add_argument("--out", default=None, help="write the summary here (JSON)")
    args = parser.parse_args()
    model = load_model(args.model)
    threshold = model.cost_threshold()
    if threshold is None or not np.isfinite(threshold):
        raise SystemExit(
            f"preexit_critics: the model has no finite cost budget (cost_threshold {threshold!r})"
        )
    env = make_env("multilane-v0", evaluation_config(long_route=args.long_route), agent=model)
    summary: dict[str, object] = {
        "model": args.model,
        "long_route": args.long_route,
        "cost_budget": model.cost_budget,
        "cost_gradient_scope": getattr(model, "cost_gradient_scope", "batch"),
        "episodes": [],
    }
    for seed, (records, seen) in zip(args.seeds, recorded_episodes(model, env, args.seeds)):
        last = records[-1]
        end = "collision" if last["crashed"] else "out_of_area" if last["out_of_area"] else "other"
        obs = np.stack([o for o, _ in seen])
        act = np.stack([a for _, a in seen])
        n = len(seen)
        s = score(model, obs, act)
        window = np.arange(n) >= n - args.window if end == "out_of_area" else np.zeros(n, bool)
        base = (np.arange(n) % 25 == 0) & (np.arange(n) < n - args.window)
        row: dict[str, object] = {"seed": seed, "end": end, "steps": n}
        if window.any():
            row["before_exit"] = summarise({k: v[window] for k, v in s.items()}, threshold)
        row["baseline"] = summarise({k: v[base] for k, v in s.items()}, threshold)
        summary["episodes"].append(row)  # type: ignore[union-attr]
        print(json.dumps(row), flush=True)
    if args.out:
        with open(args.out, "w") as f:
            f.write(json.dumps(summary, indent=1) + "\n")


if __name__ == "__main__":
    main()
