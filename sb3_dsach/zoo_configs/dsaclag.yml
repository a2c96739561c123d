# rl-zoo3 hyper-parameters for the Lagrangian baseline (sb3_dsach.DSACLag): DSAC-H's critics,
# actor loss (alpha log pi - Q_r + lambda_L Q_c) / (1 + lambda_L), lambda_L by dual ascent.
#   sb3-dsach zoo train --algo dsaclag --env Pendulum-v1 --conf-file dsaclag   (the bundled sb3_dsach/zoo_configs/dsaclag.yml, found by name)
#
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
  # The prioritized replay as sb3_dsach <= 0.3 ran it (the paper's indicator pri = delta^2 taken
  # literally, alpha 1, beta fixed at 0.4, actor batch unweighted), pinned so that this entry keeps
  # reproducing the runs of docs/results.md; the buffer's and the algorithms' defaults are now
  # |delta|^0.6, type mixing kappa 0.9, beta annealed to 1, importance-weighted actor
  # (docs/algorithm.md, "Hierarchical prioritized replay").
  replay_buffer_kwargs: "dict(priority_indicator='squared_td', priority_exponent=1.0, type_share_exponent=0.5, importance_exponent=0.4, importance_exponent_final=None)"
  actor_importance_weights: false
  # The Lagrangian loss divides only the Q terms by (1 + lambda) (DSACLag's default); the runs of
  # docs/results.md divided the entropy term too: scale_entropy: true reproduces them.
  scale_entropy: false
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.GELU)"

Pendulum-v1:
  n_timesteps: 20000
  policy: 'MlpPolicy'
  env_wrapper:                       # info["cost"] = 1 when |theta_dot| > 5 rad/s (swing-up needs ~7.7)
    - sb3_dsach.wrappers.PendulumCostWrapper: {limit: 5.0}
  cost_limit: 10.0                   # at most 10 of the 200 steps of an episode above 5 rad/s
  lagrangian_method: 'dual'          # projected gradient ascent on J_c - cost_limit
  lagrangian_lr: 0.01                # ascent step per update of lambda_L
  train_freq: 1
  gradient_steps: 1
  batch_size: 256
  learning_rate: !!float 1e-3        # critics
  actor_learning_rate: !!float 1e-3
  alpha_learning_rate: !!float 1e-3
  gamma: 0.99
  tau: 0.005
  policy_delay: 2
  buffer_size: 100000
  learning_starts: 1000              # five episodes of random actions
  policy_kwargs: "dict(net_arch=[256, 256])"
