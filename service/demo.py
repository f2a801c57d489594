"""A kinematics demo: solve one handover-like palm pose for the person and one tool pose for the PR2."""

from __future__ import annotations

import math
import time
from typing import Any

import torch

from kinematics import HumanArm, PR2Arm
from kinematics.se3 import make_transform, pose_error, rot_z


def run_demo(stature: float, side: str, torso: float, swivel_samples: int, seed: int) -> dict[str, Any]:
    """Solve a palm pose 35 cm in front of the shoulder and a PR2 tool pose; time closed-form IK on 10k poses."""
    arm, robot = HumanArm(stature=stature, side=side), PR2Arm(torso=torso)
    # Palm facing the body's midline, fingers forward, 35 cm ahead and 25 cm below the shoulder.
    mirror = 1.0 if side == "right" else -1.0
    palm_rotation = torch.tensor([[1.0, 0.0, 0.0], [0.0, 0.0, mirror], [0.0, -mirror, 0.0]], dtype=torch.float64)
    shoulder_T_palm = make_transform(palm_rotation, torch.tensor([0.35, 0.0, -0.25], dtype=torch.float64))
    human = arm.inverse(shoulder_T_palm, swivel_samples=swivel_samples)
    solutions = human.q[human.valid]
    distance, angle = pose_error(arm.forward(solutions), shoulder_T_palm)

    base_T_tool = make_transform(
        rot_z(torch.tensor(0.3, dtype=torch.float64)), torch.tensor([0.6, -0.2, 0.9], dtype=torch.float64)
    )
    pr2 = robot.inverse(base_T_tool, seed=seed)
    pr2_q = pr2.q[pr2.valid]

    generator = torch.Generator().manual_seed(seed)
    limits = arm.joint_limits
    q = limits[:, 0] + torch.rand(10_000, 7, generator=generator, dtype=torch.float64) * (limits[:, 1] - limits[:, 0])
    targets = arm.forward(q).float()
    start = time.perf_counter()
    batch = arm.inverse(targets, swivel_samples=swivel_samples)
    elapsed = time.perf_counter() - start
    return {
        "human_arm": {
            "stature_m": arm.stature,
            "side": side,
            "segments_m": {"upper_arm": arm.upper_arm, "forearm": arm.forearm, "hand": arm.hand},
            "palm_target_in_shoulder": shoulder_T_palm[:3, 3].tolist(),
            "solutions": int(solutions.shape[0]),
            "max_position_error_m": float(distance.max()) if solutions.numel() else None,
            "max_rotation_error_rad": float(angle.max()) if solutions.numel() else None,
            "elbow_flexion_deg": math.degrees(float(solutions[0, 3])) if solutions.numel() else None,
            "swivel_deg_range": [math.degrees(float(v)) for v in human.swivel[human.valid].aminmax()]
            if solutions.numel()
            else None,
        },
        "pr2": {
            "torso_m": torso,
            "tool_target_in_base_link": base_T_tool[:3, 3].tolist(),
            "solutions": int(pr2_q.shape[0]),
            "first_solution_rad": pr2_q[0].tolist() if pr2_q.numel() else None,
        },
        "closed_form_batch": {
            "targets": 10_000,
            "solved_fraction": float(batch.valid.any(-1).float().mean()),
            "seconds": elapsed,
            "targets_per_second": 10_000 / elapsed,
        },
    }
