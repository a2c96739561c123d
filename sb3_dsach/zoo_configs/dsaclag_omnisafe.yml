# the Lagrangian baseline (sb3_dsach.DSACLag) with OmniSafe's multiplier rule, on multilane-v0:
# dsaclag_tuned.yml with the multiplier of OmniSafe's SACLag (omnisafe/configs/off-policy/SACLag.yaml,
# omnisafe/common/lagrange.py): an Adam step of lr 0.001 at every gradient update on the loss
# -lambda_L (J_c - cost_limit), J_c the mean cost of the last 50 episodes, lambda_L from 0.001.
#   sb3-dsach train --algo dsaclag --env multilane-v0 --conf-file dsaclag_omnisafe
# Why: with dsaclag_tuned.yml's rule (lambda_L += 0.005 (J_c - 25) per finished episode) the
# early episodes (mean cost about 220 over the first 3e5 steps) drive lambda_L to 700-900; a cost
# cannot go below 0, so a step down is at most 0.125 against about 1 up, and lambda_L stays above
# 800 to 4e6: the policy waits (0.02 arrival over two seeds, docs/results.md). Adam's steps are
# about lr in size whatever the violation, as large down as up: lambda_L moves at most about
# 0.001 per update (at most about 200 over the 2e5 updates of the budget).
# Everything else is dsaclag_tuned.yml's.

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
  lagrangian_optimizer: 'adam'       # OmniSafe's lambda_optimizer: "Adam"
  lagrangian_lr: 0.001               # OmniSafe SACLag's lambda_lr
  lagrangian_init: 0.001             # OmniSafe SACLag's lagrangian_multiplier_init
  lagrangian_window: 50              # J_c over the last 50 episodes (OmniSafe's Metrics/EpCost window)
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
