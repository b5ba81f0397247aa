"""Gymnasium environments of sb3-adelta (installed as ``sb3_adelta.envs``; numpy + gymnasium only)."""

from .bicycle import BicycleEnv, BicyclePlant, BicycleVectorEnv
from .pendulum import PendulumEnv, PendulumPlant, PendulumVectorEnv
from .pendulum_array import PendulumArrayEnv, PendulumArrayPlant, PendulumArrayVectorEnv

__all__ = ["BicycleEnv", "BicyclePlant", "BicycleVectorEnv", "PendulumEnv", "PendulumPlant", "PendulumVectorEnv",
           "PendulumArrayEnv", "PendulumArrayPlant", "PendulumArrayVectorEnv"]
