"""The robot side's URDF reader (`clients.urdf`): its chains and forward kinematics against pytorch-kinematics and
Pinocchio loading the same URDFs, a PR2-shaped robot_description, and its errors."""

from __future__ import annotations

import math
import re

import numpy as np
import pinocchio as pin
import pytest
import torch

from clients.executor import ROOT, TIP, arm_model
from clients.urdf import Chain, UrdfError, matrix_rpy, read_chain, rpy_matrix
from kinematics import PR2Arm
from kinematics import pr2 as pr2_model
from kinematics.urdf import JointSpec, emit_urdf


def random_q(chain: Chain, count: int, seed: int) -> np.ndarray:
    """Configurations within the limits, continuous joints over two turns."""
    low = np.where(chain.continuous, -2 * math.pi, chain.lower)
    high = np.where(chain.continuous, 2 * math.pi, chain.upper)
    return np.random.default_rng(seed).uniform(low, high, size=(count, chain.dof))


def as_float32_origins(urdf: str) -> str:
    """The URDF with its origins rounded to float32, as pytorch-kinematics 0.10 reads them (DESIGN.md)."""

    def rounded(match: re.Match[str]) -> str:
        values = " ".join(repr(float(np.float32(float(v)))) for v in match.group(2).split())
        return f'{match.group(1)}="{values}"'

    return re.sub(r'(xyz|rpy)="([^"]*)"', rounded, urdf)


def pinocchio_pose(urdf: str, root: str, tip: str, chain: Chain, q: np.ndarray) -> np.ndarray:
    """`tip` in `root` from Pinocchio (float64 parsing), the chain's joints at `q` and every other joint at 0."""
    model = pin.buildModelFromXML(urdf)
    data = model.createData()
    by_name = dict(zip(chain.joint_names, q.tolist(), strict=True))
    values: list[float] = []
    for name, joint in zip(list(model.names)[1:], model.joints[1:], strict=True):
        value = by_name.get(name, 0.0)
        values += [math.cos(value), math.sin(value)] if joint.nq == 2 else [value]
    pin.framesForwardKinematics(model, data, np.array(values))
    world_T_root = data.oMf[model.getFrameId(root)].homogeneous
    world_T_tip = data.oMf[model.getFrameId(tip)].homogeneous
    return np.linalg.inv(world_T_root) @ world_T_tip


@pytest.mark.parametrize("torso", [0.0, 0.2, 0.33])
def test_forward_of_the_emitted_pr2_urdf_agrees_with_pytorch_kinematics(torso):
    arm = PR2Arm(torso=torso)
    q = random_q(read_chain(arm.urdf, arm.root, arm.tip), 200, seed=int(torso * 100))
    reference = arm.forward(torch.tensor(q, dtype=torch.float64)).numpy()
    # The same numbers as pytorch-kinematics' chain (it parses origins as float32): only the kinematics differ.
    chain = read_chain(as_float32_origins(arm.urdf), arm.root, arm.tip)
    poses = np.stack([chain.forward(row)[0] for row in q])
    np.testing.assert_allclose(poses, reference, atol=1e-9, rtol=0)
    # The exact URDF text, read in float64: within pytorch-kinematics' float32 rounding, and to 1e-9 of Pinocchio.
    exact = read_chain(arm.urdf, arm.root, arm.tip)
    poses = np.stack([exact.forward(row)[0] for row in q])
    np.testing.assert_allclose(poses, reference, atol=1e-6, rtol=0)
    for row, pose in zip(q[:20], poses[:20], strict=True):
        np.testing.assert_allclose(pose, pinocchio_pose(arm.urdf, arm.root, arm.tip, exact, row), atol=1e-9, rtol=0)


def test_the_arm_model_is_the_urdfs_chain_from_the_torso_with_the_exact_numbers(pr2):
    arm = arm_model(pr2.urdf)
    assert (arm.root, arm.tip) == (ROOT, TIP) == ("torso_lift_link", "r_gripper_tool_frame")
    assert arm.joint_names == tuple(pr2.joint_names)
    np.testing.assert_array_equal(np.stack([arm.lower, arm.upper], -1), pr2.joint_limits.numpy())
    assert arm.velocity_limits.tolist() == [velocity for *_, velocity in pr2_model.RIGHT_ARM]
    assert arm.joints[0].xyz == pr2_model.SHOULDER_XYZ and arm.joints[0].rpy == (0.0, 0.0, 0.0)
    assert arm.continuous.tolist() == [False] * 4 + [True, False, True]
    np.testing.assert_array_equal(arm.tip_origin[:3, 3], [pr2_model.TOOL_OFFSET, 0.0, 0.0])
    # From base_link, the torso's fixed joint is composed into the first joint's origin.
    base_T_torso = read_chain(pr2.urdf, "base_link", ROOT)
    assert base_T_torso.dof == 0
    full = read_chain(pr2.urdf, "base_link", TIP)
    for q in random_q(arm, 10, seed=3):
        np.testing.assert_allclose(base_T_torso.forward([])[0] @ arm.forward(q)[0], full.forward(q)[0], atol=1e-12)


def test_the_jacobian_is_the_derivative_of_the_tool_position(pr2):
    arm = arm_model(pr2.urdf)
    step = 1e-7
    for q in random_q(arm, 10, seed=4):
        pose, jacobian = arm.forward(q)
        for i in range(arm.dof):
            moved, _ = arm.forward(q + step * np.eye(arm.dof)[i])
            np.testing.assert_allclose((moved[:3, 3] - pose[:3, 3]) / step, jacobian[:3, i], atol=1e-5)
            turn = moved[:3, :3] @ pose[:3, :3].T
            spin = 0.5 * np.array([turn[2, 1] - turn[1, 2], turn[0, 2] - turn[2, 0], turn[1, 0] - turn[0, 1]])
            np.testing.assert_allclose(spin / step, jacobian[3:, i], atol=1e-5)


# A chain with what the PR2's own URDF does not exercise: fixed joints with rotations between the moving ones,
# rotated origins, unaligned axes that are not unit vectors, and a sub-chain that starts below the URDF's root.
TWISTED = [
    JointSpec("a", "base", "l1", "revolute", (0.1, 0.2, 0.3), (0.3, -0.2, 0.5), (1.0, 2.0, 2.0), -2.0, 2.5),
    JointSpec("f1", "l1", "l1b", "fixed", (0.0, 0.05, 0.1), (math.pi / 2, 0.1, -0.4)),
    JointSpec("f2", "l1b", "l1c", "fixed", (0.2, 0.0, 0.0), (0.0, 0.0, math.pi)),
    JointSpec("b", "l1c", "l2", "continuous", (0.0, 0.0, 0.25), (-0.7, 0.2, 0.0), (0.0, -3.0, 0.0)),
    JointSpec("c", "l2", "l3", "revolute", (0.3, -0.1, 0.0), (0.0, math.pi / 2, 0.3), (0.6, 0.0, -0.8), -1.0, 1.0),
    JointSpec("tool", "l3", "tip", "fixed", (0.15, 0.01, -0.02), (0.2, 0.3, 0.4)),
]


@pytest.mark.parametrize("root", ["base", "l1b"])
def test_fixed_joints_rotated_origins_and_unaligned_axes_agree_with_pinocchio(root):
    urdf = emit_urdf("twisted", "base", TWISTED)
    chain = read_chain(urdf, root, "tip")
    assert chain.joint_names == (("a", "b", "c") if root == "base" else ("b", "c"))
    assert all(np.linalg.norm(joint.axis) == pytest.approx(1.0, abs=1e-15) for joint in chain.joints)
    for q in random_q(chain, 50, seed=5):
        np.testing.assert_allclose(chain.forward(q)[0], pinocchio_pose(urdf, root, "tip", chain, q), atol=1e-9)


def test_composed_origins_are_given_as_xyz_and_rpy():
    chain = read_chain(emit_urdf("twisted", "base", TWISTED), "base", "tip")
    b = chain.joints[1]
    np.testing.assert_allclose(rpy_matrix(b.rpy), b.origin[:3, :3], atol=1e-15)
    np.testing.assert_allclose(b.xyz, b.origin[:3, 3], atol=0)
    for rpy in [(0.3, -0.2, 0.5), (0.1, math.pi / 2, -0.4), (-1.0, -math.pi / 2, 2.0), (3.0, 1.2, -3.0)]:
        np.testing.assert_allclose(rpy_matrix(matrix_rpy(rpy_matrix(rpy))), rpy_matrix(rpy), atol=1e-12)


PR2_BASE = """<?xml version="1.0"?>
<robot name="pr2" xmlns:xacro="http://ros.org/wiki/xacro">
  <link name="base_footprint"/>
  <link name="base_link"><visual><geometry><box size="0.6 0.6 0.3"/></geometry></visual></link>
  <joint name="base_footprint_joint" type="fixed">
    <origin xyz="0 0 0.051" rpy="0 0 0"/><parent link="base_footprint"/><child link="base_link"/>
  </joint>
  <link name="torso_lift_link"/>
  <joint name="torso_lift_joint" type="TORSO">
    <axis xyz="0 0 1"/><limit lower="0.0" upper="0.33" effort="10000" velocity="0.013"/>
    <safety_controller k_velocity="2000000" soft_lower_limit="0.0115" soft_upper_limit="0.325" k_position="100"/>
    <origin xyz="-0.05 0 0.739675" rpy="0 0 0"/><parent link="base_link"/><child link="torso_lift_link"/>
  </joint>
"""
PR2_JOINT = """  <link name="{child}"><inertial><mass value="1.0"/></inertial></link>
  <joint name="{name}" type="{kind}">
    <axis xyz="{axis}"/><limit {bounds}effort="30" velocity="{velocity}"/>
    <safety_controller k_position="100" k_velocity="10"/><calibration rising="0.0"/><dynamics damping="10.0"/>
    <origin xyz="{xyz}" rpy="0 0 0"/><parent link="{parent}"/><child link="{child}"/>
  </joint>
  <transmission name="{name}_trans"><actuator name="{name}_motor"/><joint name="{name}"/></transmission>
"""
PR2_FIXED = """  <link name="{child}"/>
  <joint name="{child}_joint" type="fixed"><parent link="{parent}"/><child link="{child}"/></joint>
"""
PR2_TOOL = """  <link name="r_gripper_tool_frame"/>
  <joint name="r_gripper_tool_joint" type="fixed">
    <origin xyz="0.18 0 0" rpy="0 0 0"/><parent link="{parent}"/><child link="r_gripper_tool_frame"/>
  </joint>
  <gazebo reference="r_gripper_tool_frame"><turnGravityOff>true</turnGravityOff></gazebo>
</robot>
"""
# The PR2's fixed links after the rolls; the next moving joint (or the tool) hangs from them.
PR2_FIXED_AFTER = {
    "r_upper_arm_roll_joint": "r_upper_arm_link",
    "r_forearm_roll_joint": "r_forearm_link",
    "r_wrist_roll_joint": "r_gripper_palm_link",
}


def pr2_description(torso: str = "prismatic") -> str:
    """A URDF shaped as the PR2's robot_description (xacro output): a prismatic torso above the chain, fixed
    links between the arm's moving ones, inertials, safety controllers, transmissions naming joints, gazebo tags."""
    parts, parent = [PR2_BASE.replace("TORSO", torso)], "torso_lift_link"
    for name, child, xyz, axis, limits, velocity in pr2_model.RIGHT_ARM:
        kind = "continuous" if limits is None else "revolute"
        bounds = "" if limits is None else f'lower="{limits[0]}" upper="{limits[1]}" '
        numbers = {"xyz": " ".join(map(str, xyz)), "axis": " ".join(map(str, axis))}
        parts.append(
            PR2_JOINT.format(
                name=name, child=child, kind=kind, bounds=bounds, velocity=velocity, parent=parent, **numbers
            )
        )
        parent = child
        if name in PR2_FIXED_AFTER:
            parts.append(PR2_FIXED.format(child=PR2_FIXED_AFTER[name], parent=parent))
            parent = PR2_FIXED_AFTER[name]
    parts.append(PR2_TOOL.format(parent=parent))
    return "".join(parts)


def test_a_pr2_robot_description_gives_the_same_arm_model(pr2):
    urdf = pr2_description()
    arm, emitted = arm_model(urdf), arm_model(pr2.urdf)
    assert arm.joint_names == emitted.joint_names
    for name in ("lower", "upper", "velocity_limits", "continuous"):
        np.testing.assert_array_equal(getattr(arm, name), getattr(emitted, name))
    for q in random_q(arm, 20, seed=6):
        pose, jacobian = arm.forward(q)
        expected_pose, expected_jacobian = emitted.forward(q)
        np.testing.assert_allclose(pose, expected_pose, atol=1e-15)
        np.testing.assert_allclose(jacobian, expected_jacobian, atol=1e-15)


ARM = emit_urdf("arm", "base", [JointSpec("j", "base", "tip", "revolute", axis=(0.0, 1.0, 0.0), lower=-1, upper=1)])


def replaced(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new)


BAD = {
    "malformed XML": ("<robot name='x'><link name='base'></robot>", "base", "tip"),
    "expected a <robot> document, got <sdf>": ("<sdf/>", "base", "tip"),
    "no link 'nowhere' \\(the chain's root\\)": (ARM, "nowhere", "tip"),
    "no link 'nowhere' \\(the chain's tip\\)": (ARM, "base", "nowhere"),
    "no chain from link 'tip' to link 'base'": (ARM, "tip", "base"),
    "joint 'j': type 'prismatic' is not supported \\(only revolute, continuous, fixed\\)": (
        replaced(ARM, 'type="revolute"', 'type="prismatic"'),
        "base",
        "tip",
    ),
    "type 'hinge' \\(no URDF joint type\\) is not supported": (
        replaced(ARM, 'type="revolute"', 'type="hinge"'),
        "base",
        "tip",
    ),
    "joint 'j': a revolute joint needs <limit": (re.sub(r"<limit [^>]*/>", "", ARM), "base", "tip"),
    "joint 'j': expected 3 finite numbers in xyz=, got '0.0 0.0'": (
        replaced(ARM, 'origin xyz="0.0 0.0 0.0"', 'origin xyz="0.0 0.0"'),
        "base",
        "tip",
    ),
    "joint 'j': expected 3 finite numbers in rpy=, got '0 nan 0'": (
        replaced(ARM, 'rpy="0.0 0.0 0.0"', 'rpy="0 nan 0"'),
        "base",
        "tip",
    ),
    "joint 'j': the axis is zero": (replaced(ARM, '<axis xyz="0.0 1.0 0.0"', '<axis xyz="0 0 0"'), "base", "tip"),
    "joint 'j': expected a number in velocity=, got 'fast'": (
        replaced(ARM, 'velocity="1.0"', 'velocity="fast"'),
        "base",
        "tip",
    ),
    "joint 'j': expected finite limits with lower <= upper": (
        replaced(ARM, 'lower="-1"', 'lower="2"'),
        "base",
        "tip",
    ),
    "joint 'j': mimic joints are not supported": (
        replaced(ARM, "</joint>", '<mimic joint="other"/></joint>'),
        "base",
        "tip",
    ),
    "link 'tip' is already the child of joint 'j'": (
        replaced(
            ARM, "</robot>", '<joint name="k" type="fixed"><parent link="base"/><child link="tip"/></joint></robot>'
        ),
        "base",
        "tip",
    ),
}


@pytest.mark.parametrize("message", BAD)
def test_unusable_urdfs_raise_errors_naming_the_problem(message):
    urdf, root, tip = BAD[message]
    with pytest.raises(UrdfError, match=message):
        read_chain(urdf, root, tip)


def test_a_joint_the_reader_does_not_support_is_fine_outside_the_chain():
    urdf = pr2_description()
    assert arm_model(urdf).dof == 7  # the prismatic torso is above torso_lift_link
    with pytest.raises(UrdfError, match="joint 'torso_lift_joint': type 'prismatic' is not supported"):
        read_chain(urdf, "base_link", TIP)
    assert read_chain(pr2_description(torso="fixed"), "base_footprint", TIP).dof == 7


def test_continuous_joints_without_a_limit_have_no_velocity_limit_and_forward_checks_its_input():
    urdf = emit_urdf("arm", "base", [JointSpec("j", "base", "tip", "continuous")])
    chain = read_chain(re.sub(r"<limit [^>]*/>", "", urdf), "base", "tip")
    assert chain.joints[0].limits is None and chain.velocity_limits.tolist() == [math.inf]
    with pytest.raises(ValueError, match="expected 1 joint values"):
        chain.forward([0.0, 1.0])
