# DSAC-T (sb3_dsach.DSAC), reward only on multilane-v0 with the learning issue's replay and target fixes: dsac.yml with
# three changes, the same as in dsach_tuned.yml (the fixed prioritized replay, an importance-
# weighted actor batch, critic targets Polyak-averaged at every critic step), so that the
# full-budget grid compares DSAC-H, tuned, against baselines that share its fixes.
#   sb3-dsach train --algo dsac --env multilane-v0 --conf-file dsac_tuned
# Everything else is dsac.yml's (the paper's values; see the comments there).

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
  replay_buffer_kwargs: "dict()"     # the buffer's defaults: |delta|^0.6, kappa 0.9, beta 0.4 -> 1
  actor_importance_weights: true     # importance-weighted actor batch
  target_update_schedule: 'critic'   # Polyak the critic targets at every critic step (paper: actor steps)
  # DSAC-T reference networks: three hidden layers of 256 with GELU for actor and critics.
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.GELU)"
