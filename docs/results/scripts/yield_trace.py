"""The junction cost ``c_yield`` along one evaluation episode, and what the policy did meanwhile.

    python docs/results/scripts/yield_trace.py MODEL.zip SEED [--long-route] [--rho-yd 30] [--s-yd 0] [--last 60]

Drives the model deterministically (without reference selection, as the traces of the earlier
sections) on the scenario ``SEED`` of ``evaluation_config`` with ``cost_weights.rho_yd`` (and ``s_yd``, the term's form) set, which
changes the cost only, not the episode. Prints one JSON line with the episode's end, its steps,
``c_yield`` per step and the share of steps where it is above 0; when the episode ends in a
collision, also when the term first charged in the last ``--last`` steps (seconds before the end)
and one line per step of those: step, speed [m/s], c_yield, a_x [m/s^2].
"""

from __future__ import annotations

import argparse
import json
import math

import torch as th

from sb3_dsach.workflow.evaluation.scenarios import evaluation_config, make_env
from sb3_dsach.workflow.models import load_model


def trace(model, seed: int, long_route: bool, rho_yd: float, s_yd: float = 0.0) -> list[dict]:
    """Per step of the episode: step, speed, c_yield, a_x, event."""
    cfg = evaluation_config(long_route=long_route, overrides={"cost_weights": {"rho_yd": rho_yd, "s_yd": s_yd}})
    env = make_env("multilane-v0", cfg, agent=model)
    obs, _ = env.reset(seed=seed)
    rows = []
    while True:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        rows.append({
            "step": len(rows) + 1, "speed": round(info["speed"], 2), "c_yield": round(info["cost_terms"]["c_yield"], 2),
            "a_x": round(info["a_x"], 2), "event": info["event"],
        })  # fmt: skip
        if terminated or truncated:
            return rows


def summary(rows: list[dict], last: int, dt: float = 0.1) -> dict:
    """The episode's end and c_yield per step; for a collision, when the term charged in the last steps."""
    n = len(rows)
    out = {
        "end": rows[-1]["event"],
        "steps": n,
        "c_yield_per_step": round(sum(r["c_yield"] for r in rows) / n, 3),
        "share_charged": round(sum(r["c_yield"] > 0 for r in rows) / n, 4),
    }
    if out["end"] == "collision":
        window = rows[-last:]
        charged = [r["step"] for r in window if r["c_yield"] > 0]
        out["charged_from_s_before"] = round((n - charged[0]) * dt, 1) if charged else None
        out["charged_until_s_before"] = round((n - charged[-1]) * dt, 1) if charged else None
        out["min_a_x_in_window"] = min(r["a_x"] for r in window)
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("model")
    parser.add_argument("seed", type=int)
    parser.add_argument("--long-route", action="store_true")
    parser.add_argument("--rho-yd", type=float, default=30.0)
    parser.add_argument("--s-yd", type=float, default=0.0)
    parser.add_argument("--last", type=int, default=60)
    args = parser.parse_args()
    if not (math.isfinite(args.rho_yd) and args.rho_yd > 0.0):
        raise SystemExit(f"--rho-yd must be a finite number > 0, got {args.rho_yd}")
    if not (math.isfinite(args.s_yd) and args.s_yd >= 0.0):
        raise SystemExit(f"--s-yd must be a finite number >= 0, got {args.s_yd}")
    th.set_num_threads(1)
    rows = trace(load_model(args.model, device="cpu"), args.seed, args.long_route, args.rho_yd, args.s_yd)
    res = summary(rows, args.last)
    print(json.dumps(res))
    if res["end"] == "collision":
        for r in rows[-args.last :]:
            print(json.dumps(r))


if __name__ == "__main__":
    main()
