# DSAC-H on multilane-v0, tuned, with the safe-gap cost (the learning issue): dsach_tuned.yml plus
# the env's optional c_safe_gap cost term (docs/environment.md): the ego pays for a gap shorter
# than the one it needs to stop (at -1.5 m/s^2) behind a leader that brakes at 4 m/s^2.
# Everything not listed under "changed" is the paper's.
#   sb3-dsach train --algo dsach --env multilane-v0 --conf-file dsach_safe_gap   (or this file's path)
# Its measured result: docs/results.md.

multilane-v0:
  n_timesteps: !!float 4e6           # paper: 2e5 iterations x 20 env steps
  policy: 'MlpPolicy'
  n_envs: 20                         # paper: sample batch of 20 env steps per iteration
  train_freq: 1
  gradient_steps: 1
  batch_size: 256                    # paper
  learning_rate: !!float 1e-4        # paper eta_2
  actor_learning_rate: !!float 3e-4  # paper eta_1
  alpha_learning_rate: !!float 3e-4  # paper
  gamma: 0.99                        # paper
  tau: 0.005                         # paper
  policy_delay: 2                    # paper
  ent_coef: 'auto'
  target_entropy: 'auto'
  harmonic_rho: 0.9                  # paper
  harmonic_max_iter: 20              # paper
  cost_weight: 1.0                   # paper lambda
  normalize_cost_gradient: false     # paper (and DSACH's default)
  buffer_size: 1000000
  learning_starts: 10000
  replay_buffer_class: sb3_dsach.replay.prioritized.HierarchicalPrioritizedReplayBuffer
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.GELU)"
  # changed from the paper's entry:
  cost_budget: 0.1                   # hinge max(Q_c - 0.1 c_max, 0): a driver within budget is not pushed to stop
  normalize_cost: true               # cost critics learn c / c_max
  replay_buffer_kwargs: "dict()"     # the buffer's defaults: |delta|^0.6, kappa 0.9, beta 0.4 -> 1
  actor_importance_weights: true     # importance-weighted actor batch (g_r and g_c)
  target_update_schedule: 'critic'   # Polyak the critic targets at every critic step (paper: actor steps)
  env_kwargs:                        # the env's optional c_safe_gap cost on (rho_sg 5; not in the paper)
    config:
      cost_weights:
        rho_sg: 5.0
