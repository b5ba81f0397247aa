"""Evaluation: one per-episode metric engine behind every evaluator, the batched many-policy rollout,
the SB3 callback that logs the same ``eval/*`` tags, and the statistics."""
