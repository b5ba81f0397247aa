"""Gymnasium environments of sb3-adelta (installed as ``sb3_adelta.envs``; numpy + gymnasium only)."""

from .bicycle import BicycleEnv, BicyclePlant, BicycleVectorEnv
from .pendulum import PendulumEnv, PendulumPlant, PendulumVectorEnv

__all__ = ["BicycleEnv", "BicyclePlant", "BicycleVectorEnv", "PendulumEnv", "PendulumPlant", "PendulumVectorEnv"]
