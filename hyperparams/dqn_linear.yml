# Linear Q-learning with experience replay (thesis §5.1.6): SB3 DQN on the thesis basis
# (sb3_adelta.learners.dqn_linear.LinearDQNPolicy, Q = W φ(s) + b). As in the thesis the behaviour is the
# uniformly random policy (ε = 1 throughout: the samples are random episodes, as for LSPI) and
# Q-learning replays them. Use with:  sb3-adelta train --algo dqn -conf hyperparams/dqn_linear.yml
# (or rl_zoo3's train with -conf "$(sb3-adelta hyperparams dqn_linear)").
AdaptiveDeltaPendulum-v0:   # measured, seeds 0/1/2: 10 of 10 test episodes balance 3000 steps; mean |F| 34.1 / 3.1 / 9.0 N
  n_timesteps: 30000
  policy: sb3_adelta.learners.dqn_linear.LinearDQNPolicy  # dotted: rl_zoo3 imports it
  learning_rate: 0.01
  buffer_size: 1000000
  learning_starts: 1000
  batch_size: 32
  gamma: 0.95
  target_update_interval: 500
  train_freq: 4
  exploration_initial_eps: 1.0
  exploration_final_eps: 1.0
DiscretePendulum-v0:        # measured, seed 0: 10 of 10 balance 3000 steps, mean |F| 24.8 N (lr 0.01 over 30000 steps: falls)
  n_timesteps: 50000
  policy: sb3_adelta.learners.dqn_linear.LinearDQNPolicy  # dotted: rl_zoo3 imports it
  learning_rate: 0.001
  buffer_size: 1000000
  learning_starts: 1000
  batch_size: 32
  gamma: 0.95
  target_update_interval: 1000
  train_freq: 4
  exploration_initial_eps: 1.0
  exploration_final_eps: 1.0
