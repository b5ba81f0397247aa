# DecQN on gymnasium's DiscretizeAction(multidiscrete=True): 5 static bins per action variable, one head each,
# the grid a user would pick instead of the adaptive-delta front end (decqn.yml has the same tasks with the front
# end, the same learner settings). Use with: sb3-adelta train --algo decqn -conf hyperparams/decqn_discretize.yml;
# reproduce suite compares them.
Hopper-v5:                 # 5 static bins per variable (reproduce suite-hopper)
  n_timesteps: 300000
  env_wrapper: [{gymnasium.wrappers.DiscretizeAction: {bins: 5, multidiscrete: true}}]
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
  n_steps: 3  # DecQN's n-step returns (SB3's NStepReplayBuffer)
HalfCheetah-v5:            # 5 static bins per variable (reproduce suite-halfcheetah)
  n_timesteps: 300000
  env_wrapper: [{gymnasium.wrappers.DiscretizeAction: {bins: 5, multidiscrete: true}}]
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
  n_steps: 3  # DecQN's n-step returns (SB3's NStepReplayBuffer)
