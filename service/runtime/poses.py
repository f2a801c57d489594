"""Wire poses (`geometry_msgs/Pose`) to 4x4 transforms and back."""

from __future__ import annotations

import torch
from pytorch_kinematics.transforms import matrix_to_quaternion, quaternion_to_matrix

from kinematics.se3 import make_transform
from service.wire import PlannedPose, PlannedPosition, Pose, Quaternion


def pose_to_matrix(pose: Pose | PlannedPose, dtype: torch.dtype = torch.float64) -> torch.Tensor:
    """A wire `Pose` (or an answer's `PlannedPose`) -> 4x4 transform."""
    q = pose.orientation
    rotation = quaternion_to_matrix(torch.tensor([q.w, q.x, q.y, q.z], dtype=torch.float64))
    position = torch.tensor([pose.position.x, pose.position.y, pose.position.z], dtype=torch.float64)
    return make_transform(rotation, position).to(dtype)


def matrix_to_pose(T: torch.Tensor) -> PlannedPose:
    """A 4x4 transform -> an answer's `PlannedPose` (quaternion with w >= 0)."""
    w, x, y, z = matrix_to_quaternion(T[:3, :3].double()).tolist()
    if w < 0:
        w, x, y, z = -w, -x, -y, -z
    p = T[:3, 3].tolist()
    return PlannedPose(position=PlannedPosition(x=p[0], y=p[1], z=p[2]), orientation=Quaternion(x=x, y=y, z=z, w=w))
