"""The learners: LSPI and FQI as SB3 algorithms, their greedy policies, Minari datasets, the batched
Q-learning/ER engine, the SB3 DQN pieces (linear policy, mirrored replay buffer), the hand-written PD rule and
the tracker that delta-modulates any continuous policy."""
