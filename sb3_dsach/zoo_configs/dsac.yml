# rl-zoo3 hyper-parameters for DSAC-T (sb3_dsach.DSAC), the paper's baseline: reward only, costs ignored.
#   sb3-dsach zoo train --algo dsac --env multilane-v0 --conf-file dsac   (the bundled sb3_dsach/zoo_configs/dsac.yml, found by name)
# Values marked "paper" are from the DSAC-H paper's table "Training hyper-parameters" (the
# backbone's settings are shared with DSAC-H so the comparison isolates the harmonic step);
# the others follow the DSAC-T reference implementation (GOPS).

multilane-v0:
  # Budget. One paper "iteration" = 20 environment steps (its "sample batch size") followed by
  # one gradient step; the paper trains 2e5 iterations, i.e. 2e5 x 20 = 4e6 environment steps.
  # rl-zoo3 counts environment steps, so n_timesteps = 4e6 reproduces the paper's budget.
  n_timesteps: !!float 4e6
  policy: 'MlpPolicy'
  n_envs: 20                         # paper: a sample batch of 20 env steps per iteration (MultiLaneVecEnv, one numpy pass)
  train_freq: 1                      # one collection of the 20 scenes per iteration
  gradient_steps: 1                  # paper: one gradient step per iteration
  batch_size: 256                    # paper: replay batch size
  learning_rate: !!float 1e-4        # paper eta_2: critic learning rate (reward critics)
  actor_learning_rate: !!float 3e-4  # paper eta_1
  alpha_learning_rate: !!float 3e-4  # paper: learning rate of alpha
  gamma: 0.99                        # paper
  tau: 0.005                         # paper: target update rate
  policy_delay: 2                    # paper "policy update frequency": actor, alpha, targets every 2nd critic step
  ent_coef: 'auto'                   # learned alpha, target entropy -dim(A) (paper)
  target_entropy: 'auto'
  buffer_size: 1000000               # DSAC-T reference; 4e6 steps means the oldest transitions are dropped
  learning_starts: 10000             # DSAC-T reference: 1e4 warm-up transitions before the first update
  # Paper "Training Settings": hierarchical prioritized replay (event type, then TD-error priority).
  replay_buffer_class: sb3_dsach.replay.prioritized.HierarchicalPrioritizedReplayBuffer
  # The prioritized replay as sb3_dsach <= 0.3 ran it (the paper's indicator pri = delta^2 taken
  # literally, alpha 1, beta fixed at 0.4, actor batch unweighted), pinned so that this entry keeps
  # reproducing the runs of docs/results.md; the buffer's and the algorithms' defaults are now
  # |delta|^0.6, type mixing kappa 0.9, beta annealed to 1, importance-weighted actor
  # (docs/algorithm.md, "Hierarchical prioritized replay").
  replay_buffer_kwargs: "dict(priority_indicator='squared_td', priority_exponent=1.0, type_share_exponent=0.5, importance_exponent=0.4, importance_exponent_final=None)"
  actor_importance_weights: false
  # DSAC-T reference networks: three hidden layers of 256 with GELU for actor and critics.
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.GELU)"

# A small check that trains in minutes on a CPU. DSAC ignores the cost; the wrapper puts it
# into info["cost"] anyway so that runs are comparable with DSACH's.
Pendulum-v1:
  n_timesteps: 20000
  policy: 'MlpPolicy'
  env_wrapper:                       # info["cost"] = 1 when |theta_dot| > 5 rad/s (swing-up needs ~7.7)
    - sb3_dsach.wrappers.PendulumCostWrapper: {limit: 5.0}
  train_freq: 1                      # Pendulum is short (200 steps/episode): update every step
  gradient_steps: 1
  batch_size: 256
  learning_rate: !!float 1e-3        # critics; rl-zoo3's tuned SAC Pendulum lr
  actor_learning_rate: !!float 1e-3
  alpha_learning_rate: !!float 1e-3
  gamma: 0.99
  tau: 0.005
  policy_delay: 2
  buffer_size: 100000                # holds the whole run
  learning_starts: 1000              # five episodes of random actions
  policy_kwargs: "dict(net_arch=[256, 256])"
