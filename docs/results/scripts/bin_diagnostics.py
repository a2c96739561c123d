"""Bin means of a run's logged training values (progress CSV), one table for several arms.

    python docs/results/scripts/bin_diagnostics.py ARM=RUN/progress.csv [ARM=...] [--bin 100000] [--out CSV]

Rows are (arm, bin start in env steps, bin means of KEYS); the fine-tunes' binned diagnostics in
docs/results/finetune_safe_gap*/training_diagnostics_binned.csv come from it.
"""

import argparse
import csv
import sys

import numpy as np

KEYS = [
    "rollout/ep_rew_mean",
    "rollout/ep_len_mean",
    "train/q_cost",
    "train/cost_over_budget",
    "train/q_reward",
    "train/grad_cosine",
]


def bin_means(rows: list[dict[str, str]], width: int, keys: list[str] = KEYS) -> list[dict[str, float]]:
    """Means of ``keys`` over the rows whose ``time/total_timesteps`` fall in each ``width`` bin (empty cells skipped)."""
    if width <= 0:
        raise ValueError(f"--bin must be > 0, got {width}")
    groups: dict[int, list[dict[str, str]]] = {}
    for row in rows:
        step = row.get("time/total_timesteps", "")
        if step:
            groups.setdefault(int(float(step)) // width * width, []).append(row)
    out = []
    for start in sorted(groups):
        record = {"bin": float(start)}
        for key in keys:
            values = [float(r[key]) for r in groups[start] if r.get(key, "") not in ("", "nan")]
            record[key] = round(float(np.mean(values)), 4) if values else float("nan")
        out.append(record)
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("arms", nargs="+", help="ARM=PROGRESS_CSV")
    parser.add_argument("--bin", type=int, default=100_000)
    parser.add_argument("--out")
    args = parser.parse_args()
    table = []
    for spec in args.arms:
        if "=" not in spec:
            parser.error(f"arm {spec!r} is not ARM=PROGRESS_CSV")
        arm, path = spec.split("=", 1)
        with open(path, newline="") as handle:
            rows = list(csv.DictReader(handle))
        table += [{"arm": arm, **record} for record in bin_means(rows, args.bin)]
    handle = open(args.out, "w", newline="") if args.out else sys.stdout
    writer = csv.DictWriter(handle, fieldnames=["arm", "bin", *KEYS], lineterminator="\n")
    writer.writeheader()
    writer.writerows(table)
    if args.out:
        handle.close()


if __name__ == "__main__":
    main()
