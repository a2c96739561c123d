#!/bin/bash
cd /work/main
arm=$1; seed=$2
extra=""
if [ "$arm" = "fixed" ]; then extra="replay_buffer_kwargs:dict() actor_importance_weights:True"; fi
OMP_NUM_THREADS=1 .venv/bin/python -m sb3_dsach train --algo dsach --env multilane-v0 --timesteps 300000 --seed $seed \
  --log-dir /work/runs/abl/${arm}_s${seed} --eval-freq 100000 --eval-episodes 20 --checkpoint-freq 0 --threads 1 \
  --no-tensorboard --verbose 0 ${extra:+--hyperparams $extra} > /work/runs/abl/${arm}_s${seed}.log 2>&1
echo "done $arm $seed $(date)" >> /work/runs/abl/done.txt
