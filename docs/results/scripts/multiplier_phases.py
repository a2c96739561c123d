"""DSACLag's Lagrange multiplier against its logged episode cost, in two phases of a run.

For each run (one per seed; a resumed run's ``progress.csv`` files joined in order): in the first ``early`` env steps, the mean logged
``train/episode_cost`` and the multiplier at the end of them; from ``late`` env steps on, the mean
logged episode cost, the share of those logged values below the cost limit, and the multiplier at
the start and the end. Only rows that log both an episode cost and the step count are read (SB3
logs a subsample of the multiplier updates)."""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

STEPS, COST, LAMBDA = "time/total_timesteps", "train/episode_cost", "train/lagrange_multiplier"


def read_progress(path: Path) -> list[tuple[float, float, float]]:
    """(env steps, logged episode cost, multiplier) of every row that logs an episode cost."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if rows and (COST not in rows[0] or LAMBDA not in rows[0]):
        raise ValueError(f"{path}: no {COST!r} / {LAMBDA!r} columns (not a DSACLag progress.csv)")
    return [(float(r[STEPS]), float(r[COST]), float(r[LAMBDA])) for r in rows if r.get(COST) and r.get(STEPS)]


def phases(log: list[tuple[float, float, float]], early: float, late: float, cost_limit: float) -> dict:
    """The two phases' summary (module docstring) of one run's ``read_progress`` rows."""
    first = [(c, lam) for t, c, lam in log if t < early]
    last = [(c, lam) for t, c, lam in log if t >= late]
    if not first or not last:
        raise ValueError(f"no logged episode cost before {early:g} or from {late:g} env steps on")
    return {
        "early_cost": sum(c for c, _ in first) / len(first),
        "early_lambda_end": first[-1][1],
        "late_cost": sum(c for c, _ in last) / len(last),
        "late_share_below": sum(c < cost_limit for c, _ in last) / len(last),
        "late_lambda": (last[0][1], last[-1][1]),
    }


def table(runs: dict[str, list[Path]], early: float, late: float, cost_limit: float) -> str:
    lines = [
        f"| seed | first {early / 1e6:g}e6 steps: logged episode cost (limit {cost_limit:g}) | multiplier after them "
        f"| from {late / 1e6:g}e6 steps on: logged episode cost (share below {cost_limit:g}) | multiplier |",
        "|---" * 5 + "|",
    ]
    for seed, paths in runs.items():
        p = phases([row for path in paths for row in read_progress(path)], early, late, cost_limit)
        lines.append(
            f"| {seed} | {p['early_cost']:.0f} | {p['early_lambda_end']:.0f} | {p['late_cost']:.0f} "
            f"({100 * p['late_share_below']:.0f} %) | {p['late_lambda'][0]:.0f} -> {p['late_lambda'][1]:.0f} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--run", nargs="+", action="append", required=True, metavar=("SEED", "PROGRESS_CSV"),
        help="a seed's label and its DSACLag progress.csv files, in order (a resumed run has two)",
    )
    parser.add_argument("--early", type=float, default=3e5, help="end of the first phase [env steps]")
    parser.add_argument("--late", type=float, default=2.4e6, help="start of the last phase [env steps]")
    parser.add_argument("--cost-limit", type=float, default=25.0, help="the run's cost_limit")
    args = parser.parse_args()
    if any(len(run) < 2 for run in args.run):
        parser.error(f"--run needs a seed label and at least one progress.csv, got {[r for r in args.run if len(r) < 2]}")
    try:
        print(table({run[0]: [Path(p) for p in run[1:]] for run in args.run}, args.early, args.late, args.cost_limit))
    except (OSError, ValueError) as e:
        parser.error(str(e))
