args:
  algo: dsach
  env: multilane-v0
  conf_file: dsach_demonstrations
  hyperparams: null
  timesteps: 4000000
  seed: 1
  log_dir: /work/runs/grid_full_demo/runs/dsach_demonstrations_seed1
  checkpoint_freq: 400000
  keep_checkpoints: 2
  resume: true
  init_model: null
  demonstrations: 200000
  driver_labels: 1
  brake_label_repeat: 1
  label_lane: held
  demonstration_noise:
  - 0.0
  demonstration_driver: idm
  eval_freq: 200000
  eval_episodes: 20
  vec_env: dummy
  device: auto
  num_threads: 1
  no_tensorboard: false
  progress_bar: false
  verbose: 1
conf_file: /work/main/sb3_dsach/zoo_configs/dsach_demonstrations.yml
hyperparams:
  n_timesteps: 4000000
  policy: MlpPolicy
  n_envs: 20
  train_freq: 1
  gradient_steps: 1
  batch_size: 256
  learning_rate: 0.0001
  actor_learning_rate: 0.0003
  alpha_learning_rate: 0.0003
  gamma: 0.99
  tau: 0.005
  policy_delay: 2
  ent_coef: auto
  target_entropy: auto
  harmonic_rho: 0.9
  harmonic_max_iter: 20
  cost_weight: 1.0
  normalize_cost_gradient: false
  buffer_size: 1000000
  learning_starts: 10000
  replay_buffer_class: sb3_dsach.replay.prioritized.HierarchicalPrioritizedReplayBuffer
  policy_kwargs: dict(net_arch=[256, 256, 256], activation_fn=nn.GELU)
  cost_budget: 0.7
  cost_gradient_scope: state
  normalize_cost: true
  replay_buffer_kwargs: dict()
  actor_importance_weights: true
  target_update_schedule: critic
  demonstration_weight: 20.0
  demonstration_overshoot_weight:
  - 4.0
  - 1.0
  env_kwargs:
    config:
      conflict_observation: true
      cost_weights:
        rho_sg: 60.0
        d_sg: 30.0
