"""Kinematics of the handover: the human arm and the PR2 arm, their URDFs, forward and inverse kinematics.

The closed forms run as Numba kernels (`kinematics.srs_kernel`, `kinematics.pr2_kernel`), compiled on first use
into Numba's cache (beside the sources, or under `NUMBA_CACHE_DIR`); `compile_kernels` compiles them ahead.
"""

import numpy as np
import torch

from kinematics.chain import SerialArm
from kinematics.human import HumanArm
from kinematics.numeric_ik import solve_numeric
from kinematics.pr2 import PR2Arm
from kinematics.pr2_ik import solve_pr2
from kinematics.se3 import PoseError
from kinematics.solution import IKSolution
from kinematics.srs_sums import TargetSums, target_sums


def compile_kernels() -> None:
    """Compile both closed forms, and the human one's sums, for float32 and float64 targets (or load them from
    Numba's cache): a few seconds once, where the first plan of a process would otherwise pay it."""
    person, robot = HumanArm(), PR2Arm()
    palm = person.forward(torch.tensor([0.3, 0.2, 0.1, 1.2, 0.1, 0.1, 0.1], dtype=torch.float64))
    sums, identity = TargetSums(*(np.empty(1) for _ in range(5))), torch.eye(4, dtype=torch.float64)[None]
    for dtype in (torch.float32, torch.float64):
        person.inverse(palm.to(dtype))
        target_sums(person, palm[None], identity, 16, (person.rest, person.weights, 1.0), 10.0, dtype, range(1), sums)
    solve_pr2(robot, robot.forward(torch.zeros(7, dtype=torch.float64)))


__all__ = [
    "HumanArm",
    "IKSolution",
    "PR2Arm",
    "PoseError",
    "SerialArm",
    "compile_kernels",
    "solve_numeric",
]
