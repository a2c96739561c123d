# rl-zoo3 hyper-parameters for the Lagrangian baseline (sb3_dsach.DSACLag): DSAC-H's critics,
# actor loss (alpha log pi - Q_r + lambda_L Q_c) / (1 + lambda_L), lambda_L by dual ascent.
#   python -m sb3_dsach.zoo train --algo dsaclag --env Pendulum-v1 --conf-file zoo_configs/dsaclag.yml
#
# No multilane-v0 entry on purpose: DSACLag needs a cost budget per episode (cost_limit), and
# multilane-v0's episode cost mixes per-step shaping costs (about 0.1-1 per step in normal
# driving) with terminal penalties (collision 100, out of area 400), so the limit is a modelling
# decision of the study, not a value the paper gives. Copy the dsach.yml entry, drop
# harmonic_rho / harmonic_max_iter / cost_weight and add cost_limit (+ lagrangian_* if needed).

Pendulum-v1:
  n_timesteps: 20000
  policy: 'MlpPolicy'
  env_wrapper:                       # info["cost"] = 1 when |theta_dot| > 5 rad/s (swing-up needs ~7.7)
    - sb3_dsach.config_wrappers.PendulumCostWrapper: {limit: 5.0}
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
