"""Kinematics of the handover: the human arm and the PR2 arm, their URDFs, forward and inverse kinematics.

The closed forms, the arms' forward kinematics and the capsules' least gaps run as Numba kernels
(`kinematics.srs_kernel`, `kinematics.pr2_kernel`, `kinematics.chain`, `kinematics.capsule_bounds`), compiled on
first use into Numba's cache (beside the sources, or under `NUMBA_CACHE_DIR`); `compile_kernels` compiles them
ahead.
"""

import numpy as np
import torch

from kinematics.capsule_bounds import least_gaps
from kinematics.chain import SerialArm
from kinematics.human import HumanArm
from kinematics.numeric_ik import solve_numeric
from kinematics.pr2 import PR2Arm
from kinematics.pr2_ik import solve_pr2
from kinematics.pr2_kernel import refine
from kinematics.se3 import PoseError
from kinematics.solution import IKSolution
from kinematics.srs_sums import TargetSums, target_sums


def compile_kernels() -> None:
    """Compile both closed forms (the PR2's refinement too), and the human one's sums, for float32 and float64
    targets, the arms' forward kinematics and the capsules' least gaps (or load them from Numba's cache): once,
    where the first plan of a process would otherwise pay it."""
    person, robot = HumanArm(), PR2Arm()
    palm = person.forward(torch.tensor([0.3, 0.2, 0.1, 1.2, 0.1, 0.1, 0.1], dtype=torch.float64))
    sums, identity = TargetSums(*(np.empty(1) for _ in range(5))), torch.eye(4, dtype=torch.float64)[None]
    for dtype in (torch.float32, torch.float64):
        person.inverse(palm.to(dtype))
        target_sums(person, palm[None], identity, 16, (person.rest, person.weights, 1.0), 10.0, dtype, range(1), sums)
    solve_pr2(robot, robot.forward(torch.zeros(7, dtype=torch.float64)))
    limits, roll = robot.joint_limits.double().numpy(), np.zeros(1)
    refine(np.ones((1, 3)), np.eye(3)[None], roll, roll, robot.lift_offset, robot.upper_arm, robot.forearm, limits, 1,
           np.empty((1, 7)), np.empty(1))  # fmt: skip
    segment, radius, reach, at = np.zeros((1, 1, 3)), np.zeros(1), np.zeros((1, 1)), np.zeros(1, dtype=np.int64)
    capsules = (segment, segment, radius, segment, reach, at)
    least_gaps(*capsules, *capsules, np.ones((1, 1), dtype=np.bool_), 0.03, np.empty(1))


__all__ = [
    "HumanArm",
    "IKSolution",
    "PR2Arm",
    "PoseError",
    "SerialArm",
    "compile_kernels",
    "solve_numeric",
]
