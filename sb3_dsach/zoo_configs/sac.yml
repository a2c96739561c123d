# rl-zoo3 hyper-parameters for Stable-Baselines3's SAC as a yardstick next to DSAC and DSACH.
#   sb3-dsach zoo train --algo sac --env multilane-v0 --conf-file sac   (the bundled sb3_dsach/zoo_configs/sac.yml, found by name)
# Same data budget, update ratio, batch and networks as zoo_configs/dsach.yml, so differences
# come from the algorithm. SAC has one learning rate for actor, critics and alpha.

multilane-v0:
  # 2e5 paper iterations x 20 env steps per iteration = 4e6 environment steps.
  n_timesteps: !!float 4e6
  policy: 'MlpPolicy'
  n_envs: 20                         # paper: a sample batch of 20 env steps per iteration (MultiLaneVecEnv, one numpy pass)
  train_freq: 1                      # one collection of the 20 scenes per iteration
  gradient_steps: 1
  batch_size: 256
  learning_rate: !!float 3e-4        # SB3 SAC's default; shared by actor, critics and alpha
  gamma: 0.99
  tau: 0.005
  ent_coef: 'auto'
  target_entropy: 'auto'
  buffer_size: 1000000
  learning_starts: 10000
  # SAC's target networks are updated every gradient step (target_update_interval: 1); its
  # actor has no policy delay.
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.GELU)"

Pendulum-v1:
  # rl-zoo3's tuned SAC entry for Pendulum-v1 (20000 steps, lr 1e-3); the cost wrapper only adds
  # info["cost"] so evaluations report the same cost as DSACH's runs.
  n_timesteps: 20000
  policy: 'MlpPolicy'
  env_wrapper:                       # info["cost"] = 1 when |theta_dot| > 5 rad/s (swing-up needs ~7.7)
    - sb3_dsach.wrappers.PendulumCostWrapper: {limit: 5.0}
  learning_rate: !!float 1e-3
  learning_starts: 1000              # five episodes of random actions (SB3 default: 100)
  buffer_size: 100000
