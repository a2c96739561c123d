args:
  algo: dsac
  env: multilane-v0
  conf_file: null
  hyperparams: null
  timesteps: 1000000
  seed: 1
  log_dir: /work/experiments/grid_1M/runs/dsac_seed1
  checkpoint_freq: 100000
  keep_checkpoints: 2
  resume: false
  eval_freq: 100000
  eval_episodes: 10
  vec_env: dummy
  device: auto
  num_threads: -1
  no_tensorboard: false
  progress_bar: false
  verbose: 0
conf_file: /work/main/zoo_configs/dsac.yml
hyperparams:
  n_timesteps: 1000000
  policy: MlpPolicy
  train_freq: 20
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
  buffer_size: 1000000
  learning_starts: 10000
  replay_buffer_class: sb3_dsach.prioritized.HierarchicalPrioritizedReplayBuffer
  policy_kwargs: dict(net_arch=[256, 256, 256], activation_fn=nn.GELU)
