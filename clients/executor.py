"""Executing a plan on the PR2's right arm: check the planned configuration, move there through a pre-handover
pose, then open the gripper; the commands are ROS-shaped JSON on zenoh keys (or printed, in a dry run).

- The plan's configuration must be finite, of the 7 right-arm joints in the PR2's order and within the joint
  limits (1e-6 rad of slack, then clipped); the continuous forearm and wrist rolls are wrapped into [-pi, pi).
- Pre-handover pose: the handover pose with the tool backed off `approach_m` along its approach axis (x of
  `r_gripper_tool_frame`), solved by damped least squares from the handover configuration with the arm's forward
  kinematics here, so that the last stretch is a short straight approach to the person, not a sweep (half or a
  quarter of `approach_m` where the joint limits allow no more; ExecutionError if they allow none).
- Time scaling: each segment (current state -> pre-handover -> handover) is a minimum-jerk (quintic) profile in
  joint space from rest to rest, as short as lets every joint stay within `velocity_scale` of its velocity limit
  and `acceleration` (the URDF gives no acceleration limits); continuous joints go the short way round.
- The gripper opens (`Pr2GripperCommand`, 8 cm, no effort limit) `release_delay_s` after the arm arrives.

There is no collision checking: the executor knows nothing of the scene. numpy only, no torch.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import zenoh
from pydantic import ValidationError

from clients.messages import Duration, JointState, JointTrajectory, JointTrajectoryPoint, Pr2GripperCommand
from service.wire import Plan, Strict

# The PR2's right arm as in `kinematics/pr2.py` (a test keeps them equal): joint, origin in the parent link (m),
# axis, limits (rad; None for a continuous joint) and velocity limit (rad/s); the tool frame 0.18 m past the wrist.
RIGHT_ARM: tuple[tuple[str, tuple[float, float, float], tuple[int, int, int], tuple[float, float] | None, float], ...]
RIGHT_ARM = (
    ("r_shoulder_pan_joint", (0.0, -0.188, 0.0), (0, 0, 1), (-2.2854, 0.7146), 2.088),
    ("r_shoulder_lift_joint", (0.1, 0.0, 0.0), (0, 1, 0), (-0.5236, 1.3963), 2.082),
    ("r_upper_arm_roll_joint", (0.0, 0.0, 0.0), (1, 0, 0), (-3.9, 0.8), 3.27),
    ("r_elbow_flex_joint", (0.4, 0.0, 0.0), (0, 1, 0), (-2.3213, 0.0), 3.3),
    ("r_forearm_roll_joint", (0.0, 0.0, 0.0), (1, 0, 0), None, 3.6),
    ("r_wrist_flex_joint", (0.321, 0.0, 0.0), (0, 1, 0), (-2.094, 0.0), 3.078),
    ("r_wrist_roll_joint", (0.0, 0.0, 0.0), (1, 0, 0), None, 3.6),
)
TOOL_OFFSET = 0.18
JOINT_NAMES = tuple(joint[0] for joint in RIGHT_ARM)
CONTINUOUS = np.array([joint[3] is None for joint in RIGHT_ARM])
LOWER = np.array([-math.inf if joint[3] is None else joint[3][0] for joint in RIGHT_ARM])
UPPER = np.array([math.inf if joint[3] is None else joint[3][1] for joint in RIGHT_ARM])
VELOCITY_LIMITS = np.array([joint[4] for joint in RIGHT_ARM])
LIMIT_SLACK = 1e-6
MAX_BACK_OFF_CHANGE = 1.0  # rad: a pre-handover configuration farther from the handover one is no short approach
# Peaks of the minimum-jerk profile s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5: ds/dtau 15/8, d2s/dtau2 10/sqrt(3).
PEAK_VELOCITY, PEAK_ACCELERATION = 1.875, 10 / math.sqrt(3)
OPEN = Pr2GripperCommand(position=0.08, max_effort=-1.0)
logger = logging.getLogger("clients.executor")


class ExecutionError(ValueError):
    """A plan or joint state the executor cannot act on (the message says why)."""


@dataclass(frozen=True)
class Motion:
    """How the arm moves: the pre-handover back-off (m), the fraction of each joint's velocity limit, the
    acceleration limit of every joint (rad/s^2), the spacing of trajectory points (s) and the gripper's wait (s)."""

    approach_m: float = 0.1
    velocity_scale: float = 0.5
    acceleration: float = 2.0
    point_spacing_s: float = 0.1
    release_delay_s: float = 1.0


@dataclass(frozen=True)
class Keys:
    """The zenoh keys of the arm's and the gripper's commands."""

    arm: str = "pr2/r_arm_controller/command"
    gripper: str = "pr2/r_gripper_controller/command"

    @classmethod
    def of(cls, robot_id: str) -> Keys:
        """The PR2's controller keys under `robot_id` (`pr2` gives the defaults)."""
        return cls(f"{robot_id}/r_arm_controller/command", f"{robot_id}/r_gripper_controller/command")


class Publication(Strict):
    """A command to publish as JSON on `key`, `after_s` seconds after the first."""

    key: str
    after_s: float
    message: JointTrajectory | Pr2GripperCommand


def wrap(q: np.ndarray) -> np.ndarray:
    """Continuous joints wrapped into [-pi, pi) (values there unchanged, to the bit)."""
    outside = CONTINUOUS & ((q < -math.pi) | (q >= math.pi))
    return np.where(outside, (q + math.pi) % (2 * math.pi) - math.pi, q)


def check_configuration(names: Sequence[str], q: Sequence[float], what: str) -> np.ndarray:
    """`q` as an array after the checks above (continuous joints wrapped, within-slack values clipped)."""
    if tuple(names) != JOINT_NAMES:
        raise ExecutionError(f"{what}: expected the joints {list(JOINT_NAMES)}, got {list(names)}")
    values = np.asarray(q, dtype=np.float64)
    if values.shape != (len(JOINT_NAMES),) or not np.isfinite(values).all():
        raise ExecutionError(f"{what}: expected {len(JOINT_NAMES)} finite joint values, got {list(q)}")
    values = wrap(values)
    outside = (values < LOWER - LIMIT_SLACK) | (values > UPPER + LIMIT_SLACK)
    if outside.any():
        bad = [f"{JOINT_NAMES[i]} = {values[i]:.4f} not in [{LOWER[i]}, {UPPER[i]}]" for i in np.flatnonzero(outside)]
        raise ExecutionError(f"{what}: outside the joint limits: {'; '.join(bad)}")
    return np.clip(values, LOWER, UPPER)


def _rotation(axis: tuple[int, int, int], angle: float) -> np.ndarray:
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def forward(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The tool pose [4, 4] in `torso_lift_link` and the geometric Jacobian [6, 7] (linear rows first) there."""
    rotation, position = np.eye(3), np.zeros(3)
    axes, origins = [], []
    for (_, xyz, axis, _, _), angle in zip(RIGHT_ARM, q, strict=True):
        position = position + rotation @ np.array(xyz)
        axes.append(rotation @ np.array(axis, dtype=np.float64))
        origins.append(position)
        rotation = rotation @ _rotation(axis, float(angle))
    tool = position + rotation @ np.array([TOOL_OFFSET, 0.0, 0.0])
    jacobian = np.array([np.concatenate([np.cross(a, tool - o), a]) for a, o in zip(axes, origins, strict=True)]).T
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = rotation, tool
    return pose, jacobian


def back_off(q: np.ndarray, distance: float, iterations: int = 100, damping: float = 0.01) -> np.ndarray | None:
    """A configuration within the limits with the tool `distance` back along its x axis from where `q` puts it
    (damped least squares; a joint at a limit that the step pushes out is held there), or None."""
    target, _ = forward(q)
    target[:3, 3] -= distance * target[:3, 0]
    current = q.copy()
    for _ in range(iterations):
        pose, jacobian = forward(current)
        turn = target[:3, :3] @ pose[:3, :3].T  # small: its skew part is the rotation vector still to go
        spin = 0.5 * np.array([turn[2, 1] - turn[1, 2], turn[0, 2] - turn[2, 0], turn[1, 0] - turn[0, 1]])
        error = np.concatenate([target[:3, 3] - pose[:3, 3], spin])
        if np.linalg.norm(error[:3]) < 1e-5 and np.linalg.norm(error[3:]) < 1e-4:
            return current if np.abs(current - q).max() <= MAX_BACK_OFF_CHANGE else None
        free = np.ones(len(q), dtype=bool)
        while free.any():
            step = np.zeros(len(q))
            j = jacobian[:, free]
            step[free] = j.T @ np.linalg.solve(j @ j.T + damping**2 * np.eye(6), error)
            held = free & (((current <= LOWER) & (step < 0)) | ((current >= UPPER) & (step > 0)))
            if not held.any():
                break
            free &= ~held
        current = np.clip(current + step, LOWER, UPPER)
    return None


def pre_handover(q: np.ndarray, approach_m: float) -> np.ndarray:
    """The pre-handover configuration: the tool backed off `approach_m`, or half or a quarter of it where the
    joint limits allow no more; ExecutionError if none is."""
    for distance in (approach_m, approach_m / 2, approach_m / 4):
        found = back_off(q, distance)
        if found is not None:
            return found
    raise ExecutionError(f"the joint limits let the tool back off not even {approach_m / 4:g} m from the handover")


def _segment(start: np.ndarray, end: np.ndarray, motion: Motion, t0: float) -> list[JointTrajectoryPoint]:
    """Minimum-jerk points from `start` (excluded) to `end` (continuous joints the short way), times from `t0`."""
    delta = np.where(CONTINUOUS, wrap(end - start), end - start)
    distance = np.abs(delta)
    duration = float(
        max(
            (PEAK_VELOCITY * distance / (motion.velocity_scale * VELOCITY_LIMITS)).max(),
            np.sqrt(PEAK_ACCELERATION * distance / motion.acceleration).max(),
        )
    )
    if duration == 0.0:
        return []
    steps = max(1, math.ceil(duration / motion.point_spacing_s - 1e-9))
    points = []
    for tau in np.arange(1, steps + 1) / steps:
        s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
        ds = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / duration
        dds = (60 * tau - 180 * tau**2 + 120 * tau**3) / duration**2
        points.append(
            JointTrajectoryPoint(
                positions=(start + s * delta).tolist(),
                velocities=(ds * delta).tolist(),
                accelerations=(dds * delta).tolist(),
                time_from_start=Duration.from_seconds(t0 + tau * duration),
            )
        )
    return points


def trajectory(waypoints: Sequence[np.ndarray], motion: Motion) -> JointTrajectory:
    """The right arm's trajectory through `waypoints`, at rest at each, its first point the first waypoint at 0 s."""
    zero = [0.0] * len(JOINT_NAMES)
    first = JointTrajectoryPoint(
        positions=waypoints[0].tolist(), velocities=zero, accelerations=zero, time_from_start=Duration()
    )
    points = [first]
    start = waypoints[0]
    for end in waypoints[1:]:
        t0 = points[-1].time_from_start.to_seconds()
        points += _segment(start, end, motion, t0)
        start = np.asarray(points[-1].positions)  # continuous joints stay unwrapped along the way
    return JointTrajectory(joint_names=list(JOINT_NAMES), points=points)


def prepare(plan: Plan, current: JointState, motion: Motion = Motion(), keys: Keys = Keys()) -> list[Publication]:
    """The arm trajectory from the `current` joint state to the plan's configuration, and the gripper's opening."""
    if plan.robot_q is None:
        raise ExecutionError("the plan has no PR2 configuration (the PR2 does not reach it)")
    goal = check_configuration(plan.robot_joint_names, plan.robot_q, "the plan")
    try:
        start = check_configuration(JOINT_NAMES, current.positions(JOINT_NAMES), "the current joint state")
    except KeyError as error:
        raise ExecutionError(str(error.args[0])) from error
    waypoints = [start, pre_handover(goal, motion.approach_m), goal]
    arm = trajectory(waypoints, motion)
    release_after = arm.points[-1].time_from_start.to_seconds() + motion.release_delay_s
    return [
        Publication(key=keys.arm, after_s=0.0, message=arm),
        Publication(key=keys.gripper, after_s=release_after, message=OPEN),
    ]


def current_state(session: zenoh.Session, key: str, timeout_s: float) -> JointState:
    """The first `sensor_msgs/JointState` (JSON) published on `key`; TimeoutError if none within `timeout_s`."""
    states: list[JointState] = []
    arrived = threading.Event()

    def receive(sample: zenoh.Sample) -> None:
        try:
            state = JointState.model_validate_json(sample.payload.to_bytes())
        except ValidationError as error:
            logger.warning("not a joint state on %s: %s", sample.key_expr, error)
            return
        if not arrived.is_set():
            states.append(state)
            arrived.set()

    subscriber = session.declare_subscriber(key, receive)
    try:
        if not arrived.wait(timeout_s):
            raise TimeoutError(f"no joint state on {key} within {timeout_s:g} s")
    finally:
        subscriber.undeclare()
    return states[0]


def publish(session: zenoh.Session, publications: Sequence[Publication]) -> None:
    """Put each command's JSON on its key at its time (blocks until the last)."""
    start = time.monotonic()
    for publication in publications:
        time.sleep(max(0.0, publication.after_s - (time.monotonic() - start)))
        session.put(publication.key, publication.message.model_dump_json(), encoding="application/json")
