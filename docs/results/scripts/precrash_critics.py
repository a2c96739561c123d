"""Do the critics know that braking would have avoided the crash? Their action values before each collision.

    python docs/results/scripts/precrash_critics.py MODEL.zip [--episodes 50] [--seed-base 11000000] [--long-route] [--out FILE.json]
    python docs/results/scripts/precrash_critics.py MODEL.zip --seeds 11000011 11000014 --long-route --per-step

Replays the evaluation (deterministic policy, reference selection as ``evaluate``: the same
episodes as its steps.csv). For the ``--window`` (50, 5 s) steps before every collision, and for
a sample of ordinary steps of the same episodes (``--baseline-every``, steps at least
``--window`` steps away from any collision), it scores the critics on the observation the
policy saw, with the policy's steering and the longitudinal action (the increment of the
commanded acceleration, ``a[0]`` in ``[-1, 1]``) replaced by each value of a grid:

* ``Q_r(s, a)`` (min over the reward twins) and ``Q_c(s, a)`` (the cost twins as the
  algorithm takes them) for ``a[0]`` in {-1, -0.5, 0, 0.5, 1};
* which ``a[0]`` each critic prefers (max ``Q_r``, min ``Q_c``) and the policy's own ``a[0]``;
* the action gradients ``dQ_r/da0`` and ``dQ_c/da0`` at the policy's action (the directions
  the actor step follows in action space).

* for a DSACH model with a cost budget, the share of states whose ``Q_c`` at the policy's
  ``a[0]`` (its nearest grid value) is over ``model.cost_threshold()`` (``Qc_over_budget``).

A critic "says brake" at a state when its preferred ``a[0]`` is below the policy's and its
gradient points down (``dQ_r/da0 < 0`` or ``dQ_c/da0 > 0``). Prints a summary per time to
collision (1-10, 11-20, 21-30, 31-50 steps) and for the baseline states, and writes it as JSON.
``--seeds`` scores those scenarios instead of the first ``--episodes``; ``--per-step`` adds, per
crash, one row per step of its window (:func:`step_rows`).
"""

import argparse
import json

import numpy as np
import torch as th
from policy_trace import recorded_episodes

from sb3_dsach.workflow.evaluation.scenarios import evaluation_config, held_out_seeds, make_env
from sb3_dsach.workflow.models import load_model

GRID = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])
BANDS = {
    "ttc 1-10 steps": (1, 10),
    "ttc 11-20 steps": (11, 20),
    "ttc 21-30 steps": (21, 30),
    "ttc 31-50 steps": (31, 50),
}


def score(model, obs: np.ndarray, actions: np.ndarray) -> dict[str, np.ndarray]:
    """Critic values on the a0 grid and action gradients at the policy's actions, per state."""
    policy = model.policy
    has_cost = hasattr(policy, "cost_value")
    n, k = len(obs), len(GRID)
    o = th.as_tensor(obs, dtype=th.float32, device=policy.device)
    a = th.as_tensor(actions, dtype=th.float32, device=policy.device)
    with th.no_grad():
        grid_a = a.repeat_interleave(k, 0).clone()
        grid_a[:, 0] = th.as_tensor(np.tile(GRID, n), dtype=th.float32)
        grid_o = o.repeat_interleave(k, 0)
        q_r = policy.reward_value(grid_o, grid_a).reshape(n, k).cpu().numpy()
        q_c = policy.cost_value(grid_o, grid_a).reshape(n, k).cpu().numpy() if has_cost else None
    a_req = a.clone().requires_grad_(True)
    d_r = th.autograd.grad(policy.reward_value(o, a_req).sum(), a_req)[0][:, 0].cpu().numpy()
    out = {"q_r": q_r, "d_r": d_r, "a0": actions[:, 0]}
    if has_cost:
        a_req = a.clone().requires_grad_(True)
        out["q_c"] = q_c
        out["d_c"] = th.autograd.grad(policy.cost_value(o, a_req).sum(), a_req)[0][:, 0].cpu().numpy()
    return out


def summarise(s: dict[str, np.ndarray], threshold: float | None = None) -> dict[str, float]:
    a0 = s["a0"]
    best_r = GRID[np.argmax(s["q_r"], axis=1)]
    row = {
        "states": int(len(a0)),
        "policy_a0_mean": float(a0.mean()),
        "reward_prefers_a0_mean": float(best_r.mean()),
        "reward_says_brake": float(np.mean((best_r < a0) & (s["d_r"] < 0))),
        "Qr_mean": float(s["q_r"].mean()),
        "dQr_da0_mean": float(s["d_r"].mean()),
        "Qr_spread_mean": float(np.mean(s["q_r"].max(1) - s["q_r"].min(1))),
    }
    if "q_c" in s:
        best_c = GRID[np.argmin(s["q_c"], axis=1)]
        row.update(
            {
                "cost_prefers_a0_mean": float(best_c.mean()),
                "cost_says_brake": float(np.mean((best_c < a0) & (s["d_c"] > 0))),
                "dQc_da0_mean": float(s["d_c"].mean()),
                "Qc_mean": float(s["q_c"].mean()),
                "Qc_spread_mean": float(np.mean(s["q_c"].max(1) - s["q_c"].min(1))),
            }
        )
        if threshold is not None and np.isfinite(threshold):
            # Q_c at the policy's own a0 (the grid value nearest to it) against the cost budget
            own = s["q_c"][np.arange(len(a0)), np.abs(GRID[None, :] - a0[:, None]).argmin(1)]
            row["Qc_over_budget"] = float(np.mean(own > threshold))
    return row


def step_rows(s: dict[str, np.ndarray], records: list[dict], threshold: float | None) -> list[dict]:
    """One row per scored step of one crash, oldest first: steps to the crash, speed, the policy's
    a0, the a0 each critic prefers, the action gradients, and Q_c at the policy's a0 (over budget?)."""
    n = len(records)
    a0 = s["a0"]
    own = np.abs(GRID[None, :] - a0[:, None]).argmin(1)
    rows = []
    for t in range(n):
        row = {
            "ttc": n - t,
            "speed": round(float(records[t].get("speed", float("nan"))), 2),
            "a0": round(float(a0[t]), 2),
            "Qr_prefers": float(GRID[np.argmax(s["q_r"][t])]),
            "dQr_da0": round(float(s["d_r"][t]), 3),
        }
        if "q_c" in s:
            q_own = float(s["q_c"][t, own[t]])
            row.update({
                "Qc": round(q_own, 3),
                "Qc_prefers": float(GRID[np.argmin(s["q_c"][t])]),
                "Qc_spread": round(float(s["q_c"][t].max() - s["q_c"][t].min()), 3),
                "dQc_da0": round(float(s["d_c"][t]), 3),
            })  # fmt: skip
            if threshold is not None and np.isfinite(threshold):
                row["over_budget"] = bool(q_own > threshold)
        rows.append(row)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed-base", type=int, default=11_000_000)
    parser.add_argument("--window", type=int, default=50, help="steps before a collision that are scored")
    parser.add_argument(
        "--baseline-every", type=int, default=25, help="every k-th ordinary step is a baseline state"
    )
    parser.add_argument("--long-route", action="store_true", help="the 12 km routes of evaluate --long-route")
    parser.add_argument("--seeds", type=int, nargs="+", default=None, help="these scenario seeds instead of --episodes")
    parser.add_argument("--per-step", action="store_true", help="also list the last --window steps of each crash")
    parser.add_argument("--out", default=None, help="write the summary here (JSON)")
    args = parser.parse_args()
    model = load_model(args.model)
    threshold = model.cost_threshold() if hasattr(model, "cost_threshold") else None
    env = make_env("multilane-v0", evaluation_config(long_route=args.long_route), agent=model)
    crash_obs, crash_act, crash_ttc, base_obs, base_act = [], [], [], [], []
    crashes = 0
    seeds = args.seeds if args.seeds else held_out_seeds(args.episodes, args.seed_base)
    per_step: dict[str, list[dict]] = {}
    for seed, (records, seen) in zip(seeds, recorded_episodes(model, env, seeds)):
        n = len(seen)
        crashed = bool(records[-1]["crashed"])
        crashes += crashed
        if crashed and args.per_step:
            last = seen[-args.window :]
            s = score(model, np.stack([o for o, _ in last]), np.stack([a for _, a in last]))
            per_step[str(seed)] = step_rows(s, records[-len(last) :], threshold)
        first_window = n - args.window if crashed else n
        for t, (o, a) in enumerate(seen):
            if t >= first_window:
                crash_obs.append(o)
                crash_act.append(a)
                crash_ttc.append(n - t)  # the action at step t is followed by n - t steps to the crash
            elif t % args.baseline_every == 0 and t < n - args.window:
                base_obs.append(o)
                base_act.append(a)
    summary: dict[str, object] = {
        "model": args.model,
        "episodes": args.episodes,
        "long_route": args.long_route,
        "collisions": crashes,
    }
    if args.seeds:
        summary["seeds"] = list(args.seeds)
    if crash_obs:
        s = score(model, np.stack(crash_obs), np.stack(crash_act))
        ttc = np.array(crash_ttc)
        for band, (lo, hi) in BANDS.items():
            sel = (ttc >= lo) & (ttc <= hi)
            if sel.any():
                summary[band] = summarise({key: value[sel] for key, value in s.items()}, threshold)
    if base_obs:
        summary["baseline"] = summarise(score(model, np.stack(base_obs), np.stack(base_act)), threshold)
    if per_step:
        summary["per_step"] = per_step
    text = json.dumps(summary, indent=1)
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    main()
