#!/bin/bash
# eval_model.sh MODEL OUTDIR [all|val|heldout] : validation (short + long route, safe gap paid),
# then held-out (short + long route); "val" or "heldout" runs one half (default: all).
set -x
M=$(realpath "$1"); O=$(realpath -m "$2"); STAGE=${3:-all}
case "$STAGE" in all|val|heldout) ;; *) echo "eval_model.sh: stage must be all, val or heldout, got '$STAGE'" >&2; exit 2;; esac
mkdir -p "$O"
cd "$(dirname "$0")/../../.."
export OMP_NUM_THREADS=1
P=${PYTHON:-.venv/bin/python}
if [ "$STAGE" != heldout ]; then
$P -m sb3_dsach evaluate $M --episodes 50 --seed-base 11000000 --n-envs 1 --out $O/val_short --no-progress > $O/val_short.log 2>&1
$P -m sb3_dsach evaluate $M --episodes 50 --seed-base 11000000 --long-route --n-envs 1 --out $O/val_long --no-progress > $O/val_long.log 2>&1
$P docs/results/scripts/safe_gap_paid.py $M --episodes 20 --out $O/val_safe_gap.json > $O/val_safe_gap.log 2>&1
fi
if [ "$STAGE" != val ]; then
$P -m sb3_dsach evaluate $M --episodes 50 --n-envs 1 --out $O/heldout_short --no-progress > $O/heldout_short.log 2>&1
$P -m sb3_dsach evaluate $M --episodes 50 --long-route --n-envs 1 --out $O/heldout_long --no-progress > $O/heldout_long.log 2>&1
fi
echo done > $O/done_$STAGE.txt
