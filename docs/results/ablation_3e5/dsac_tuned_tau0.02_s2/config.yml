args:
  algo: dsac
  env: multilane-v0
  conf_file: sb3_dsach/zoo_configs/dsac.yml
  hyperparams:
  - replay_buffer_kwargs:dict()
  - actor_importance_weights:True
  - target_update_schedule:'critic'
  - tau:0.02
  timesteps: 300000
  seed: 2
  log_dir: /work/runs/abl3/dsac_tuned_tau0.02_s2
  checkpoint_freq: 0
  keep_checkpoints: 2
  resume: false
  eval_freq: 100000
  eval_episodes: 20
  vec_env: auto
  device: auto
  num_threads: 1
  no_tensorboard: true
  progress_bar: false
  verbose: 0
conf_file: sb3_dsach/zoo_configs/dsac.yml
hyperparams:
  n_timesteps: 300000
  policy: MlpPolicy
  n_envs: 20
  train_freq: 1
  gradient_steps: 1
  batch_size: 256
  learning_rate: 0.0001
  actor_learning_rate: 0.0003
  alpha_learning_rate: 0.0003
  gamma: 0.99
  tau: 0.02
  policy_delay: 2
  ent_coef: auto
  target_entropy: auto
  buffer_size: 1000000
  learning_starts: 10000
  replay_buffer_class: sb3_dsach.replay.prioritized.HierarchicalPrioritizedReplayBuffer
  replay_buffer_kwargs: dict()
  actor_importance_weights: true
  policy_kwargs: dict(net_arch=[256, 256, 256], activation_fn=nn.GELU)
  target_update_schedule: critic
