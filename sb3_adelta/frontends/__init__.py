"""Action front ends: a policy's discrete decisions -> the plant's Box action, batched over rows, the
Gymnasium wrappers (single and vector) around them, and the mirror maps of the wrapped envs."""
