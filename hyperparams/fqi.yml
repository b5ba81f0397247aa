# Fitted Q Iteration (sb3_adelta.FQI), least squares on the thesis basis; rl-zoo format.
AdaptiveDeltaPendulum-v0:   # thesis §5.1.7: N = 20
  n_timesteps: 0
  policy: LinearQPolicy
  n_episodes: 1000
  gamma: 0.95
  n_iterations: 20
  env_kwargs:
    max_force: 50.0
DiscretePendulum-v0:
  n_timesteps: 0
  policy: LinearQPolicy
  n_episodes: 1000
  gamma: 0.95
  n_iterations: 20
AdaptiveDeltaBicycle-v0:    # thesis §5.2.2: N = 50
  n_timesteps: 0
  policy: LinearQPolicy
  n_episodes: 15000
  gamma: 0.8
  n_iterations: 50
  collection_max_episode_steps: 15
  collection_options: {start: random}
DiscreteBicycle-v0:
  n_timesteps: 0
  policy: LinearQPolicy
  n_episodes: 15000
  gamma: 0.8
  n_iterations: 50
  collection_max_episode_steps: 15
  collection_options: {start: random}
