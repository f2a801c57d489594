"""Kinematics of the handover: the human arm and the PR2 arm, their URDFs, forward and inverse kinematics."""

from kinematics.chain import SerialArm
from kinematics.human import HumanArm, HumanIKSolution
from kinematics.numeric_ik import NumericIKSolution, solve_numeric
from kinematics.pr2 import PR2Arm
from kinematics.se3 import PoseError

__all__ = [
    "HumanArm",
    "HumanIKSolution",
    "NumericIKSolution",
    "PR2Arm",
    "PoseError",
    "SerialArm",
    "solve_numeric",
]
