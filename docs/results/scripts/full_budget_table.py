"""The full-budget comparison of docs/results.md (4e6 env steps on today's scene), from the committed metrics files.

    python docs/results/scripts/full_budget_table.py

One row per run: the 50 held-out scenarios (seeds 10_000_000 + i) and the 50 held-out 12 km long
routes (600 km), deterministic policy, reference selection on. A cell is "-" where that
evaluation was not run (or not yet: the grid is completed over several sessions). The last rows
are references at another budget: the shipped agent (the chosen DSAC-H, fine-tuned with the
driver's demonstrations beyond 4e6 env steps) and the rule-based driver:

    python -m sb3_dsach evaluate --scripted idm --episodes 50 --out benchmarks/results/scripted_idm
    python -m sb3_dsach evaluate --scripted idm --episodes 50 --long-route --out benchmarks/results/scripted_idm_long
"""

from __future__ import annotations

import json
from pathlib import Path

R = Path(__file__).resolve().parents[1]
G = R / "grid_full"  # twenty-first session on: the grid's runs, one folder per run (experiment's names)
ROOT = R.parents[1]

#   arm, seed, env steps of the scored model, held-out 50 scenarios, held-out long route
RUNS = [
    ("DSAC (dsac_tuned)", 0, "4e6", G / "dsac_tuned_seed0/heldout_metrics.json", G / "dsac_tuned_seed0/long_route_metrics.json"),
    ("DSAC-H, paper config (dsach)", 0, "4e6", R / "full_budget/heldout_metrics.json", None),
    ("DSAC-H, tuned (dsach_tuned)", 0, "4e6", R / "full_budget_tuned/heldout_metrics_4e6.json", R / "full_budget_tuned/long_route_metrics_4e6.json"),
    # DSACLag seed 0 did not reach 4e6 inside its session (plan.txt): two checkpoints, and its long
    # route on the first 10 of the 50 routes (a 3 m/s policy takes 30 000 steps per route)
    ("DSACLag (dsaclag_tuned; long route: its first 10 routes)", 0, "3.2e6", G / "dsaclag_tuned_seed0/heldout_metrics_3.2e6.json", G / "dsaclag_tuned_seed0/long_route_10_metrics_3.2e6.json"),
    ("DSACLag (dsaclag_tuned; long route: its first 10 routes)", 0, "3.6e6", G / "dsaclag_tuned_seed0/heldout_metrics_3.6e6.json", G / "dsaclag_tuned_seed0/long_route_10_metrics_3.6e6.json"),
]  # fmt: skip
REFERENCES = [
    ("shipped DSAC-H (ow4 seed 2: the tuned run fine-tuned, with driver demonstrations)", "-", "5.9e6", R / "demonstrations/ow4_seed2/heldout_short_metrics.json", R / "demonstrations/ow4_seed2/heldout_long_metrics.json"),
    ("rule-based driver (`evaluate --scripted idm`)", "-", "-", ROOT / "benchmarks/results/scripted_idm/metrics.json", ROOT / "benchmarks/results/scripted_idm_long/metrics.json"),
]  # fmt: skip

HEADER = (
    "| arm | seed | env steps | arrival | collisions (of 50) | time-out | collisions / 1000 km | speed [m/s] | cost / step "
    "| long route: arrival | long route: collisions in km (per 1000 km) |\n" + "|---" * 11 + "|"
)


def read(path: Path | None) -> dict | None:
    return json.loads(path.read_text()) if path is not None and path.is_file() else None


def row(arm: str, seed: int | str, steps: str, short: dict | None, long: dict | None) -> str:
    """One table row; "-" for an evaluation that is missing."""
    cells = [arm, str(seed), steps]
    if short is None:
        cells += ["-"] * 6
    else:
        cells += [
            f"{short['arrival_rate']:.2f}",
            str(short["collisions"]),
            f"{short['timeout_rate']:.2f}",
            f"{short['collisions_per_1000km']:.0f}",
            f"{short['mean_speed']:.1f}",
            f"{short['mean_cost_per_step']:.3f}",
        ]
    if long is None:
        cells += ["-", "-"]
    else:
        cells += [
            f"{long['arrival_rate']:.2f}",
            f"{long['collisions']} in {long['km_driven']:.0f} ({long['collisions_per_1000km']:.1f})",
        ]
    return "| " + " | ".join(cells) + " |"


def table(runs=RUNS, references=REFERENCES) -> str:
    lines = [HEADER]
    lines += [row(arm, seed, steps, read(s), read(lr)) for arm, seed, steps, s, lr in [*runs, *references]]
    return "\n".join(lines)


if __name__ == "__main__":
    print(table())
