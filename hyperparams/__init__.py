"""rl-zoo-format hyperparameter files, one per algorithm, keyed by env id (shipped in the wheel)."""
