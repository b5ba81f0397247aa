"""Linear value functions: basis functions, sample sets and their prepared features, the Q-function
objects and the bounded model-file reader."""
