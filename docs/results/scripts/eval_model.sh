#!/bin/bash
# eval_model.sh MODEL OUTDIR : validation (short + long route), then held-out (short + long route)
set -x
M=$(realpath "$1"); O=$(realpath -m "$2"); mkdir -p "$O"
cd "$(dirname "$0")/../../.."
export OMP_NUM_THREADS=1
P=${PYTHON:-.venv/bin/python}
$P -m sb3_dsach evaluate $M --episodes 50 --seed-base 11000000 --n-envs 1 --out $O/val_short --no-progress > $O/val_short.log 2>&1
$P -m sb3_dsach evaluate $M --episodes 50 --seed-base 11000000 --long-route --n-envs 1 --out $O/val_long --no-progress > $O/val_long.log 2>&1
$P docs/results/scripts/safe_gap_paid.py $M --episodes 20 --out $O/val_safe_gap.json > $O/val_safe_gap.log 2>&1
$P -m sb3_dsach evaluate $M --episodes 50 --n-envs 1 --out $O/heldout_short --no-progress > $O/heldout_short.log 2>&1
$P -m sb3_dsach evaluate $M --episodes 50 --long-route --n-envs 1 --out $O/heldout_long --no-progress > $O/heldout_long.log 2>&1
echo done > $O/done.txt
