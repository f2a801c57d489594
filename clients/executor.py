"""Executing a plan on the PR2's right arm: check the planned configuration, move there through a pre-handover
pose, then open the gripper; the messages go on zenoh keys in one of the wire formats of `clients.ros` (JSON, ROS 1
or ROS 2 bytes), or are printed and written to files, in a dry run.

- The arm model is the chain `torso_lift_link` -> `r_gripper_tool_frame` of the robot's URDF (its
  robot_description; `arm_model`, read by `clients.urdf`): joint names and order, origins, axes, joint limits and
  velocity limits all come from there, so the executor holds no copy of the PR2's numbers.
- The plan's configuration must be finite, of the arm's joints in the URDF's order and within the joint limits
  (1e-6 rad of slack, then clipped); continuous joints (the PR2's forearm and wrist rolls) are wrapped into [-pi, pi).
- Pre-handover pose: the handover pose with the tool backed off `approach_m` along its approach axis (x of
  `r_gripper_tool_frame`), solved by damped least squares from the handover configuration with the arm's forward
  kinematics here, so that the last stretch is a short straight approach to the person, not a sweep (half or a
  quarter of `approach_m` where the joint limits allow no more; ExecutionError if they allow none).
- Time parametrisation: each segment (current state -> pre-handover -> handover) is ruckig's time-optimal,
  jerk-limited profile in joint space from rest to rest, every joint within `velocity_scale` of its velocity limit,
  `acceleration` and `jerk` (the URDF gives no acceleration limits), all arriving together; continuous joints go the
  short way round.
- The gripper opens (`Pr2GripperCommand`, 8 cm, no effort limit) `release_delay_s` after the arm arrives.

- Clearance: the whole trajectory is checked against the person at the planned placement (`clients.clearance`:
  the PR2's capsules from the URDF's collision solids, the person's from the plan), sampled every
  `clearance_step_s`; a trajectory closer than the clearance (`clearance_m`, or the plan's `body_clearance`) is
  refused, naming the first such time and its closest link pair. With neither clearance set it is not checked.

numpy and ruckig, no torch.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import List, Optional, Sequence, Union

import numpy as np
import ruckig
import zenoh

from clients import ros
from clients.clearance import Closest, closest_along, person_capsules, pose_matrix, robot_capsules, samples
from clients.errors import ClientError
from clients.messages import (
    Duration,
    Header,
    JointState,
    JointTrajectory,
    JointTrajectoryPoint,
    PoseStamped,
    Pr2GripperCommand,
)
from clients.ros import Wire, WireError
from clients.urdf import Chain, read_chain
from service.wire import Plan, Strict

ROOT, TIP = "torso_lift_link", "r_gripper_tool_frame"  # the right arm's chain in the PR2's URDF
LIMIT_SLACK = 1e-6
MAX_BACK_OFF_CHANGE = 1.0  # rad: a pre-handover configuration farther from the handover one is no short approach
UNLIMITED = 1e3  # rad/s: ruckig's velocity limit of a joint whose URDF gives none
OPEN = Pr2GripperCommand(position=0.08, max_effort=-1.0)
# The ROS topics of the robot side (in the order of `Keys`' fields) and their messages.
TOPICS = (
    ("/r_arm_controller/command", JointTrajectory),
    ("/r_gripper_controller/command", Pr2GripperCommand),
    ("/handover_pose", PoseStamped),
    ("/joint_states", JointState),
)
logger = logging.getLogger("clients.executor")


class ExecutionError(ClientError, ValueError):
    """A plan or joint state the executor cannot act on (the message says why)."""


@dataclass(frozen=True)
class Motion:
    """How the arm moves: the pre-handover back-off (m), the fraction of each joint's velocity limit, the
    acceleration (rad/s^2) and jerk (rad/s^3) limits of every joint, the spacing of trajectory points (s), the
    gripper's wait (s), the least gap to the person (m; None: the plan's body clearance) and the time step (s) at
    which the trajectory is checked against it."""

    approach_m: float = 0.1
    velocity_scale: float = 0.5
    acceleration: float = 2.0
    jerk: float = 10.0
    point_spacing_s: float = 0.1
    release_delay_s: float = 1.0
    clearance_m: Optional[float] = None
    clearance_step_s: float = 0.02


@dataclass(frozen=True)
class Keys:
    """The zenoh keys of the robot side's topics in one wire format (`clients.ros`): the arm's and the gripper's
    commands, the handover pose it publishes, the joint states it reads."""

    arm: str = "pr2/r_arm_controller/command"
    gripper: str = "pr2/r_gripper_controller/command"
    pose: str = "pr2/handover_pose"
    joint_states: str = "pr2/joint_states"
    wire: Wire = "json"

    @classmethod
    def of(cls, robot_id: str, wire: Wire = "json") -> Keys:
        """The PR2's keys in `wire` (under `robot_id` for JSON; `pr2` and JSON give the defaults)."""
        arm, gripper, pose, joint_states = (ros.key(wire, topic, model, robot_id) for topic, model in TOPICS)
        return cls(arm, gripper, pose, joint_states, wire)


class Publication(Strict):
    """A message to publish on `key`, `after_s` seconds after the first."""

    key: str
    after_s: float
    message: Union[PoseStamped, JointTrajectory, Pr2GripperCommand]


@dataclass(frozen=True)
class Prepared:
    """A plan made executable: its publications (the arm's trajectory, the handover pose, the gripper's opening,
    in this order) and the closest robot-person pair along the trajectory (None where no clearance is set)."""

    publications: List[Publication]
    closest: Optional[Closest]


def arm_model(urdf: Union[str, bytes]) -> Chain:
    """The right arm's model from the PR2's URDF text: its chain `torso_lift_link` -> `r_gripper_tool_frame`
    (`clients.urdf.UrdfError` naming the problem if the URDF has none or one the reader cannot use)."""
    return read_chain(urdf, ROOT, TIP)


def wrap(arm: Chain, q: np.ndarray) -> np.ndarray:
    """Continuous joints wrapped into [-pi, pi) (values there unchanged, to the bit)."""
    outside = arm.continuous & ((q < -math.pi) | (q >= math.pi))
    return np.where(outside, (q + math.pi) % (2 * math.pi) - math.pi, q)


def check_configuration(arm: Chain, names: Sequence[str], q: Sequence[float], what: str) -> np.ndarray:
    """`q` as an array after the checks above (continuous joints wrapped, within-slack values clipped)."""
    if tuple(names) != arm.joint_names:
        raise ExecutionError(f"{what}: expected the joints {list(arm.joint_names)}, got {list(names)}")
    values = np.asarray(q, dtype=np.float64)
    if values.shape != (arm.dof,) or not np.isfinite(values).all():
        raise ExecutionError(f"{what}: expected {arm.dof} finite joint values, got {list(q)}")
    values = wrap(arm, values)
    lower, upper = arm.lower, arm.upper
    outside = (values < lower - LIMIT_SLACK) | (values > upper + LIMIT_SLACK)
    if outside.any():
        joints = arm.joint_names
        bad = [f"{joints[i]} = {values[i]:.4f} not in [{lower[i]}, {upper[i]}]" for i in np.flatnonzero(outside)]
        raise ExecutionError(f"{what}: outside the joint limits: {'; '.join(bad)}")
    return np.clip(values, lower, upper)


def back_off(
    arm: Chain, q: np.ndarray, distance: float, iterations: int = 100, damping: float = 0.01
) -> Optional[np.ndarray]:
    """A configuration within the limits with the tool `distance` back along its x axis from where `q` puts it
    (damped least squares; a joint at a limit that the step pushes out is held there), or None."""
    lower, upper = arm.lower, arm.upper
    target, _ = arm.forward(q)
    target[:3, 3] -= distance * target[:3, 0]
    current = q.copy()
    for _ in range(iterations):
        pose, jacobian = arm.forward(current)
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
            held = free & (((current <= lower) & (step < 0)) | ((current >= upper) & (step > 0)))
            if not held.any():
                break
            free &= ~held
        current = np.clip(current + step, lower, upper)
    return None


def pre_handover(arm: Chain, q: np.ndarray, approach_m: float) -> np.ndarray:
    """The pre-handover configuration: the tool backed off `approach_m`, or half or a quarter of it where the
    joint limits allow no more; ExecutionError if none is."""
    for distance in (approach_m, approach_m / 2, approach_m / 4):
        found = back_off(arm, q, distance)
        if found is not None:
            return found
    raise ExecutionError(f"the joint limits let the tool back off not even {approach_m / 4:g} m from the handover")


def _segment(arm: Chain, start: np.ndarray, end: np.ndarray, motion: Motion, t0: float) -> List[JointTrajectoryPoint]:
    """Points from `start` (excluded) to `end` (continuous joints the short way), at rest at both, times from `t0`:
    ruckig's time-optimal profile within the velocity, acceleration and jerk limits, every joint arriving together."""
    delta = np.where(arm.continuous, wrap(arm, end - start), end - start)
    if not delta.any():
        return []
    target = start + delta
    velocity = motion.velocity_scale * arm.velocity_limits
    inputs = ruckig.InputParameter(arm.dof)
    inputs.current_position, inputs.target_position = start.tolist(), target.tolist()
    inputs.max_velocity = np.where(np.isfinite(velocity), velocity, UNLIMITED).tolist()
    inputs.max_acceleration = [motion.acceleration] * arm.dof
    inputs.max_jerk = [motion.jerk] * arm.dof
    profile = ruckig.Trajectory(arm.dof)
    result = ruckig.Ruckig(arm.dof).calculate(inputs, profile)
    if result != ruckig.Result.Working:
        raise ExecutionError(f"no trajectory from {start.tolist()} to {target.tolist()}: ruckig's {result}")
    duration = profile.duration
    steps = max(1, math.ceil(duration / motion.point_spacing_s - 1e-9))
    points = []
    for step in range(1, steps + 1):
        if step == steps:  # at rest exactly where the segment ends
            positions, velocities, accelerations = target.tolist(), [0.0] * arm.dof, [0.0] * arm.dof
        else:
            positions, velocities, accelerations = profile.at_time(step * duration / steps)
        points.append(
            JointTrajectoryPoint(
                positions=list(positions),
                velocities=list(velocities),
                accelerations=list(accelerations),
                time_from_start=Duration.from_seconds(t0 + step * duration / steps),
            )
        )
    return points


def trajectory(arm: Chain, waypoints: Sequence[np.ndarray], motion: Motion) -> JointTrajectory:
    """The arm's trajectory through `waypoints`, at rest at each, its first point the first waypoint at 0 s."""
    zero = [0.0] * arm.dof
    first = JointTrajectoryPoint(
        positions=waypoints[0].tolist(), velocities=zero, accelerations=zero, time_from_start=Duration()
    )
    points = [first]
    start = waypoints[0]
    for end in waypoints[1:]:
        t0 = points[-1].time_from_start.to_seconds()
        points += _segment(arm, start, end, motion, t0)
        start = np.asarray(points[-1].positions)  # continuous joints stay unwrapped along the way
    return JointTrajectory(joint_names=list(arm.joint_names), points=points)


def trajectory_clearance(arm: Chain, plan: Plan, arm_trajectory: JointTrajectory, motion: Motion) -> Optional[Closest]:
    """The closest robot-person pair along `arm_trajectory` (None where no clearance is set); ExecutionError if
    it comes closer than the clearance, naming the first time it does and that pair, or if it cannot be checked."""
    clearance = motion.clearance_m if motion.clearance_m is not None else plan.body_clearance
    if clearance is None:
        return None
    if not plan.person_capsules or plan.robot_q is None:
        raise ExecutionError("the plan carries no capsules of the person: the trajectory cannot be checked")
    try:
        robot = robot_capsules(arm)
    except ValueError as error:
        raise ExecutionError(f"{error}: the trajectory cannot be checked against the person") from error
    goal = check_configuration(arm, plan.robot_joint_names, plan.robot_q, "the plan")
    root_T_tool, _ = arm.forward(goal)
    world_T_root = pose_matrix(plan.world_T_tool) @ np.linalg.inv(root_T_tool)
    person, unchecked = person_capsules(plan.person_capsules)
    times, q = samples(arm_trajectory, motion.clearance_step_s)
    overall, first = closest_along(arm, robot, world_T_root, person, unchecked, times, q, clearance)
    if first.distance < clearance:
        raise ExecutionError(
            f"the trajectory comes within {first.distance:.3f} m of the person (clearance {clearance:g} m) at "
            f"{first.time_s:.2f} s: the PR2's {first.robot_link} and the person's {first.person_link}"
        )
    return overall


def prepare(arm: Chain, plan: Plan, current: JointState, motion: Motion = Motion(), keys: Keys = Keys()) -> Prepared:
    """The trajectory of `arm` (`arm_model` of the PR2's URDF) from the `current` joint state to the plan's
    configuration, the handover pose (the tool's, in `world`) and the gripper's opening, and the trajectory's
    closest pair to the person (ExecutionError if it comes closer than the clearance)."""
    if plan.robot_q is None:
        raise ExecutionError("the plan has no PR2 configuration (the PR2 does not reach it)")
    goal = check_configuration(arm, plan.robot_joint_names, plan.robot_q, "the plan")
    try:
        now = current.positions(arm.joint_names)
    except KeyError as error:
        raise ExecutionError(str(error.args[0])) from error
    start = check_configuration(arm, arm.joint_names, now, "the current joint state")
    waypoints = [start, pre_handover(arm, goal, motion.approach_m), goal]
    arm_trajectory = trajectory(arm, waypoints, motion)
    closest = trajectory_clearance(arm, plan, arm_trajectory, motion)
    if closest is not None:
        logger.info(
            "closest to the person along the trajectory: %.3f m (%s and %s) at %.2f s",
            closest.distance,
            closest.robot_link,
            closest.person_link,
            closest.time_s,
        )
    release_after = arm_trajectory.points[-1].time_from_start.to_seconds() + motion.release_delay_s
    pose = PoseStamped(header=Header(frame_id="world"), pose=plan.world_T_tool)
    publications = [
        Publication(key=keys.arm, after_s=0.0, message=arm_trajectory),
        Publication(key=keys.pose, after_s=0.0, message=pose),
        Publication(key=keys.gripper, after_s=release_after, message=OPEN),
    ]
    return Prepared(publications, closest)


class Malformed:
    """Counts the messages on a key that are not what they should be, and logs only the first (a robot publishing
    at 10 Hz would otherwise repeat the same error ten times a second)."""

    def __init__(self, key: str):
        self.key, self.count, self.first = key, 0, ""

    def add(self, error: WireError) -> bool:
        """Count one; whether it is the first (the one to report)."""
        self.count += 1
        if self.count == 1:
            self.first = str(error)
            logger.warning("%s (on %s; further malformed messages are only counted)", error, self.key)
        return self.count == 1

    def __str__(self) -> str:
        return f"{self.count} malformed message(s) on {self.key}, the first: {self.first}" if self.count else ""


def current_state(session: zenoh.Session, keys: Keys, timeout_s: float) -> JointState:
    """The first `sensor_msgs/JointState` on `keys.joint_states`, in `keys.wire`; TimeoutError if none within
    `timeout_s` (saying how many malformed messages came instead, and the first one's problem)."""
    states: List[JointState] = []
    arrived = threading.Event()
    malformed = Malformed(keys.joint_states)

    def receive(sample: zenoh.Sample) -> None:
        if arrived.is_set():
            return
        try:
            state = ros.decode(keys.wire, sample.payload.to_bytes(), JointState)
        except WireError as error:
            malformed.add(error)
            return
        states.append(state)
        arrived.set()

    subscriber = session.declare_subscriber(keys.joint_states, receive)
    try:
        if not arrived.wait(timeout_s):
            raise TimeoutError(
                f"no joint state on {keys.joint_states} within {timeout_s:g} s"
                + (f" ({malformed})" if malformed.count else "")
            )
    finally:
        subscriber.undeclare()
    return states[0]


def publish(session: zenoh.Session, publications: Sequence[Publication], wire: Wire = "json") -> None:
    """Put each message in `wire` on its key at its time (blocks until the last)."""
    start = time.monotonic()
    for publication in publications:
        time.sleep(max(0.0, publication.after_s - (time.monotonic() - start)))
        session.put(publication.key, ros.encode(wire, publication.message), encoding=ros.ENCODINGS[wire])


def write_payloads(folder: Path, publications: Sequence[Publication], wire: Wire) -> List[Path]:
    """Write each message's payload in `wire` to `folder`/KEY (a file per message, named after its key expression,
    the key's chunks as folders): what `publish` would put, for any decoder to read."""
    written = []
    for publication in publications:
        path = folder.joinpath(*publication.key.split("/"))
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(ros.encode(wire, publication.message))
        written.append(path)
    return written
