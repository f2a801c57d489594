"""The PR2's right arm (pr2_description numbers), from `base_link` to `r_gripper_tool_frame`."""

from __future__ import annotations

import math

import torch

from kinematics.bodies import pr2_body
from kinematics.chain import SerialArm
from kinematics.numeric_ik import solve_numeric
from kinematics.solution import IKSolution
from kinematics.urdf import JointSpec, emit_urdf

TORSO_LIFT_XYZ = (-0.05, 0.0, 0.739675)
TORSO_TRAVEL = (0.0, 0.33)
SHOULDER_XYZ = (0.0, -0.188, 0.0)
# (name, child link, origin in the parent link, axis, limits or None for continuous, velocity limit rad/s)
RIGHT_ARM = (
    ("r_shoulder_pan_joint", "r_shoulder_pan_link", SHOULDER_XYZ, (0, 0, 1), (-2.2854, 0.7146), 2.088),
    ("r_shoulder_lift_joint", "r_shoulder_lift_link", (0.1, 0.0, 0.0), (0, 1, 0), (-0.5236, 1.3963), 2.082),
    ("r_upper_arm_roll_joint", "r_upper_arm_roll_link", (0.0, 0.0, 0.0), (1, 0, 0), (-3.9, 0.8), 3.27),
    ("r_elbow_flex_joint", "r_elbow_flex_link", (0.4, 0.0, 0.0), (0, 1, 0), (-2.3213, 0.0), 3.3),
    ("r_forearm_roll_joint", "r_forearm_roll_link", (0.0, 0.0, 0.0), (1, 0, 0), None, 3.6),
    ("r_wrist_flex_joint", "r_wrist_flex_link", (0.321, 0.0, 0.0), (0, 1, 0), (-2.094, 0.0), 3.078),
    ("r_wrist_roll_joint", "r_wrist_roll_link", (0.0, 0.0, 0.0), (1, 0, 0), None, 3.6),
)
TOOL_OFFSET = 0.18


class PR2Arm(SerialArm):
    """The PR2 right arm with the torso lifted by `torso` metres (a fixed joint at that height)."""

    def __init__(self, torso: float = 0.2):
        low, high = TORSO_TRAVEL
        if not (isinstance(torso, int | float) and math.isfinite(torso) and low <= torso <= high):
            raise ValueError(f"torso: expected metres in [{low}, {high}], got {torso!r}")
        self.torso = float(torso)
        x, y, z = TORSO_LIFT_XYZ
        specs = [JointSpec("torso_lift_joint", "base_link", "torso_lift_link", "fixed", xyz=(x, y, z + torso))]
        parent = "torso_lift_link"
        for name, child, xyz, axis, limits, velocity in RIGHT_ARM:
            kind = "continuous" if limits is None else "revolute"
            lower, upper = limits if limits is not None else (0.0, 0.0)
            specs.append(
                JointSpec(name, parent, child, kind, xyz, axis=axis, lower=lower, upper=upper, velocity=velocity)
            )
            parent = child
        specs.append(
            JointSpec("r_gripper_tool_joint", parent, "r_gripper_tool_frame", "fixed", xyz=(TOOL_OFFSET, 0.0, 0.0))
        )
        self.bodies = pr2_body()  # every link's solids
        urdf = emit_urdf("pr2_right_arm", "base_link", specs, self.bodies)
        super().__init__(urdf, "r_gripper_tool_frame", "base_link")
        # The pan axis and the farthest the tool gets from it (every link offset after the pan, stretched out).
        pan_xyz = [a + b for a, b in zip((x, y, z + torso), SHOULDER_XYZ, strict=True)]
        self.pan_position = torch.tensor(pan_xyz, dtype=torch.float64)
        self.reach = sum(abs(xyz[0]) for _, _, xyz, _, _, _ in RIGHT_ARM[1:]) + TOOL_OFFSET
        # The link lengths of the closed form (`kinematics.pr2_ik`): lift offset, upper arm, forearm, tool.
        self.lift_offset, self.upper_arm, self.forearm = (RIGHT_ARM[i][2][0] for i in (1, 3, 5))
        self.tool_offset = TOOL_OFFSET

    def inverse(
        self, base_T_tool: torch.Tensor, seed: int = 0, retries: int = 10, early_stop: bool = True
    ) -> IKSolution:
        """Numeric IK of tool poses [..., 4, 4] in `base_link`: q [..., N, 7], valid [..., N] (N = retries); the
        closed form is `kinematics.pr2_ik.solve_pr2`."""
        return solve_numeric(self, base_T_tool, seed=seed, retries=retries, early_stop=early_stop)
