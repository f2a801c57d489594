"""Grasp conflicts: whether the robot's grasp leaves a human grasp free.

The hand and the gripper are each a few spheres, fixed in the palm frame and in `r_gripper_tool_frame`. Robot
grasp r blocks human grasp k when, with both placed on the object, some hand sphere and some gripper sphere are
closer than the sum of their radii plus `clearance`. `A[k, r]` is True where grasp k stays free.
"""

from __future__ import annotations

import torch

# (x, y, z, radius) in the palm frame (origin at the centre of the grip, z out of the palm, x along the fingers),
# for a 1.75 m person, scaled with hand length: the palm 3.8 cm behind the grip centre, the fingers around it.
HAND_SPHERES = (
    (-0.06, 0.0, -0.05, 0.035),  # heel of the hand
    (-0.02, 0.0, -0.05, 0.035),  # palm
    (0.02, 0.0, -0.045, 0.03),  # knuckles
    (0.04, 0.0, -0.025, 0.02),  # proximal fingers
    (0.035, 0.0, 0.005, 0.018),  # finger tips curled round the grip
)
HAND_SPHERES_HAND_LENGTH = 0.189
# (x, y, z, radius) in r_gripper_tool_frame (x the approach direction, y the closing direction), fingers open.
GRIPPER_SPHERES = (
    (0.0, 0.04, 0.0, 0.015),  # finger tips
    (0.0, -0.04, 0.0, 0.015),
    (-0.035, 0.045, 0.0, 0.017),  # fingers
    (-0.035, -0.045, 0.0, 0.017),
    (-0.09, 0.0, 0.0, 0.045),  # palm and wrist
    (-0.15, 0.0, 0.0, 0.05),
)


def _placed(spheres: torch.Tensor, object_T_frame: torch.Tensor) -> torch.Tensor:
    """Sphere centres [N, S, 3] in the object frame for frames [N, 4, 4]."""
    return (object_T_frame[:, None, :3, :3] @ spheres[None, :, :3, None]).squeeze(-1) + object_T_frame[:, None, :3, 3]


def free_grasps(
    object_T_palm: torch.Tensor, object_T_tool: torch.Tensor, hand_length: float = 0.189, clearance: float = 0.01
) -> torch.Tensor:
    """A [K, R]: True where robot grasp r (of object_T_tool [R, 4, 4]) leaves human grasp k (of [K, 4, 4]) free."""
    if clearance < 0:
        raise ValueError(f"clearance: expected metres >= 0, got {clearance}")
    dtype = object_T_palm.dtype
    hand = torch.tensor(HAND_SPHERES, dtype=dtype) * (hand_length / HAND_SPHERES_HAND_LENGTH)
    gripper = torch.tensor(GRIPPER_SPHERES, dtype=dtype)
    hand_centres = _placed(hand, object_T_palm)  # [K, H, 3]
    gripper_centres = _placed(gripper, object_T_tool.to(dtype))  # [R, G, 3]
    gap = torch.cdist(hand_centres.reshape(-1, 3), gripper_centres.reshape(-1, 3))
    gap = gap.reshape(hand_centres.shape[0], hand.shape[0], gripper_centres.shape[0], gripper.shape[0])
    reach = hand[:, 3].reshape(1, -1, 1, 1) + gripper[:, 3].reshape(1, 1, 1, -1) + clearance
    return ~(gap < reach).any(-1).any(1)
