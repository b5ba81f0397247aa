# LSPI (sb3_adelta.LSPI) in rl-zoo's format, keyed by env id. n_timesteps is the number of random
# transitions to collect; n_episodes (the thesis's count) overrides it when given.
AdaptiveDeltaPendulum-v0:   # thesis §5.1.2/§5.1.5: 50 N, 256 levels, K = 2, basis 1 + 3×3×3 RBF
  n_timesteps: 0
  policy: LinearQPolicy
  n_episodes: 1000
  gamma: 0.95
  max_iterations: 20
  env_kwargs:
    max_force: 50.0
    resolution: 256
    K: 2.0
DiscretePendulum-v0:        # the 3-action baseline (Lagoudakis & Parr), basis 1 + 3×3 RBF
  n_timesteps: 0
  policy: LinearQPolicy
  n_episodes: 1000
  gamma: 0.95
  max_iterations: 20
  env_kwargs:
    max_force: 50.0
AdaptiveDeltaBicycle-v0:    # thesis §5.2.1: 15000 random 15-step episodes, 29-term basis
  n_timesteps: 0
  policy: LinearQPolicy
  n_episodes: 15000
  gamma: 0.8
  max_iterations: 20
  collection_max_episode_steps: 15
  collection_options: {start: random}
DiscreteBicycle-v0:         # LSPI's 5-action bicycle, 20-term basis
  n_timesteps: 0
  policy: LinearQPolicy
  n_episodes: 15000
  gamma: 0.8
  max_iterations: 20
  collection_max_episode_steps: 15
  collection_options: {start: random}
