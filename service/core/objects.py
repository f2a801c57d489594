"""Objects to hand over, as the planner sees them: a name and the TSRs of the person's and the robot's grasps."""

from __future__ import annotations

from dataclasses import dataclass

from kinematics.tsr import TSR


@dataclass(frozen=True)
class HandoverObject:
    """`human_tsrs` of the palm frame and `robot_tsrs` of `r_gripper_tool_frame`, both in the object frame."""

    name: str
    human_tsrs: tuple[TSR, ...]
    robot_tsrs: tuple[TSR, ...]
