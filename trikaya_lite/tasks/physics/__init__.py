"""Engine adapters: each receives q_ddot per control step and reports the state back."""

from .mujoco_hockey import MujocoHockey
from .mujoco_joints import MujocoJoints
from .pymunk_hockey import PymunkHockey
from .pymunk_point import PymunkPointMass

__all__ = ["MujocoJoints", "PymunkPointMass", "MujocoHockey", "PymunkHockey"]
