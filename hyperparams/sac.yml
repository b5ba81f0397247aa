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
ContinuousBicycle-v0:        # measured (reproduce bicycle-comparison, 5 seeds × 50 rides of 72000 steps): stays up from 1 of 5 seeds, never at the goal; crash 80 % (without the mirrored buffer: fell after 1407 steps)
  n_timesteps: 20000
  replay_buffer_class: MirroredReplayBuffer  # each transition with its mirror image (the mirror of the training env)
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
