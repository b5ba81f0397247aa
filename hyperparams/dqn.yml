# SB3 DQN (Q-learning with experience replay) in rl-zoo's format, keyed by env id.
AdaptiveDeltaPendulum-v0:   # measured: 30000 steps → 10 of 10 test episodes balance 3000 steps, mean |F| 16.5 N
  n_timesteps: 30000
  policy: MlpPolicy
  learning_rate: 0.001
  buffer_size: 50000
  learning_starts: 1000
  batch_size: 64
  gamma: 0.95
  target_update_interval: 500
  train_freq: 1
  exploration_fraction: 0.2
  exploration_final_eps: 0.02
  policy_kwargs: {net_arch: [64, 64]}
