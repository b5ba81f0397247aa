# SB3 DQN on gymnasium's DiscretizeAction: 5 static bins per action variable (5 or 25 joint actions), the grid a
# user would pick instead of the adaptive-delta front end (dqn.yml has the same tasks with the front end, the same
# learner settings). Use with: sb3-adelta train --algo dqn -conf hyperparams/dqn_discretize.yml (or rl_zoo3's train
# with -conf "$(sb3-adelta hyperparams dqn_discretize)"); reproduce suite compares them.
Pendulum-v1:               # 5 static bins per variable (reproduce suite-pendulum)
  n_timesteps: 20000
  env_wrapper: [{gymnasium.wrappers.DiscretizeAction: {bins: 5}}]
  policy: MlpPolicy
  learning_rate: 0.001
  buffer_size: 50000
  learning_starts: 1000
  batch_size: 64
  gamma: 0.98
  target_update_interval: 500
  train_freq: 1
  exploration_fraction: 0.2
  exploration_final_eps: 0.02
  policy_kwargs: {net_arch: [64, 64]}
MountainCarContinuous-v0:  # 5 static bins per variable (reproduce suite-mountaincar)
  n_timesteps: 50000
  env_wrapper: [{gymnasium.wrappers.DiscretizeAction: {bins: 5}}]
  policy: MlpPolicy
  learning_rate: 0.001
  buffer_size: 50000
  learning_starts: 1000
  batch_size: 64
  gamma: 0.9999
  target_update_interval: 500
  train_freq: 1
  exploration_fraction: 0.2
  exploration_final_eps: 0.02
  policy_kwargs: {net_arch: [64, 64]}
LunarLanderContinuous-v3:  # 5 static bins per variable (reproduce suite-lunarlander)
  n_timesteps: 200000
  env_wrapper: [{gymnasium.wrappers.DiscretizeAction: {bins: 5}}]
  policy: MlpPolicy
  learning_rate: 0.00063
  buffer_size: 200000
  learning_starts: 10000
  batch_size: 128
  gamma: 0.99
  target_update_interval: 1000
  train_freq: 4
  gradient_steps: 1
  exploration_fraction: 0.12
  exploration_final_eps: 0.05
  policy_kwargs: {net_arch: [256, 256]}
InvertedPendulum-v5:       # 5 static bins per variable (reproduce suite-invertedpendulum)
  n_timesteps: 50000
  env_wrapper: [{gymnasium.wrappers.DiscretizeAction: {bins: 5}}]
  policy: MlpPolicy
  learning_rate: 0.0003
  buffer_size: 50000
  learning_starts: 1000
  batch_size: 128
  gamma: 0.99
  target_update_interval: 500
  train_freq: 1
  exploration_fraction: 0.2
  exploration_final_eps: 0.02
  policy_kwargs: {net_arch: [256, 256]}
InvertedDoublePendulum-v5: # 5 static bins per variable (reproduce suite-inverteddoublependulum)
  n_timesteps: 100000
  env_wrapper: [{gymnasium.wrappers.DiscretizeAction: {bins: 5}}]
  policy: MlpPolicy
  learning_rate: 0.00063
  buffer_size: 200000
  learning_starts: 10000
  batch_size: 128
  gamma: 0.99
  target_update_interval: 1000
  train_freq: 4
  gradient_steps: 1
  exploration_fraction: 0.12
  exploration_final_eps: 0.05
  policy_kwargs: {net_arch: [256, 256]}
Reacher-v5:                # 5 static bins per variable (reproduce suite-reacher)
  n_timesteps: 100000
  env_wrapper: [{gymnasium.wrappers.DiscretizeAction: {bins: 5}}]
  policy: MlpPolicy
  learning_rate: 0.00063
  buffer_size: 200000
  learning_starts: 10000
  batch_size: 128
  gamma: 0.99
  target_update_interval: 1000
  train_freq: 4
  gradient_steps: 1
  exploration_fraction: 0.12
  exploration_final_eps: 0.05
  policy_kwargs: {net_arch: [256, 256]}
