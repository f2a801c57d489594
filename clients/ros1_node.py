"""`handover-robot ros1`: the robot side as a ROS 1 node (rospy: ROS Noetic's, or Debian's python3-rospy).

- subscribes to `/joint_states` (sensor_msgs/JointState) and keeps the latest;
- takes plan requests on `~request` (std_msgs/String: a `PlanRequest` as JSON, the wire schema) and plans with the
  planner over zenoh;
- sends the best executable plan's trajectory to `/r_arm_controller/command` (trajectory_msgs/JointTrajectory) and
  its handover pose to `/handover_pose` (geometry_msgs/PoseStamped);
- once the arm has arrived, opens the gripper (`/r_gripper_controller/command`, pr2_controllers_msgs/
  Pr2GripperCommand) only when the person pulls: when the effort the gripper's controller reports on
  `/r_gripper_controller/state` (pr2_controllers_msgs/JointControllerState `command`) departs from its value at
  arrival by more than `pull_effort` newtons; without a pull within `pull_timeout_s`, the gripper stays closed;
- reports each step on `~status` (std_msgs/String, JSON lines), and a malformed incoming message once per topic
  (later ones are counted, and the count given where a handover fails or keeps the object for want of them).

Messages are built once, by `clients.executor` and `clients.ros` (ROS 1 serialisation), and handed to rospy as
bytes; pr2_controllers_msgs comes from the .msg files beside `clients.ros` (genpy), so no PR2 package is needed.
"""

from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, Optional, Sequence

from pydantic import ValidationError

from clients import ros
from clients.executor import ExecutionError, Keys, Malformed, Motion, arm_model, prepare
from clients.messages import JointControllerState, JointState
from clients.ros import WireError
from clients.zenoh import ZenohClient
from service.wire import PlanRequest

PACKAGE = str(
    Path(__file__).with_name("ros1")
)  # the ROS package `handover_clients` (its launch file), for ROS_PACKAGE_PATH
TOPICS = {
    "joint_states": "/joint_states",
    "arm": "/r_arm_controller/command",
    "pose": "/handover_pose",
    "gripper": "/r_gripper_controller/command",
    "gripper_state": "/r_gripper_controller/state",
}


@dataclass(frozen=True)
class Release:
    """When the gripper opens: a pull of more than `pull_effort` N on the gripper's controller, within
    `pull_timeout_s` of the arm's arrival."""

    pull_effort: float = 5.0
    pull_timeout_s: float = 30.0


class Node:
    """The node's state: the latest joint state and gripper effort, and the rospy publishers."""

    def __init__(self, client: ZenohClient, motion: Motion, release: Release):
        import genpy.dynamic
        import rospy
        from geometry_msgs.msg import PoseStamped
        from sensor_msgs.msg import JointState as RosJointState
        from std_msgs.msg import String
        from trajectory_msgs.msg import JointTrajectory

        self.rospy, self.client, self.motion, self.release = rospy, client, motion, release
        pr2: Dict[str, Any] = {}
        for name in ("Pr2GripperCommand", "JointControllerState"):  # their full definitions, as in a bag
            text = ros.typestore("ros1").generate_msgdef(f"pr2_controllers_msgs/msg/{name}", ros_version=1)[0]
            pr2.update(genpy.dynamic.generate_dynamic(f"pr2_controllers_msgs/{name}", text))
        self.types = {
            "arm": JointTrajectory,
            "pose": PoseStamped,
            "gripper": pr2["pr2_controllers_msgs/Pr2GripperCommand"],
        }
        self.lock = threading.Lock()
        self.state: Optional[JointState] = None
        self.effort: Optional[float] = None
        self.busy = False
        self.malformed = {name: Malformed(TOPICS[name]) for name in ("joint_states", "gripper_state")}
        self.publishers = {name: rospy.Publisher(TOPICS[name], kind, queue_size=1) for name, kind in self.types.items()}
        self.status = rospy.Publisher("~status", String, queue_size=10)
        rospy.Subscriber(TOPICS["joint_states"], RosJointState, self._on_joint_state)
        rospy.Subscriber(
            TOPICS["gripper_state"], pr2["pr2_controllers_msgs/JointControllerState"], self._on_gripper_state
        )
        rospy.Subscriber("~request", String, self._on_request)

    def report(self, **fields: Any) -> None:
        line = json.dumps(fields)
        self.rospy.loginfo(line)
        self.status.publish(line)

    def _bytes(self, message: Any) -> bytes:
        from io import BytesIO

        buffer = BytesIO()
        message.serialize(buffer)
        return buffer.getvalue()

    def _decode(self, name: str, message: Any, model: Any) -> Any:
        """The message as `model`, or None: a malformed one is reported on ~status once, then only counted."""
        try:
            return ros.decode("ros1", self._bytes(message), model)
        except WireError as error:
            if self.malformed[name].add(error):
                self.report(event="malformed", topic=TOPICS[name], reason=str(error))
            return None

    def _on_joint_state(self, message: Any) -> None:
        state = self._decode("joint_states", message, JointState)
        if state is not None:
            with self.lock:
                self.state = state

    def _on_gripper_state(self, message: Any) -> None:
        state = self._decode("gripper_state", message, JointControllerState)
        if state is not None:
            with self.lock:
                self.effort = state.command

    def _counted(self, name: str) -> str:
        """` (N malformed message(s) on TOPIC, the first: ...)`, or nothing if none came."""
        malformed = self.malformed[name]
        return f" ({malformed})" if malformed.count else ""

    def _on_request(self, message: Any) -> None:
        try:
            request = PlanRequest.model_validate_json(message.data)
        except ValidationError as error:
            self.report(event="refused", reason=ros.brief(error))
            return
        with self.lock:
            if self.busy:
                self.report(event="refused", reason="a handover is under way")
                return
            self.busy = True
        threading.Thread(target=self._hand_over, args=(request,), daemon=True).start()

    def _hand_over(self, request: PlanRequest) -> None:
        try:
            self._execute(request)
        except Exception as error:  # reported on ~status; the node goes on serving
            self.report(event="failed", reason=f"{type(error).__name__}: {error}")
        finally:
            with self.lock:
                self.busy = False

    def _execute(self, request: PlanRequest) -> None:
        urdf = self.rospy.get_param("/robot_description", None)
        arm = arm_model(urdf if urdf else self.client.pr2_urdf())  # the robot's own model first
        with self.lock:
            state = self.state
        if state is None:
            raise ExecutionError(f"no joint state on {TOPICS['joint_states']} yet" + self._counted("joint_states"))
        response = self.client.plan(request)
        problems = [] if response.plans else [response.reason or "no plan"]
        for candidate in response.plans:
            try:
                prepared = prepare(arm, candidate, state, self.motion, Keys())
            except ExecutionError as error:
                problems.append(f"plan {candidate.rank}: {error}")
                continue
            arm_command, pose, gripper = prepared.publications
            for name, publication in (("pose", pose), ("arm", arm_command)):
                message = self.types[name]().deserialize(ros.encode("ros1", publication.message))
                self.publishers[name].publish(message)
            arrival = gripper.after_s - self.motion.release_delay_s
            closest = prepared.closest  # the trajectory's closest pair to the person, where a clearance is set
            nearest: Dict[str, Any] = {}
            if closest is not None:
                pair = [closest.robot_link, closest.person_link]
                nearest = {"closest_m": closest.distance, "closest_pair": pair, "closest_at_s": closest.time_s}
            self.report(event="moving", plan=candidate.rank, arrival_s=arrival, **nearest)
            time.sleep(arrival)
            if self._wait_for_pull():
                self.publishers["gripper"].publish(
                    self.types["gripper"]().deserialize(ros.encode("ros1", gripper.message))
                )
                self.report(event="released", plan=candidate.rank)
            else:
                reason = f"no pull within {self.release.pull_timeout_s:g} s" + self._counted("gripper_state")
                self.report(event="kept", reason=reason)
            return
        self.report(event="failed", reason="no executable plan: " + "; ".join(problems))

    def _wait_for_pull(self) -> bool:
        """Whether the gripper's effort departs from its value now by more than the threshold, in time."""
        deadline = time.monotonic() + self.release.pull_timeout_s
        baseline = None
        while time.monotonic() < deadline and not self.rospy.is_shutdown():
            with self.lock:
                effort = self.effort
            if effort is not None:
                if baseline is None:
                    baseline = effort
                elif abs(effort - baseline) > self.release.pull_effort:
                    return True
            time.sleep(0.02)
        return False


def run(connect: Sequence[str], mode: str, motion: Motion, release: Release, timeout_s: float) -> None:
    """Start the node (name `handover_robot`) and serve until ROS shuts down."""
    import rospy

    rospy.init_node("handover_robot", disable_signals=False)
    with ZenohClient(connect, mode=mode, timeout_s=timeout_s) as client:  # type: ignore[arg-type]
        Node(client, motion, release).report(event="ready")
        rospy.spin()
