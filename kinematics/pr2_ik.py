"""Closed-form inverse kinematics of the PR2's right arm, over sampled upper-arm roll angles.

With the upper-arm roll fixed, the arm is 6R with a spherical wrist (forearm roll, wrist flex and wrist roll meet
at the wrist centre), so it has a closed form, as IKFast solves it with one free joint. Write d for the wrist
centre from the pan joint's origin (in `base_link`, whose axes the arm's zero pose keeps), rho and phi for d's
polar coordinates in the horizontal plane, alpha = phi - pan, l, a, b for the lift offset, upper arm and forearm
lengths and t3, t4 for the upper-arm roll and elbow flex. The shoulder-to-wrist distance and the wrist centre's
lateral offset in the pan frame give

    |d|^2 + l^2 - 2 l rho cos(alpha) = a^2 + b^2 + 2 a b cos(t4)        rho sin(alpha) = b sin(t3) sin(t4),

a quadratic in cos(alpha) once t4 is eliminated: two branches per roll angle (the elbow's limits make
sin(t4) <= 0). The lift follows from the wrist centre in the pan frame, the wrist's three angles from the
remaining rotation (x-y-x Euler angles, wrist flex <= 0). Roll angles are sampled uniformly over the joint's
range, limits included; a target with no solution at any sample (feasible roll intervals can be very narrow when
joints sit at their limits) gets a golden-section search for the least limit violation around its best samples.
Every solution is verified by forward kinematics (float64) against its target.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from kinematics.numeric_ik import POSITION_TOLERANCE, ROTATION_TOLERANCE
from kinematics.pr2 import PR2Arm
from kinematics.pr2_kernel import branches as compiled_branches
from kinematics.pr2_kernel import refine as compiled_refine
from kinematics.se3 import check_transforms, pose_error
from kinematics.solution import IKSolution

ROLL_SAMPLES = 32  # upper-arm roll angles, limits included (the refinement catches narrow feasible intervals)
REFINE_STARTS = 4  # roll samples of least violation around which a target without a solution is refined
# Only targets whose least violation at the samples is below this are refined (radians): on 24,000 random reachable
# poses (15-20 % of joints at a limit) the ones that only refinement solved had at most 0.2; far-off targets skip it.
REFINE_BELOW = 1.0
REFINE_ITERATIONS = 48  # golden-section steps: the bracket shrinks by 0.618 each, to ~1e-11 rad
LIMIT_TOLERANCE = 1e-5  # radians past a limit that still count as within it (then clamped; FK decides)
_BOUNDED = [0, 1, 2, 3, 5]  # every joint with limits (the upper-arm roll too)


def solve_pr2(arm: PR2Arm, base_T_tool: torch.Tensor, roll_samples: int = ROLL_SAMPLES) -> IKSolution:
    """Tool poses [..., 4, 4] in `base_link` -> q [..., N, 7], valid [..., N] (float64), N = 2 roll_samples + 1:
    both branches at every sampled roll, then the refined solution of targets that have none at the samples."""
    check_transforms(base_T_tool, "base_T_tool")
    if not isinstance(roll_samples, int) or roll_samples < 2:
        raise ValueError(f"roll_samples: expected an integer >= 2, got {roll_samples!r}")
    batch = base_T_tool.shape[:-2]
    targets = base_T_tool.reshape(-1, 4, 4).to(torch.float64)
    d, rotation = _wrist_centre(arm, targets)
    low, high = (float(v) for v in arm.joint_limits[2])
    roll = torch.linspace(low, high, roll_samples, dtype=torch.float64).expand(targets.shape[0], -1)
    q, violation = _branches(arm, d, rotation, roll)  # [B, S, 2, 7], [B, S, 2]
    B = targets.shape[0]
    q = q.reshape(B, -1, 7)
    violation = violation.reshape(B, -1)
    refined = torch.zeros(B, 1, 7, dtype=torch.float64)
    refined_violation = torch.full((B, 1), math.inf, dtype=torch.float64)
    least = violation.amin(-1)
    missing = ((least > LIMIT_TOLERANCE) & (least < REFINE_BELOW)).nonzero().squeeze(-1)
    if missing.numel():
        starts = min(REFINE_STARTS, roll_samples)
        best = violation[missing].reshape(-1, roll_samples, 2).amin(-1).topk(starts, -1, largest=False).indices
        sample = best.flatten()  # [M * starts]: the roll samples of least violation (either branch), best first
        owner = missing.repeat_interleave(starts)
        step = (high - low) / (roll_samples - 1)
        centre = roll[owner, sample]
        q_refined, v_refined = _refine(
            arm, d[owner], rotation[owner], (centre - step).clamp_min(low), (centre + step).clamp_max(high)
        )
        pick = v_refined.reshape(-1, starts).argmin(-1) + torch.arange(missing.shape[0]) * starts
        refined[missing, 0], refined_violation[missing, 0] = q_refined[pick], v_refined[pick]
    q = torch.cat((q, refined), 1)
    valid = torch.cat((violation, refined_violation), 1) <= LIMIT_TOLERANCE
    limits = arm.joint_limits
    q = torch.maximum(torch.minimum(q, limits[:, 1]), limits[:, 0])
    target, solution = valid.nonzero(as_tuple=True)  # forward kinematics of the solutions within the limits only
    distance, angle = pose_error(arm.forward(q[target, solution]), targets[target])
    valid[target, solution] = (distance <= POSITION_TOLERANCE) & (angle <= ROTATION_TOLERANCE)
    return IKSolution(q=q.reshape(*batch, -1, 7), valid=valid.reshape(*batch, -1))


def farthest_from_limits(arm: PR2Arm, solution: IKSolution) -> tuple[torch.Tensor, torch.Tensor]:
    """Per target [...]: whether it has a valid solution, and the valid one whose closest limited joint is the
    farthest from its limits (as a fraction of the joint's range; ties to the first) [..., 7]."""
    limits = arm.joint_limits[_BOUNDED]
    q = solution.q[..., _BOUNDED]
    margin = torch.minimum(q - limits[:, 0], limits[:, 1] - q) / (limits[:, 1] - limits[:, 0])
    score = torch.where(solution.valid, margin.amin(-1), -math.inf)
    best = score.argmax(-1, keepdim=True)
    chosen = solution.q.gather(-2, best[..., None].expand(*best.shape, 7)).squeeze(-2)
    return solution.valid.any(-1), chosen


def _wrist_centre(arm: PR2Arm, base_T_tool: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The wrist centre from the pan joint's origin [B, 3] and the tool's rotation [B, 3, 3], in `base_link`."""
    rotation = base_T_tool[:, :3, :3]
    wrist = base_T_tool[:, :3, 3] - arm.tool_offset * rotation[:, :, 0]
    return wrist - arm.pan_position, rotation


def _branches(
    arm: PR2Arm, d: torch.Tensor, rotation: torch.Tensor, roll: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Both branches at roll angles [B, S] for wrist centres d [B, 3] and tool rotations [B, 3, 3]:
    q [B, S, 2, 7] and each solution's largest limit violation [B, S, 2] (`pr2_kernel.INFEASIBLE` and more where the
    branch has no real solution), by the compiled kernel of `kinematics.pr2_kernel`."""
    B, S = roll.shape
    q = np.empty((B, S, 2, 7))
    violation = np.empty((B, S, 2))
    compiled_branches(
        d.contiguous().numpy(),
        rotation.contiguous().numpy(),
        roll.contiguous().numpy(),
        arm.lift_offset,
        arm.upper_arm,
        arm.forearm,
        arm.joint_limits.double().numpy(),
        q,
        violation,
    )
    return torch.from_numpy(q), torch.from_numpy(violation)


def _refine(
    arm: PR2Arm, d: torch.Tensor, rotation: torch.Tensor, low: torch.Tensor, high: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Golden-section search of roll in [low, high] [B] for the least violation of either branch: the best
    solution seen q [B, 7] and its violation [B]; each target stops once its best violation is 0
    (`pr2_kernel.refine`)."""
    B = d.shape[0]
    q, violation = np.empty((B, 7)), np.empty(B)
    compiled_refine(
        d.contiguous().numpy(),
        rotation.contiguous().numpy(),
        low.contiguous().numpy(),
        high.contiguous().numpy(),
        arm.lift_offset,
        arm.upper_arm,
        arm.forearm,
        arm.joint_limits.double().numpy(),
        REFINE_ITERATIONS,
        q,
        violation,
    )
    return torch.from_numpy(q), torch.from_numpy(violation)
