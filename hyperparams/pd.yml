# Hand-written delta-modulated PD rule (sb3_adelta.learners.pd_rule.DeltaPDPolicy), keyed by env id
# in rl-zoo's format. Not learned: it shows the adaptive-delta front end controls the plant.
AdaptiveDeltaPendulum-v0:
  n_eval_episodes: 20
  kp: 150.0   # N/rad; must exceed g/α = 98 to beat gravity
  kd: 30.0    # N·s/rad
  env_kwargs:
    max_force: 50.0
    noise: 10.0
