"""Tables for docs/results.md from the grid folder (run after `python -m sb3_dsach experiment` finished)."""
import json
import os
import sys
from pathlib import Path

import pandas as pd
import torch

torch.set_num_threads(1)
OUT = Path(sys.argv[1] if len(sys.argv) > 1 else "/work/experiments/grid_1M")
names = [f"{a}_seed{s}" for s in (0, 1) for a in ("dsac", "dsach", "dsaclag")]
names = [n for n in names if (OUT / "runs" / n / "model.zip").exists()]
print("## wall times")
for n in names:
    run = OUT / "runs" / n
    curve = pd.read_csv(run / "eval_curve.csv")
    t0 = os.path.getmtime(run / "config.yml"); t1 = os.path.getmtime(run / "model.zip")
    print(f"| {n} | {int(curve.timesteps.iloc[-1])} | {(t1 - t0) / 60:.0f} min |")
print("## critic accuracy")
for n in names:
    f = OUT / "critic" / f"{n}.json"
    if f.exists():
        a = json.loads(f.read_text())
        r, c = a["reward"], a.get("cost")
        line = f"| {n} | {r['mean_predicted']:.0f} | {r['mean_target']:.0f} | {r['correlation']:.2f} |"
        line += f" {c['mean_predicted']:.1f} | {c['mean_target']:.1f} | {c['correlation']:.2f} |" if c else " - | - | - |"
        print(line)
print("## gradient balance (final models, visited states of 10 held-out scenarios)")
from sb3_dsach.workflow.critic_accuracy import critic_accuracy
from sb3_dsach.workflow.evaluation import held_out_seeds
from sb3_dsach.workflow.models import load_model

for n in names:
    algo = n.split("_seed")[0]
    if algo == "dsac":
        continue
    f = OUT / "critic" / f"{n}_gradients.json"
    if not f.exists():
        model = load_model(OUT / "runs" / n / "model.zip", algo)
        torch.manual_seed(0)
        acc = critic_accuracy(model, held_out_seeds(5), gradients=True)
        f.write_text(json.dumps(acc["gradients"], indent=1))
    g = json.loads(f.read_text())
    print(f"| {n} | {g['norm_r']:.3g} | {g['norm_c']:.3g} | {g['ratio_c_to_r']:.2f} | {g['cosine']:+.2f} | {g['w']:.2f} | {g['decrease_r']:+.2f} | {g['decrease_c']:+.2f} |")
print("## diagnostics means over the last 20% of training")
for n in names:
    d = pd.read_csv(OUT / "runs" / n / "progress.csv")
    last = d[d["time/total_timesteps"] >= 0.8 * d["time/total_timesteps"].max()]
    cols = [c for c in ("train/grad_cosine", "train/conflict_fraction", "train/harmonic_w", "train/q_reward", "train/q_cost", "train/lagrange_multiplier", "train/ent_coef") if c in d]
    print(n, {c.split('/')[1]: round(float(last[c].mean()), 3) for c in cols})
