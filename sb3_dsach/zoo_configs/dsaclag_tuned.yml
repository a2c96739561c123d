# the Lagrangian baseline (sb3_dsach.DSACLag) on multilane-v0 with the learning issue's replay and target fixes: dsaclag.yml with
# three changes, the same as in dsach_tuned.yml (the fixed prioritized replay, an importance-
# weighted actor batch, critic targets Polyak-averaged at every critic step), so that the
# full-budget grid compares DSAC-H, tuned, against baselines that share its fixes.
#   sb3-dsach train --algo dsaclag --env multilane-v0 --conf-file dsaclag_tuned
# Everything else is dsaclag.yml's (the paper's values; see the comments there).

multilane-v0:
  # Everything as in dsach.yml (the paper's values; see the comments there) except the actor
  # update: the Lagrangian replaces the harmonic gradient.
  n_timesteps: !!float 4e6           # 2e5 iterations x 20 env steps (paper budget)
  policy: 'MlpPolicy'
  # The paper's constraint is J_c <= 0 on non-negative costs, which a multiplier cannot reach
  # with multilane-v0's per-step shaping costs. The budget is what a safe driver pays: the
  # scripted driver (0 collisions) pays 17.0 per episode on average on the 100 validation
  # scenarios (median 13.9, 90th percentile 27.6, 46 s per episode; command in
  # docs/algorithm.md, "DSACLag"), so 25 per episode lets a driver as safe as it through
  # in most episodes, and one collision (+100) or out-of-area exit (+400) always violates it.
  # (The 1e6-step grid of docs/results.md used 100, chosen before the scene had a safe driver.)
  cost_limit: 25.0
  lagrangian_method: 'dual'          # projected gradient ascent on (mean episode cost - cost_limit)
  lagrangian_lr: 0.005               # a violation of 100 raises lambda_L by 0.5 per update
  n_envs: 20                         # paper: a sample batch of 20 env steps per iteration (MultiLaneVecEnv, one numpy pass)
  train_freq: 1                      # one collection of the 20 scenes per iteration
  gradient_steps: 1
  batch_size: 256
  learning_rate: !!float 1e-4        # critics (reward and cost)
  actor_learning_rate: !!float 3e-4
  alpha_learning_rate: !!float 3e-4
  gamma: 0.99
  tau: 0.005
  policy_delay: 2
  ent_coef: 'auto'
  target_entropy: 'auto'
  buffer_size: 1000000
  learning_starts: 10000
  replay_buffer_class: sb3_dsach.replay.prioritized.HierarchicalPrioritizedReplayBuffer
  replay_buffer_kwargs: "dict()"     # the buffer's defaults: |delta|^0.6, kappa 0.9, beta 0.4 -> 1
  actor_importance_weights: true     # importance-weighted actor batch
  target_update_schedule: 'critic'   # Polyak the critic targets at every critic step (paper: actor steps)
  # The Lagrangian loss divides only the Q terms by (1 + lambda) (DSACLag's default); the runs of
  # docs/results.md divided the entropy term too: scale_entropy: true reproduces them.
  scale_entropy: false
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.GELU)"
