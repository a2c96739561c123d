# DSAC-H on multilane-v0 with the shipped agent's settings, trained from scratch (the learning
# issue): dsach_safe_gap.yml with the settings its fine-tunes added one by one (docs/results.md,
# "What each fix did"): the non-saturating safe-gap cost, the cost side per state, the junction in
# the observation and the rule-based driver's behaviour cloning with overshoots weighed 4 times.
# Everything not listed under "changed" is the paper's. The driver's demonstrations and labels are
# train options, not hyper-parameters:
#   sb3-dsach train --algo dsach --env multilane-v0 --conf-file dsach_demonstrations \
#       --demonstrations 200000 --driver-labels 1
# (demonstration_weight > 0 needs them). Beyond the paper; its measured result: docs/results.md.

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
  cost_budget: 0.7                   # hinge max(Q_c - 0.7 c_max, 0), per state (next line)
  cost_gradient_scope: 'state'       # a state over its budget follows its cost, one within it its reward
  normalize_cost: true               # cost critics learn c / c_max
  replay_buffer_kwargs: "dict()"     # the buffer's defaults: |delta|^0.6, kappa 0.9, beta 0.4 -> 1
  actor_importance_weights: true     # importance-weighted actor batch (g_r and g_c)
  target_update_schedule: 'critic'   # Polyak the critic targets at every critic step (paper: actor steps)
  demonstration_weight: 20.0         # behaviour cloning of the rule-based driver (--demonstrations, --driver-labels)
  demonstration_overshoot_weight: [4.0, 1.0]  # a0 above the driver's label counts 4 times
  env_kwargs:                        # not in the paper: the safe-gap cost that does not saturate, the junction observed
    config:
      conflict_observation: true
      cost_weights:
        rho_sg: 60.0
        d_sg: 30.0
