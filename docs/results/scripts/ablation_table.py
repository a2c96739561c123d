"""The short ablation's table for docs/results.md from its run folders.

    python docs/results/scripts/ablation_table.py RUNS_DIR [--copy DEST]

RUNS_DIR holds one folder per run named ARM_sSEED (docs/results/ablation_3e5/run.sh), each with
its model, eval_curve.csv, progress.csv, ``critic.json`` (``critic-accuracy`` on 10 validation
scenarios) and, after the final evaluation, ``val50/metrics.json``
(``python -m sb3_dsach evaluate RUN/model.zip --seed-base 11000000 --episodes 50 --out RUN/val50``:
50 validation scenarios, not the held-out ones). ``--copy`` copies the small files of each run
(config.yml, eval_curve.csv, val50/metrics.json) to DEST/ARM_sSEED/.
"""

import argparse
import csv
import json
import shutil
from pathlib import Path

LOGGED = ("train/cost_over_budget", "train/grad_cosine")


def last_logged(progress: Path) -> dict:
    rows = list(csv.DictReader(progress.open()))
    out = {}
    for key in LOGGED:
        values = [row[key] for row in rows if row.get(key)]
        out[key] = float(values[-1]) if values else None
    return out


def accuracy(critics: dict, side: str) -> str:
    c = critics.get(side)
    return "-" if not c else f"{c['mean_predicted']:.0f} / {c['mean_target']:.0f}"


def fmt(value, digits=2):
    return "-" if value is None else f"{value:.{digits}f}"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("runs", type=Path)
    parser.add_argument("--copy", type=Path, default=None)
    args = parser.parse_args()
    print(
        "| arm | seed | arrival | collision | time-out | speed [m/s] | cost/step "
        "| Q_r / Monte-Carlo | Q_c / Monte-Carlo | over budget | cos(g_r, g_c) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for run in sorted(p for p in args.runs.iterdir() if p.is_dir() and (p / "val50" / "metrics.json").exists()):
        arm, _, seed = run.name.rpartition("_s")
        m = json.loads((run / "val50" / "metrics.json").read_text())
        logs = last_logged(run / "progress.csv")
        critics = json.loads((run / "critic.json").read_text()) if (run / "critic.json").exists() else {}
        print(
            f"| {arm} | {seed} | {m['arrival_rate']:.2f} | {m['collision_rate']:.2f} | {m['timeout_rate']:.2f} "
            f"| {m['mean_speed']:.1f} | {m['mean_cost_per_step']:.3f} | {accuracy(critics, 'reward')} | {accuracy(critics, 'cost')} "
            f"| {fmt(logs['train/cost_over_budget'])} | {fmt(logs['train/grad_cosine'])} |"
        )
        if args.copy is not None:
            dest = args.copy / run.name
            dest.mkdir(parents=True, exist_ok=True)
            for name in ("config.yml", "eval_curve.csv"):
                shutil.copy(run / name, dest / name)
            shutil.copy(run / "val50" / "metrics.json", dest / "val50_metrics.json")
            if (run / "critic.json").exists():
                shutil.copy(run / "critic.json", dest / "critic.json")


if __name__ == "__main__":
    main()
