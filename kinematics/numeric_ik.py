"""Numeric inverse kinematics for any serial chain, on pytorch-kinematics' PseudoInverseIK.

What the wrapper adds to the library: seeds drawn per call from `seed` (the library fixes them when the solver
is built), joint limits in the chain's dtype, projected steps instead of the library's clamp-and-refine pass,
continuous joints wrapped into [-pi, pi), every solution verified by forward kinematics, solutions outside the
limits dropped, and near-duplicate solutions of one target merged.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import pytorch_kinematics as pk
import torch

from kinematics.se3 import check_transforms, pose_error
from kinematics.solution import IKSolution

if TYPE_CHECKING:
    from kinematics.chain import SerialArm

POSITION_TOLERANCE = 1e-4  # metres
ROTATION_TOLERANCE = 1e-3  # radians
DUPLICATE_TOLERANCE = 1e-3  # radians, largest joint difference of two solutions merged into one
CHUNK = 2048  # targets per solver call: memory stays bounded (the library holds targets x retries x dof x 6)


def solve_numeric(
    arm: SerialArm,
    root_T_tip: torch.Tensor,
    seed: int = 0,
    retries: int = 10,
    max_iterations: int = 50,
    early_stop: bool = True,
) -> IKSolution:
    """Solve tip poses [..., 4, 4] in the arm's root frame from `retries` seeded random starts: q [..., N, dof],
    valid [..., N] (N = retries; no swivel angles).

    `early_stop` stops iterating once every target has a converged start or stopped improving (fast); without it
    every start runs all `max_iterations`, which gives more distinct solutions and makes each target's result
    independent of the other targets in the batch (the library stops the whole batch at once).
    """
    check_transforms(root_T_tip, "root_T_tip")
    if not isinstance(retries, int) or retries < 1:
        raise ValueError(f"retries: expected a positive integer, got {retries!r}")
    batch = root_T_tip.shape[:-2]
    targets = root_T_tip.reshape(-1, 4, 4)
    generator = torch.Generator().manual_seed(seed)
    limits = arm.sampling_limits.to(targets.dtype)
    starts = torch.rand(retries, arm.dof, generator=generator, dtype=targets.dtype)
    starts = limits[:, 0] + starts * (limits[:, 1] - limits[:, 0])
    parts = [_solve_chunk(arm, chunk, starts, max_iterations, early_stop) for chunk in targets.split(CHUNK)]
    q = torch.cat([part[0] for part in parts])
    valid = torch.cat([part[1] for part in parts])
    return IKSolution(q=q.reshape(*batch, retries, arm.dof), valid=valid.reshape(*batch, retries))


def _solve_chunk(
    arm: SerialArm, targets: torch.Tensor, starts: torch.Tensor, max_iterations: int, early_stop: bool
) -> tuple[torch.Tensor, torch.Tensor]:
    dtype = targets.dtype
    retries = starts.shape[0]
    solver = pk.PseudoInverseIK(
        arm.chain(dtype),
        retry_configs=starts,
        joint_limits=arm.sampling_limits.to(dtype),
        pos_tolerance=POSITION_TOLERANCE / 2,
        rot_tolerance=ROTATION_TOLERANCE / 2,
        max_iterations=max_iterations,
        early_stopping_any_converged=early_stop,
        early_stopping_no_improvement="all" if early_stop else None,
        enforce_joint_limits=False,
        clamp_to_limits=True,
    )
    result = solver.solve(pk.Transform3d(matrix=targets, dtype=dtype))
    q = result.solutions.reshape(targets.shape[0], retries, arm.dof)

    continuous = arm.continuous
    q[..., continuous] = (q[..., continuous] + math.pi).remainder(2 * math.pi) - math.pi
    tolerance = 1e-6
    valid = result.converged.reshape(targets.shape[0], retries) & arm.within_limits(q, tolerance)
    q = torch.maximum(torch.minimum(q, arm.joint_limits[:, 1].to(dtype)), arm.joint_limits[:, 0].to(dtype))
    distance, angle = pose_error(arm.forward(q), targets[:, None])
    valid &= (distance <= POSITION_TOLERANCE) & (angle <= ROTATION_TOLERANCE)

    difference = q[:, :, None, :] - q[:, None, :, :]
    wrapped = (difference + math.pi).remainder(2 * math.pi) - math.pi
    difference = torch.where(continuous, wrapped, difference)
    close = difference.abs().amax(-1) <= DUPLICATE_TOLERANCE  # [B, i, j]
    earlier = torch.ones(retries, retries, dtype=torch.bool).tril(-1)  # j < i
    duplicate = (close & earlier & valid[:, None, :]).any(-1)
    return q, valid & ~duplicate
