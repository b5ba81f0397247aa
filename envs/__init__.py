"""Gymnasium environments of sb3-adelta (installed as ``sb3_adelta.envs``; numpy + gymnasium only)."""

from .bicycle import BicycleEnv, BicycleVectorEnv
from .pendulum import PendulumEnv, PendulumVectorEnv

__all__ = ["BicycleEnv", "BicycleVectorEnv", "PendulumEnv", "PendulumVectorEnv"]
