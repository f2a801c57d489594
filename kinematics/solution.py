"""The one result type of every inverse kinematics here: the closed form of the human arm and numeric IK."""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class IKSolution:
    """IK solutions of targets [...]: q [..., N, dof] (radians) and valid [..., N].

    The closed form (`kinematics.srs_ik`, `HumanArm.inverse`) also gives each solution's swivel angle [..., N]
    and the spacing of the swivel samples on its branch [..., N], so that every feasible swivel angle is within
    one step of a sample; numeric IK (`solve_numeric`, `PR2Arm.inverse`, N = retries) leaves both None.
    """

    q: torch.Tensor
    valid: torch.Tensor
    swivel: torch.Tensor | None = None
    swivel_step: torch.Tensor | None = None
