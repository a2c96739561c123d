#!/bin/bash
# score_grid_run.sh RUN OUTDIR : scores a full-budget grid run by plan.txt's rule, once RUN/model.zip
# exists and no training process writes RUN any more (it waits for both):
#   the 50 held-out scenarios (heldout/), then the 50 held-out long routes, or the first 10 if the
#   mean speed on the scenarios is below 5 m/s (long50/ or long10/), then the first 500 held-out
#   scenarios (heldout500/; plan.txt, twenty-ninth session). Times go to OUTDIR/times.txt.
#   LONG_ROUTES=N (a positive whole number) scores the first N long routes whatever the speed
#   (plan.txt, thirty-first session: all 50 for dsaclag_tuned seed 0's second run).
set -u
LONG_ROUTES=${LONG_ROUTES:-}
if [ -n "$LONG_ROUTES" ] && ! [[ "$LONG_ROUTES" =~ ^[1-9][0-9]*$ ]]; then
    echo "score_grid_run.sh: LONG_ROUTES must be a positive whole number, got '$LONG_ROUTES'" >&2; exit 2
fi
if [ $# -ne 2 ]; then echo "usage: score_grid_run.sh RUN OUTDIR" >&2; exit 2; fi
RUN=$(realpath -m "$1"); OUT=$(realpath -m "$2")
mkdir -p "$OUT"
cd "$(dirname "$0")/../../.."
P=${PYTHON:-.venv/bin/python}
export OMP_NUM_THREADS=1
stamp() { echo "$(date -u +%H:%M:%S) $*" >> "$OUT/times.txt"; }
while [ ! -f "$RUN/model.zip" ]; do sleep 20; done
while pgrep -f -- "--out $RUN( |$)" > /dev/null; do sleep 5; done
stamp "model.zip found, no training process on $RUN"
$P -m sb3_dsach evaluate "$RUN/model.zip" --episodes 50 --n-envs 2 --no-progress --out "$OUT/heldout" > "$OUT/heldout.log" 2>&1 \
    || { stamp "held-out evaluation failed (heldout.log)"; exit 1; }
stamp "held-out scored"
if [ -n "$LONG_ROUTES" ]; then
    n=$LONG_ROUTES
    stamp "LONG_ROUTES -> $n long routes"
else
    n=$($P -c "import json, sys; print(50 if json.load(open(sys.argv[1]))['mean_speed'] >= 5 else 10)" "$OUT/heldout/metrics.json")
    stamp "mean speed -> $n long routes"
fi
$P -m sb3_dsach evaluate "$RUN/model.zip" --episodes "$n" --long-route --n-envs 2 --no-progress --out "$OUT/long$n" > "$OUT/long.log" 2>&1 \
    || { stamp "long-route evaluation failed (long.log)"; exit 1; }
stamp "long route scored"
$P -m sb3_dsach evaluate "$RUN/model.zip" --episodes 500 --n-envs 2 --no-progress --out "$OUT/heldout500" > "$OUT/heldout500.log" 2>&1 \
    || { stamp "500-scenario evaluation failed (heldout500.log)"; exit 1; }
stamp "500 scenarios scored"
