"""ROS message shapes of the robot side, as pydantic models, with ROS 1's field names:
`trajectory_msgs/JointTrajectory`, `pr2_controllers_msgs/Pr2GripperCommand`, `geometry_msgs/PoseStamped`,
`sensor_msgs/JointState` and `pr2_controllers_msgs/JointControllerState`. Times read in either ROS shape
(`{secs, nsecs}` of ROS 1, `{sec, nanosec}` of ROS 2). They are the `json` wire format; `clients.ros` turns them
into ROS 1 and ROS 2 bytes. Pure pydantic (no torch, no numpy)."""

from __future__ import annotations

from typing import Any, List, Tuple

from pydantic import BaseModel, ConfigDict, Field, model_validator
from typing_extensions import Annotated

from service.wire import FiniteFloat, PlannedPose

NANOS = 1_000_000_000


class Message(BaseModel):
    """Unknown fields are refused, as in the wire schema."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class Duration(Message):
    """A ROS duration, or a time since the epoch (the same two fields): whole seconds and nanoseconds."""

    secs: Annotated[int, Field(ge=0)] = 0
    nsecs: Annotated[int, Field(ge=0, lt=NANOS)] = 0

    @model_validator(mode="before")
    @classmethod
    def _ros2_names(cls, data: Any) -> Any:
        """ROS 2's `{sec, nanosec}` read as ROS 1's `{secs, nsecs}` (one shape or the other, not a mix)."""
        if isinstance(data, dict) and {"sec", "nanosec"} & data.keys():
            if {"secs", "nsecs"} & data.keys():
                raise ValueError("a time has either ROS 1's secs/nsecs or ROS 2's sec/nanosec, not both")
            renamed = {"sec": "secs", "nanosec": "nsecs"}
            return {renamed.get(name, name): value for name, value in data.items()}
        return data

    @classmethod
    def from_seconds(cls, seconds: float) -> Duration:
        nanos = round(seconds * NANOS)
        return cls(secs=nanos // NANOS, nsecs=nanos % NANOS)

    def to_seconds(self) -> float:
        return self.secs + self.nsecs / NANOS


class Header(Message):
    """`std_msgs/Header`; a zero stamp on a trajectory means "start now"."""

    seq: Annotated[int, Field(ge=0)] = 0
    stamp: Duration = Duration()
    frame_id: str = ""


class JointTrajectoryPoint(Message):
    """Positions (rad), velocities (rad/s) and accelerations (rad/s^2) of every joint, at `time_from_start`."""

    positions: List[FiniteFloat]
    velocities: List[FiniteFloat] = []
    accelerations: List[FiniteFloat] = []
    effort: List[FiniteFloat] = []
    time_from_start: Duration


class JointTrajectory(Message):
    """`trajectory_msgs/JointTrajectory`: the points' values are in the order of `joint_names`."""

    header: Header = Header()
    joint_names: List[str]
    points: List[JointTrajectoryPoint]


class Pr2GripperCommand(Message):
    """`pr2_controllers_msgs/Pr2GripperCommand`: the gap between the fingers (m) and the largest effort (N;
    negative for no limit)."""

    position: FiniteFloat
    max_effort: FiniteFloat


class JointState(Message):
    """`sensor_msgs/JointState`: any joints of the robot, in any order (values may be NaN where unknown)."""

    header: Header = Header()
    name: List[str]
    position: List[float]
    velocity: List[float] = []
    effort: List[float] = []

    @model_validator(mode="after")
    def _one_position_per_name(self) -> JointState:
        if len(self.position) != len(self.name):
            raise ValueError(f"{len(self.name)} names but {len(self.position)} positions")
        return self

    def positions(self, names: Tuple[str, ...]) -> List[float]:
        """The positions of `names`, in that order; KeyError naming a joint the state lacks."""
        by_name = dict(zip(self.name, self.position))  # as long, by the validator
        missing = [n for n in names if n not in by_name]
        if missing:
            raise KeyError(f"the joint state has no position of {missing}")
        return [by_name[n] for n in names]


class PoseStamped(Message):
    """`geometry_msgs/PoseStamped`: the handover pose of the tool, in the planner's `world` frame (a pose the
    planner computed: finite, not bounded to the workspace)."""

    header: Header = Header()
    pose: PlannedPose


class JointControllerState(Message):
    """`pr2_controllers_msgs/JointControllerState`, the state a PR2 joint controller publishes (the gripper's:
    `process_value` the gap in m, `command` the effort it applies in N)."""

    header: Header = Header()
    set_point: float
    process_value: float
    process_value_dot: float
    error: float
    time_step: float
    command: float
    p: float
    i: float
    d: float
    i_clamp: float
