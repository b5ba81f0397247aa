"""Experiments: resumable sweeps (units, store, runners), what a unit trains, the named reproductions,
controller comparisons, their reports and figures."""
