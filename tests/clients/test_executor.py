"""The PR2 executor on the arm model of the planner's PR2 URDF: the model, the configuration checks, and the
trajectory."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from clients import executor
from clients.executor import OPEN, ExecutionError, Keys, Motion, arm_model, check_configuration, prepare
from clients.messages import Duration, Header, JointState, JointTrajectory, PoseStamped
from kinematics import PR2Arm
from kinematics.pr2 import TORSO_LIFT_XYZ
from service.runtime.planning import run_plan
from service.wire import Plan, PlanRequest
from tests.zenoh_live import TINY_PLAN

URDF = PR2Arm(torso=0.2).urdf  # what the planner serves (GET /v1/models/pr2.urdf, handover/v1/models/pr2.urdf)
ARM = arm_model(URDF)
JOINT_NAMES = ARM.joint_names
LOWER, UPPER, VELOCITY_LIMITS = ARM.lower, ARM.upper, ARM.velocity_limits
REST = [-0.5, 0.3, -1.0, -1.2, 0.5, -0.8, 0.2]  # a configuration well inside the limits
# The PR2's state as a robot publishes it: more joints than the arm's, in another order.
STATE = JointState(name=["torso_lift_joint", *reversed(JOINT_NAMES)], position=[0.2, *reversed(REST)])
MOTION = Motion()


@pytest.fixture(scope="module")
def plan() -> Plan:
    return run_plan(PlanRequest.model_validate(TINY_PLAN)).plans[0]


def within_limits(q: np.ndarray) -> bool:
    return bool(((q >= LOWER) & (q <= UPPER)).all())


def arm(prepared: executor.Prepared) -> JointTrajectory:
    message = prepared.publications[0].message
    assert isinstance(message, JointTrajectory)
    return message


def test_the_arm_model_comes_from_the_urdf_and_the_executor_keeps_no_copy(pr2):
    assert tuple(pr2.joint_names) == JOINT_NAMES
    np.testing.assert_array_equal(np.stack([LOWER, UPPER], -1), pr2.joint_limits.numpy())
    assert not {"RIGHT_ARM", "TOOL_OFFSET", "JOINT_NAMES", "LOWER", "UPPER", "VELOCITY_LIMITS"} & set(vars(executor))


def test_forward_kinematics_and_jacobian_match_the_torch_model(pr2):
    generator = np.random.default_rng(0)
    low, high = np.where(np.isfinite(LOWER), LOWER, -math.pi), np.where(np.isfinite(UPPER), UPPER, math.pi)
    base_T_torso = np.eye(4)
    x, y, z = TORSO_LIFT_XYZ
    base_T_torso[:3, 3] = (x, y, z + pr2.torso)
    for q in generator.uniform(low, high, size=(20, 7)):
        pose, jacobian = ARM.forward(q)
        reference = pr2.forward(torch.tensor(q[None], dtype=torch.float64))[0].numpy()
        np.testing.assert_allclose(base_T_torso @ pose, reference, atol=1e-6)  # the torch chain's origins: float32
        step = 1e-7
        for i in range(7):
            moved, _ = ARM.forward(q + step * np.eye(7)[i])
            np.testing.assert_allclose((moved[:3, 3] - pose[:3, 3]) / step, jacobian[:3, i], atol=1e-5)


def test_configuration_checks():
    names = list(JOINT_NAMES)
    wrapped = check_configuration(ARM, names, [*REST[:4], 4.0, REST[5], -7.0], "q")
    assert wrapped[4] == pytest.approx(4.0 - 2 * math.pi) and wrapped[6] == pytest.approx(-7.0 + 2 * math.pi)
    problems = {
        "finite": (names, [math.nan, *REST[1:]]),
        "7 finite": (names, REST[:6]),
        "expected the joints": (list(reversed(names)), REST),
        "r_elbow_flex_joint = 0.1000 not in": (names, [*REST[:3], 0.1, *REST[4:]]),
    }
    for message, (joints, q) in problems.items():
        with pytest.raises(ExecutionError, match=message):
            check_configuration(ARM, joints, q, "q")
    edge = check_configuration(ARM, names, [*REST[:3], 1e-7, *REST[4:]], "q")  # within the slack: clipped
    assert edge[3] == 0.0


def test_the_limits_and_velocity_limits_are_the_urdfs(plan):
    """A URDF with a narrower elbow and slower joints: the executor checks and times against those."""
    elbow, velocity = 'lower="-2.3213" upper="0.0"', 'velocity="2.088"'
    assert elbow in URDF and velocity in URDF
    narrow = arm_model(URDF.replace(elbow, 'lower="-1.5" upper="-1.1"'))
    with pytest.raises(ExecutionError, match=r"r_elbow_flex_joint = -1.0000 not in \[-1.5, -1.1\]"):
        check_configuration(narrow, JOINT_NAMES, [*REST[:3], -1.0, *REST[4:]], "q")
    slow = arm_model(URDF.replace(velocity, 'velocity="0.5"'))
    assert slow.velocity_limits[0] == 0.5
    fast_end = arm(prepare(ARM, plan, STATE)).points[-1].time_from_start.to_seconds()
    trajectory = arm(prepare(slow, plan, STATE))
    velocities = np.array([p.velocities for p in trajectory.points])
    assert (np.abs(velocities[:, 0]) <= MOTION.velocity_scale * 0.5 + 1e-9).all()
    assert trajectory.points[-1].time_from_start.to_seconds() >= fast_end


def test_the_trajectory_goes_from_the_current_state_through_the_pre_handover_pose_to_the_plan(plan):
    prepared = prepare(ARM, plan, STATE)
    publications = prepared.publications
    trajectory = arm(prepared)
    assert trajectory.joint_names == list(JOINT_NAMES)
    positions = np.array([p.positions for p in trajectory.points])
    velocities = np.array([p.velocities for p in trajectory.points])
    accelerations = np.array([p.accelerations for p in trajectory.points])
    times = np.array([p.time_from_start.to_seconds() for p in trajectory.points])
    assert times[0] == 0.0 and (np.diff(times) > 0).all() and (np.diff(times) <= MOTION.point_spacing_s + 1e-9).all()
    np.testing.assert_allclose(positions[0], REST)
    assert not velocities[0].any() and not velocities[-1].any()
    goal = np.array(plan.robot_q)
    np.testing.assert_allclose(executor.wrap(ARM, positions[-1]), goal, atol=1e-9)
    assert all(within_limits(q) for q in positions)
    assert (np.abs(velocities) <= MOTION.velocity_scale * VELOCITY_LIMITS + 1e-9).all()
    assert (np.abs(np.diff(positions, axis=0)) <= np.diff(times)[:, None] * VELOCITY_LIMITS).all()
    assert (np.abs(accelerations) <= MOTION.acceleration + 1e-9).all()
    # The pre-handover pose: the one stop between the ends, with the tool backed off along its approach axis.
    stops = [i for i in range(1, len(times) - 1) if not velocities[i].any()]
    assert len(stops) == 1
    handover, _ = ARM.forward(goal)
    before, _ = ARM.forward(positions[stops[0]])
    np.testing.assert_allclose(before[:3, 3], handover[:3, 3] - MOTION.approach_m * handover[:3, 0], atol=1e-4)
    np.testing.assert_allclose(before[:3, :3], handover[:3, :3], atol=1e-3)
    pose, release = publications[1:]
    assert (
        [p.key for p in publications]
        == [Keys().arm, Keys().pose, Keys().gripper]
        == [
            "pr2/r_arm_controller/command",
            "pr2/handover_pose",
            "pr2/r_gripper_controller/command",
        ]
    )
    assert pose.after_s == 0.0 and pose.message == PoseStamped(header=Header(frame_id="world"), pose=plan.world_T_tool)
    assert release.message == OPEN and release.after_s == pytest.approx(times[-1] + MOTION.release_delay_s)


def test_continuous_joints_turn_the_short_way(plan):
    goal = plan.robot_q
    assert goal is not None
    start = [*goal[:4], goal[4] + 2 * math.pi - 0.2, *goal[5:]]  # the forearm roll 0.2 rad short of a full turn
    state = JointState(name=list(JOINT_NAMES), position=start)
    trajectory = arm(prepare(ARM, plan, state, Motion(approach_m=0.0)))
    rolls = [p.positions[4] for p in trajectory.points]
    assert rolls[0] == pytest.approx(executor.wrap(ARM, np.array(start))[4])
    assert max(rolls) - min(rolls) == pytest.approx(0.2, abs=1e-9)
    np.testing.assert_allclose(executor.wrap(ARM, np.array(trajectory.points[-1].positions)), goal, atol=1e-9)


def test_unusable_plans_and_states_are_refused(plan):
    with pytest.raises(ExecutionError, match="no PR2 configuration"):
        prepare(ARM, plan.model_copy(update={"robot_q": None}), STATE)
    with pytest.raises(ExecutionError, match="no position of"):
        prepare(ARM, plan, JointState(name=list(JOINT_NAMES[:6]), position=REST[:6]))
    with pytest.raises(ExecutionError, match="the current joint state: outside the joint limits"):
        prepare(ARM, plan, JointState(name=list(JOINT_NAMES), position=[1.0, *REST[1:]]))
    with pytest.raises(
        ExecutionError, match=r"the plan: expected the joints \['r_shoulder_pan_joint'.*got \['l_shoulder_pan_joint'"
    ):
        prepare(
            ARM, plan.model_copy(update={"robot_joint_names": ["l" + n[1:] for n in plan.robot_joint_names]}), STATE
        )
    with pytest.raises(ValueError, match="7 names but 6 positions"):
        JointState(name=list(JOINT_NAMES), position=REST[:6])


def test_durations_are_whole_seconds_and_nanoseconds():
    assert Duration.from_seconds(2.75) == Duration(secs=2, nsecs=750_000_000)
    assert Duration.from_seconds(1.9999999999).to_seconds() == 2.0
