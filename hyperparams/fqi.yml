# Fitted Q Iteration (sb3_adelta.FQI), least squares on the thesis basis; rl-zoo format.
# symmetry: mirror fits each sample set together with its mirror image (README, "Mirror symmetry").
AdaptiveDeltaPendulum-v0:   # thesis §5.1.7: N = 20
  # Measured with symmetry on, 24 sample sets × 20 test episodes of 15000 steps, at 150 / 350 / 1000
  # episodes, all balancing every test: Δ0 = 16 levels and ridge 0.1 give median |F| 5.1 / 5.1 / 3.1 N at
  # ±50 N and 5.7 / 5.2 / 4.9 N at ±100 N; Δ0 = 32 without ridge 5.8 / 4.8 / 5.1 and 10.4 / 10.5 / 9.9 N.
  n_timesteps: 0
  policy: LinearQPolicy
  n_episodes: 1000
  gamma: 0.95
  n_iterations: 20
  ridge: 0.1
  symmetry: mirror
  env_kwargs:
    max_force: 50.0
    initial_delta: 16.0
DiscretePendulum-v0:
  n_timesteps: 0
  policy: LinearQPolicy
  n_episodes: 1000
  gamma: 0.95
  n_iterations: 20
  symmetry: mirror
AdaptiveDeltaBicycle-v0:    # thesis §5.2.2: N = 50
  # Measured, 8 sample sets × 10 test episodes of 72000 steps at 15000 episodes: with the mirror every
  # policy reaches the goal in every episode; the samples alone 62.5 % (the thesis: "not satisfactory").
  # At full scale (reproduce bicycle-fqi, 100 sets × 100 episodes) with the mirror: 100 % at 12000 and
  # 15000 episodes, 99.4 % at 9000.
  n_timesteps: 0
  policy: LinearQPolicy
  n_episodes: 15000
  gamma: 0.8
  n_iterations: 50
  symmetry: mirror
  collection_envs: 1024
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
