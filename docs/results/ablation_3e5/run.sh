#!/bin/bash
# Short-budget ablation of the learning issue: one arm and seed per call, 3e5 env steps,
# one torch thread (two runs side by side on the 2 cores), evaluation on 20 validation
# scenarios every 1e5 steps; then the final model on 50 validation scenarios and its critics'
# accuracy on 10 (val50/, critic.json). Usage: run.sh ARM SEED   (outputs in /work/runs/abl3/ARM_sSEED)
cd "$(dirname "$0")/../../.."
arm=$1; seed=$2
algo=dsach; conf=sb3_dsach/zoo_configs/dsach.yml; extra=""
case "$arm" in
  paper)   ;;                                           # the paper's entry (old replay pinned)
  tuned)   conf=sb3_dsach/zoo_configs/dsach_tuned.yml ;;  # the tuned entry
  tuned_actor_targets)                                    # tuned, targets on actor steps (paper)
           conf=sb3_dsach/zoo_configs/dsach_tuned.yml; extra="target_update_schedule:'actor'" ;;
  tuned_no_budget)                                        # tuned, paper's cost objective (raw cost, no budget)
           conf=sb3_dsach/zoo_configs/dsach_tuned.yml; extra="cost_budget:None normalize_cost:False" ;;
  tuned_budget_0.025)                                     # tuned, budget 0.025 c_max (c_max 400: 10 raw, a 10 % crash)
           conf=sb3_dsach/zoo_configs/dsach_tuned.yml; extra="cost_budget:0.025" ;;
  tuned_approach)                                         # tuned, plus the optional c_approach cost (rho_at 5, t_at 2 s)
           conf=sb3_dsach/zoo_configs/dsach_tuned.yml
           extra="env_kwargs:dict(config=dict(cost_weights=dict(rho_at=5.0)))" ;;
  tuned_tau0.02)                                          # tuned, target rate tau 0.02 (paper 0.005): target lag 5e3 steps
           conf=sb3_dsach/zoo_configs/dsach_tuned.yml; extra="tau:0.02" ;;
  dsac_tuned)                                             # DSAC with the tuned replay and targets
           algo=dsac; conf=sb3_dsach/zoo_configs/dsac.yml
           extra="replay_buffer_kwargs:dict() actor_importance_weights:True target_update_schedule:'critic'" ;;
  dsac_tuned_tau0.02)                                     # DSAC, tuned replay and targets, tau 0.02
           algo=dsac; conf=sb3_dsach/zoo_configs/dsac.yml
           extra="replay_buffer_kwargs:dict() actor_importance_weights:True target_update_schedule:'critic' tau:0.02" ;;
  dsaclag_tuned)                                          # DSACLag (dual ascent, cost limit 25), tuned replay and targets
           algo=dsaclag; conf=sb3_dsach/zoo_configs/dsaclag.yml
           extra="replay_buffer_kwargs:dict() actor_importance_weights:True target_update_schedule:'critic'" ;;
  dsaclag_pid_tuned)                                      # the same with the PID multiplier
           algo=dsaclag; conf=sb3_dsach/zoo_configs/dsaclag.yml
           extra="replay_buffer_kwargs:dict() actor_importance_weights:True target_update_schedule:'critic' lagrangian_method:'pid'" ;;
  *) echo "unknown arm $arm"; exit 2 ;;
esac
out=/work/runs/abl3/${arm}_s${seed}; mkdir -p /work/runs/abl3
OMP_NUM_THREADS=1 .venv/bin/python -m sb3_dsach train --algo $algo --env multilane-v0 --conf-file $conf \
  --timesteps 300000 --seed $seed --log-dir $out --eval-freq 100000 --eval-episodes 20 \
  --checkpoint-freq 0 --threads 1 --no-tensorboard --verbose 0 ${extra:+--hyperparams $extra} > $out.log 2>&1
rc=$?
# final numbers: 50 validation scenarios (not the held-out ones), critics on 10 of them
OMP_NUM_THREADS=1 .venv/bin/python -m sb3_dsach evaluate $out/model.zip --episodes 50 --seed-base 11000000 \
  --out $out/val50 --threads 1 --no-progress > $out.eval.log 2>&1
OMP_NUM_THREADS=1 .venv/bin/python -m sb3_dsach critic-accuracy $out/model.zip --episodes 10 --seed-base 11000000 \
  --threads 1 --out $out/critic.json >> $out.eval.log 2>&1
echo "done $arm $seed rc=$rc $(date)" >> /work/runs/abl3/done.txt
