"""Grasp conflicts: which human grasps a robot grasp leaves free (hand and gripper spheres), batched."""

import math

import torch

from service.core.conflicts import free_grasps
from service.core.grasps import discretise
from service.runtime.problems import builtin_handover_object

RESOLUTION = (0.02, math.pi / 8)


def test_robot_holding_the_mug_handle_blocks_the_persons_handle_grasp_and_leaves_the_far_side_free():
    mug = builtin_handover_object("mug")
    handle = mug.robot_tsrs[0]
    assert handle.name == "robot_handle"
    robot = handle.to_transform(handle.grid(steps=3))
    human_handle = mug.human_tsrs[0]
    side = mug.human_tsrs[1]
    handle_free = free_grasps(human_handle.to_transform(human_handle.grid(steps=3)), robot)
    assert not handle_free.any()
    # The palm on the far side of the body from the handle (yaw pi).
    far_side = side.to_transform(torch.tensor([[0.0, 0.0, 0.0, 0.0, 0.0, math.pi]], dtype=torch.float64))
    assert free_grasps(far_side, robot).all()
    # ...while the same grasp next to the handle is blocked.
    near_side = side.to_transform(torch.tensor([[0.0, 0.0, 0.0, 0.0, 0.0, 0.8]], dtype=torch.float64))
    assert not free_grasps(near_side, robot).any()


def test_conflicts_are_batched_over_both_grasp_sets():
    mug = builtin_handover_object("mug")
    human, robot = discretise(mug.human_tsrs, RESOLUTION), discretise(mug.robot_tsrs, RESOLUTION)
    A = free_grasps(human.object_T_grasp, robot.object_T_grasp)
    assert A.shape == (len(human), len(robot))
    assert free_grasps(human.object_T_grasp[5:6], robot.object_T_grasp[7:8])[0, 0] == A[5, 7]
    # More clearance can only block more.
    assert (free_grasps(human.object_T_grasp, robot.object_T_grasp, clearance=0.05) <= A).all()
