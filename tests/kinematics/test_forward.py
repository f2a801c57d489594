"""Forward kinematics against independent loaders of the emitted URDFs, and hand-worked poses."""

import math

import numpy as np
import pinocchio as pin
import pytest
import pytorch_kinematics as pk
import torch

from kinematics import HumanArm, PR2Arm
from tests.conftest import random_configurations


def pinocchio_forward(urdf: str, tip: str, q: torch.Tensor) -> torch.Tensor:
    """Tip poses [B, 4, 4] from Pinocchio (continuous joints take (cos, sin) there)."""
    model = pin.buildModelFromXML(urdf)
    data = model.createData()
    frame = model.getFrameId(tip)
    poses = []
    for row in q.tolist():
        values = []
        for joint, value in zip(model.joints[1:], row, strict=True):
            values += [math.cos(value), math.sin(value)] if joint.nq == 2 else [value]
        pin.framesForwardKinematics(model, data, np.array(values))
        poses.append(data.oMf[frame].homogeneous.copy())
    return torch.tensor(np.stack(poses))


ARMS = {
    "human-right": lambda: HumanArm(side="right"),
    "human-left": lambda: HumanArm(side="left", stature=1.6),
    "pr2": lambda: PR2Arm(torso=0.1),
}


@pytest.mark.parametrize("name", ARMS)
def test_forward_matches_pinocchio_loading_the_urdf(name):
    arm = ARMS[name]()
    q = random_configurations(arm.sampling_limits, 200, seed=1)
    expected = pinocchio_forward(arm.urdf, arm.tip, q)
    # pytorch-kinematics parses URDF numbers as float32, hence ~1e-7.
    torch.testing.assert_close(arm.forward(q), expected, atol=1e-6, rtol=0)


@pytest.mark.parametrize("name", ARMS)
def test_forward_matches_a_fresh_pytorch_kinematics_chain(name):
    arm = ARMS[name]()
    chain = pk.build_serial_chain_from_urdf(arm.urdf.encode(), arm.tip, arm.root).to(dtype=torch.float64)
    q = random_configurations(arm.sampling_limits, 100, seed=2)
    torch.testing.assert_close(arm.forward(q), chain.forward_kinematics(q).get_matrix(), atol=1e-12, rtol=0)


@pytest.mark.parametrize("name", ARMS)
def test_every_link_frame_matches_pytorch_kinematics(name):
    """The compiled kernel against the library's own forward kinematics of the same chain, frame by frame."""
    arm = ARMS[name]()
    chain = pk.build_serial_chain_from_urdf(arm.urdf.encode(), arm.tip, arm.root).to(dtype=torch.float64)
    q = random_configurations(arm.sampling_limits, 300, seed=3)
    expected = chain.forward_kinematics(q, end_only=False)
    frames = arm.frames(q.reshape(3, 100, 7))
    assert list(frames) == list(expected)
    for name, frame in frames.items():
        assert frame.shape == (3, 100, 4, 4)
        torch.testing.assert_close(frame.reshape(300, 4, 4), expected[name].get_matrix(), atol=1e-12, rtol=0)


def test_forward_keeps_batch_shape_and_dtype(right_arm):
    q = torch.zeros(3, 2, 7, dtype=torch.float32)
    pose = right_arm.forward(q)
    assert pose.shape == (3, 2, 4, 4) and pose.dtype == torch.float32


def test_human_arm_hangs_down_at_zero_with_palm_towards_the_body(right_arm):
    arm = right_arm
    pose = arm.forward(torch.zeros(7, dtype=torch.float64))
    reach = arm.upper_arm + arm.forearm + 0.4 * arm.hand
    torch.testing.assert_close(pose[:3, 3], torch.tensor([0.0, 0.2 * arm.hand, -reach], dtype=torch.float64))
    fingers, palm_normal = pose[:3, 0], pose[:3, 2]
    torch.testing.assert_close(fingers, torch.tensor([0.0, 0.0, -1.0], dtype=torch.float64))
    torch.testing.assert_close(palm_normal, torch.tensor([0.0, 1.0, 0.0], dtype=torch.float64))


@pytest.mark.parametrize(
    ("joint", "degrees", "direction"),
    [
        (0, 90.0, (1.0, 0.0, 0.0)),  # flexion raises the arm forwards
        (0, -45.0, (-1.0, 0.0, -1.0)),  # extension takes it back
        (1, 90.0, (0.0, -1.0, 0.0)),  # abduction raises the right arm to the right
    ],
)
def test_shoulder_signs_are_anatomical(right_arm, joint, degrees, direction):
    q = torch.zeros(7, dtype=torch.float64)
    q[joint] = math.radians(degrees)
    wrist = right_arm.forward(q)[:3, 3]
    expected = torch.tensor(direction, dtype=torch.float64)
    cosine = torch.dot(wrist, expected) / (wrist.norm() * expected.norm())
    assert cosine > 0.99


def test_elbow_flexion_brings_the_forearm_forward_and_internal_rotation_across_the_body(right_arm):
    q = torch.zeros(7, dtype=torch.float64)
    q[3] = math.pi / 2
    forward = right_arm.forward(q)[:3, 3]
    assert forward[0] > right_arm.forearm and abs(forward[2]) < right_arm.upper_arm + 0.05
    q[2] = math.radians(60)
    across = right_arm.forward(q)[:3, 3]
    assert across[1] > forward[1] + 0.1  # towards +y, the body's midline for a right arm


@pytest.mark.parametrize("stature", [1.5, 1.9])
def test_left_arm_is_the_mirror_image_of_the_right(stature):
    right, left = HumanArm(stature, "right"), HumanArm(stature, "left")
    q = random_configurations(right.joint_limits, 300, seed=3)
    mirror = torch.diag(torch.tensor([1.0, -1.0, 1.0], dtype=torch.float64))
    right_pose, left_pose = right.forward(q), left.forward(q)
    torch.testing.assert_close(left_pose[:, :3, 3], right_pose[:, :3, 3] @ mirror, atol=1e-6, rtol=0)
    # The palm frame stays right-handed: x (fingers) and z (palm normal) mirror, y = z x x follows.
    torch.testing.assert_close(left_pose[:, :3, :3], mirror @ right_pose[:, :3, :3] @ mirror, atol=1e-6, rtol=0)


def test_segment_lengths_follow_stature():
    arm = HumanArm(stature=2.0)
    assert (arm.upper_arm, arm.forearm, arm.hand) == pytest.approx((0.372, 0.292, 0.216))
    assert (arm.shoulder_height, arm.shoulder_width) == pytest.approx((1.636, 0.518))
    assert arm.within_limits(arm.rest)


def test_pr2_forward_matches_the_published_link_offsets():
    torso = 0.2
    arm = PR2Arm(torso=torso)
    shoulder_z = 0.739675 + torso
    zero = arm.forward(torch.zeros(7, dtype=torch.float64))
    torch.testing.assert_close(
        zero[:3, 3], torch.tensor([-0.05 + 0.1 + 0.4 + 0.321 + 0.18, -0.188, shoulder_z], dtype=torch.float64)
    )
    q = torch.zeros(7, dtype=torch.float64)
    q[1] = math.pi / 2  # shoulder lift about +y points the arm straight down
    down = arm.forward(q)[:3, 3]
    torch.testing.assert_close(
        down, torch.tensor([0.05, -0.188, shoulder_z - (0.4 + 0.321 + 0.18)], dtype=torch.float64), atol=1e-6, rtol=0
    )
    q = torch.zeros(7, dtype=torch.float64)
    q[0] = -math.pi / 2  # pan about +z turns the arm to the robot's right
    side = arm.forward(q)[:3, 3]
    torch.testing.assert_close(
        side, torch.tensor([-0.05, -0.188 - (0.1 + 0.901), shoulder_z], dtype=torch.float64), atol=1e-6, rtol=0
    )


def test_pr2_limits_and_joints_are_those_of_pr2_description(pr2):
    assert pr2.joint_names[0] == "r_shoulder_pan_joint" and pr2.joint_names[-1] == "r_wrist_roll_joint"
    assert pr2.joint_limits[0].tolist() == [-2.2854, 0.7146]
    assert pr2.joint_limits[3].tolist() == [-2.3213, 0.0]
    assert pr2.continuous.tolist() == [False, False, False, False, True, False, True]
    assert torch.isinf(pr2.joint_limits[4]).all()
