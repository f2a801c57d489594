"""Kinematics of the handover: the human arm and the PR2 arm, their URDFs, forward and inverse kinematics."""

from kinematics.chain import SerialArm
from kinematics.human import HumanArm
from kinematics.numeric_ik import solve_numeric
from kinematics.pr2 import PR2Arm
from kinematics.se3 import PoseError
from kinematics.solution import IKSolution

__all__ = [
    "HumanArm",
    "IKSolution",
    "PR2Arm",
    "PoseError",
    "SerialArm",
    "solve_numeric",
]
