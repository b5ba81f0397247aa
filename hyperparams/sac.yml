# SB3 SAC, the continuous baseline, in rl-zoo's format, keyed by env id.
ContinuousPendulum-v0:       # measured: 20000 steps → 10 of 10 test episodes balance 3000 steps, mean |u| 5.8 N
  n_timesteps: 20000
  policy: MlpPolicy
  learning_rate: 0.0003
  buffer_size: 100000
  learning_starts: 1000
  batch_size: 256
  gamma: 0.98
  tau: 0.01
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: {net_arch: [64, 64]}
ContinuousBicycle-v0:        # measured: 20000 steps (~5 min on 2 cores) → stays up 1407 steps (14 s) on average, then falls; a start, not a solution
  n_timesteps: 20000
  policy: MlpPolicy
  learning_rate: 0.0003
  buffer_size: 100000
  learning_starts: 1000
  batch_size: 256
  gamma: 0.98
  tau: 0.01
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: {net_arch: [64, 64]}
