"""The adaptive-delta controller (thesis Fig. 4.4) and what a level of its grid means (the skewed grids)."""
