# LSPI (sb3_adelta.LSPI) in rl-zoo's format, keyed by env id. n_timesteps is the number of random
# transitions to collect; n_episodes (the thesis's count) overrides it when given.
# symmetry: mirror fits each sample set together with its mirror image (README, "Mirror symmetry").
AdaptiveDeltaPendulum-v0:   # thesis §5.1.2/§5.1.5: 50 N, 256 levels, K = 2, basis 1 + 3×3×3 RBF
  # Measured with symmetry on, 40 sample sets × 20 test episodes of 15000 steps, at 400 / 800 / 1000
  # episodes: Δ0 = 16 levels and ridge 0.03 balance every set at ±50 N with median |F| 4.2 / 2.7 / 2.6 N
  # (the registered Δ0 = 32 without ridge: 3.2 / 3.2 / 2.8 N on 24 sets); at ±100 N 93 / 98 / 100 %
  # success, 2.9 N (Δ0 = 32: 91 / 96 / 100 %, 3.7–4.0 N). Δ0 = 24 does as well but leaves the 2^8 grid.
  n_timesteps: 0
  policy: LinearQPolicy
  n_episodes: 1000
  gamma: 0.95
  max_iterations: 20
  ridge: 0.03
  symmetry: mirror
  env_kwargs:
    max_force: 50.0
    resolution: 256
    K: 2.0
    initial_delta: 16.0
DiscretePendulum-v0:        # the 3-action baseline (Lagoudakis & Parr), basis 1 + 3×3 RBF
  # Measured with symmetry on, 24 sets at 400 / 1000 episodes: median |F| 7.9 / 8.7 N (ridge 0.03: 14 N)
  n_timesteps: 0
  policy: LinearQPolicy
  n_episodes: 1000
  gamma: 0.95
  max_iterations: 20
  symmetry: mirror
  env_kwargs:
    max_force: 50.0
AdaptiveDeltaBicycle-v0:    # thesis §5.2.1: 15000 random 15-step episodes, 29-term basis
  # Measured, 8 sample sets × 10 test episodes of 72000 steps at 15000 episodes: with the mirror every
  # policy reaches the goal in every episode (6000 episodes: 3 of 3 sets); the samples alone 70 % success.
  # 1024 collection rows only make the collection faster (4 s instead of 8 s at 15000 episodes).
  n_timesteps: 0
  policy: LinearQPolicy
  n_episodes: 15000
  gamma: 0.8
  max_iterations: 20
  symmetry: mirror
  collection_envs: 1024
  collection_max_episode_steps: 15
  collection_options: {start: random}
DiscreteBicycle-v0:         # LSPI's 5-action bicycle, 20-term basis, Lagoudakis & Parr's reward
  # measured (sweep, 15000 episodes, 8 sample sets x 10 test episodes of 72000 steps): with the
  # thesis's reward the policies fall within ~700 steps; with reward lspi 43.8 % reach the goal
  # (58.8 % crash), and with the mirror too 100 % (0 % crash, ~40240 steps to the goal)
  env_kwargs: {reward: lspi}
  symmetry: mirror
  n_timesteps: 0
  policy: LinearQPolicy
  n_episodes: 15000
  gamma: 0.8
  max_iterations: 20
  collection_max_episode_steps: 15
  collection_options: {start: random}
