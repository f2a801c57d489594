"""The executor's check of its trajectory against the person: the PR2's capsules read from the URDF are the
planner's, the gaps are the planner's at the handover, and a trajectory through the person is refused."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from clients.clearance import Closest, closest_along, person_capsules, pose_matrix, robot_capsules, samples
from clients.executor import ExecutionError, Motion, arm_model, check_configuration, prepare, trajectory_clearance
from clients.messages import JointState, JointTrajectory
from clients.urdf import read_chain
from kinematics import PR2Arm
from service.core.collision import robot_capsules as planner_capsules
from service.runtime.planning import run_plan
from service.wire import Capsule, Plan, PlannedPosition, PlanRequest
from tests.zenoh_live import TINY_PLAN

URDF = PR2Arm(torso=0.2).urdf
ARM = arm_model(URDF)
REST = [-0.5, 0.3, -1.0, -1.2, 0.5, -0.8, 0.2]
STATE = JointState(name=list(ARM.joint_names), position=REST)


@pytest.fixture(scope="module")
def plan() -> Plan:
    return run_plan(PlanRequest.model_validate(TINY_PLAN)).plans[0]


def test_the_pr2_capsules_from_the_urdf_are_the_planners():
    ours = robot_capsules(ARM)
    planner = planner_capsules(0.2).of(set(ours.links))
    assert ours.links == planner.links
    np.testing.assert_allclose(ours.start, planner.start.numpy(), atol=1e-12)
    np.testing.assert_allclose(ours.end, planner.end.numpy(), atol=1e-12)
    np.testing.assert_allclose(ours.radius, planner.radius.numpy(), atol=1e-12)


def test_link_poses_are_the_forward_kinematics_of_each_link():
    q = np.random.default_rng(0).uniform(-1.0, 0.0, (5, 7))
    poses = ARM.link_poses(q)
    for i in range(5):
        np.testing.assert_allclose(poses[ARM.tip][i], ARM.forward(q[i])[0], atol=1e-12)
    reference = PR2Arm(torso=0.2).chain(torch.float64).forward_kinematics(torch.tensor(q), end_only=False)
    base_T_torso = reference["torso_lift_link"].get_matrix().numpy()
    for link in ("r_elbow_flex_link", "r_forearm_roll_link", "r_wrist_roll_link"):
        expected = np.linalg.inv(base_T_torso) @ reference[link].get_matrix().numpy()
        np.testing.assert_allclose(poses[link], expected, atol=1e-6)  # pytorch-kinematics' origins are float32


def test_the_trajectory_is_checked_and_its_closest_pair_is_the_planners_at_the_handover(plan):
    assert plan.body_clearance == 0.03 and plan.closest is not None and plan.person_capsules
    prepared = prepare(ARM, plan, STATE)
    arm_trajectory = prepared.publications[0].message
    assert isinstance(arm_trajectory, JointTrajectory)
    closest = trajectory_clearance(ARM, plan, arm_trajectory, Motion())
    assert closest is not None and closest.distance >= 0.03
    assert prepared.closest == closest  # what the executor reports along with its publications
    goal = check_configuration(ARM, plan.robot_joint_names, plan.robot_q or [], "plan")
    at_handover = closest_at(plan, goal)
    assert at_handover.robot_link == plan.closest.robot_link and at_handover.person_link == plan.closest.person_link
    assert at_handover.distance == pytest.approx(plan.closest.distance, abs=1e-6)  # the planner's float32 chain
    assert closest.distance <= at_handover.distance + 1e-12  # the trajectory ends at the handover


def closest_at(plan: Plan, q: np.ndarray) -> Closest:
    """The client's closest pair with the arm at q alone."""
    root_T_tool, _ = ARM.forward(q)
    person, unchecked = person_capsules(plan.person_capsules)
    world_T_root = pose_matrix(plan.world_T_tool) @ np.linalg.inv(root_T_tool)
    overall, _ = closest_along(ARM, robot_capsules(ARM), world_T_root, person, unchecked, np.zeros(1), q[None], 0.0)
    return overall


def test_a_trajectory_that_sweeps_through_the_person_is_refused_naming_the_pair_and_the_time(plan):
    arm_trajectory = prepare(ARM, plan, STATE).publications[0].message
    assert isinstance(arm_trajectory, JointTrajectory)
    times, q = samples(arm_trajectory, 0.02)
    # The person's torso (a capsule of the plan's) moved to where the gripper is halfway along the trajectory.
    middle = len(times) // 2
    root_T_tool, _ = ARM.forward(check_configuration(ARM, plan.robot_joint_names, plan.robot_q or [], "plan"))
    world_T_root = pose_matrix(plan.world_T_tool) @ np.linalg.inv(root_T_tool)
    tool = (world_T_root @ ARM.link_poses(q[[middle]])[ARM.tip][0])[:3, 3]
    low, high = (PlannedPosition(x=tool[0], y=tool[1], z=tool[2] + dz) for dz in (-0.05, 0.05))
    torso = Capsule(link="torso", start=low, end=high, radius=0.03)
    swept = plan.model_copy(update={"person_capsules": [*plan.person_capsules, torso]})
    with pytest.raises(ExecutionError, match=r"within -?\d\.\d{3} m of the person \(clearance 0.03 m\) at") as error:
        prepare(ARM, swept, STATE)
    message = str(error.value)
    assert "the person's torso" in message
    refused_at = float(message.split(" at ")[1].split(" s")[0])
    assert 0 < refused_at < times[middle] + 1e-9  # the first time it comes closer, on the way, not at the end


def test_what_cannot_be_checked_is_refused_and_no_clearance_checks_nothing(plan):
    arm_trajectory = prepare(ARM, plan, STATE).publications[0].message
    assert isinstance(arm_trajectory, JointTrajectory)
    bare = plan.model_copy(update={"person_capsules": []})
    with pytest.raises(ExecutionError, match="no capsules of the person"):
        prepare(ARM, bare, STATE)
    meshed = arm_model(URDF.replace('<cylinder radius="0.05"', '<mesh filename="forearm.stl"/><x radius="0.05"'))
    with pytest.raises(ExecutionError, match=r"link 'r_forearm_roll_link'.s collision is a mesh"):
        prepare(meshed, plan, STATE)
    unchecked = plan.model_copy(update={"body_clearance": None})
    assert trajectory_clearance(ARM, unchecked, arm_trajectory, Motion()) is None
    assert trajectory_clearance(ARM, unchecked, arm_trajectory, Motion(clearance_m=0.01)) is not None
    assert read_chain(URDF, "torso_lift_link", "r_gripper_tool_frame").links[0].name == "torso_lift_link"
