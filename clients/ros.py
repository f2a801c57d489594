"""ROS wire formats of the robot side, chosen by one name (`Wire`): what a message's payload is, and the zenoh key
its ROS topic travels on.

- `json`: the message models of `clients.messages` as JSON (ROS 1's field names) on `{robot_id}/{topic}`.
- `ros1`: ROS 1 serialisation (the message body, as in a bag; no TCPROS length prefix) on the key of zenoh's ROS 1
  bridge (zenoh-plugin-ros1): `{hex of the ROS 1 type name}/{the type's md5sum}/{topic}`.
- `ros2`: CDR with its 4-byte encapsulation header (little endian), as DDS carries it, on the key of
  zenoh-bridge-ros2dds: the topic itself (`/r_arm_controller/command` -> `r_arm_controller/command`).

Topics lose their leading and trailing slashes in keys, as both bridges do. Serialisation is rosbags' (its
standard types of ROS 1 Noetic and ROS 2 Humble); `pr2_controllers_msgs` is registered from the .msg files beside
this module. Torch-free.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any, Dict, Literal, Tuple, Type

import numpy as np
from pydantic import BaseModel, ValidationError
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from clients.errors import ClientError
from clients.messages import (
    Duration,
    Header,
    JointControllerState,
    JointState,
    JointTrajectory,
    JointTrajectoryPoint,
    PoseStamped,
    Pr2GripperCommand,
)
from service.wire import PlannedPose

Wire = Literal["json", "ros1", "ros2"]
WIRES: Tuple[Wire, ...] = ("json", "ros1", "ros2")
MSG = Path(__file__).with_name("msg")
# The ROS 2 name of each message model's type (rosbags names ROS 1 types the same way).
TYPES: Dict[Type[BaseModel], str] = {
    JointTrajectory: "trajectory_msgs/msg/JointTrajectory",
    JointState: "sensor_msgs/msg/JointState",
    PoseStamped: "geometry_msgs/msg/PoseStamped",
    Pr2GripperCommand: "pr2_controllers_msgs/msg/Pr2GripperCommand",
    JointControllerState: "pr2_controllers_msgs/msg/JointControllerState",
}
ENCODINGS = {"json": "application/json", "ros1": "application/octet-stream", "ros2": "application/cdr"}


class WireError(ClientError, ValueError):
    """A payload that is not the message it should be in the wire format (the message says why)."""


@functools.lru_cache(maxsize=None)
def typestore(wire: Wire) -> Typestore:
    """rosbags' types of ROS 1 Noetic (`ros1`) or ROS 2 Humble (`ros2`), with `pr2_controllers_msgs` registered."""
    if wire == "json":
        raise ValueError("the json wire has no ROS type store")
    store = get_typestore(Stores.ROS1_NOETIC if wire == "ros1" else Stores.ROS2_HUMBLE)
    for path in sorted(MSG.glob("*.msg")):
        store.register(get_types_from_msg(path.read_text(), f"pr2_controllers_msgs/msg/{path.stem}"))
    return store


def ros1_name(typename: str) -> str:
    """The ROS 1 name of a type: `trajectory_msgs/msg/JointTrajectory` -> `trajectory_msgs/JointTrajectory`."""
    return typename.replace("/msg/", "/")


def md5sum(typename: str) -> str:
    """The ROS 1 md5sum of a type (of its full definition)."""
    return typestore("ros1").generate_msgdef(typename, ros_version=1)[1]


def key(wire: Wire, topic: str, model: Type[BaseModel], robot_id: str = "pr2") -> str:
    """The zenoh key that `topic` (a ROS topic name) of messages `model` travels on in `wire` (see the module)."""
    name = topic.strip("/")
    if not name:
        raise ValueError(f"not a topic name: {topic!r}")
    if wire == "json":
        return f"{robot_id}/{name}"
    if wire == "ros2":
        return name
    typename = TYPES[model]
    return f"{ros1_name(typename).encode().hex()}/{md5sum(typename)}/{name}"


def encode(wire: Wire, message: BaseModel) -> bytes:
    """The payload of `message` in `wire`."""
    if wire == "json":
        return message.model_dump_json().encode()
    typename = TYPES[type(message)]
    store = typestore(wire)
    ros = _to_ros(store, wire, message)
    data = store.serialize_ros1(ros, typename) if wire == "ros1" else store.serialize_cdr(ros, typename)
    return bytes(data)


def decode(wire: Wire, payload: bytes, model: Type[Any]) -> Any:
    """The message `model` (JointState or JointControllerState) of a payload in `wire`; WireError if it is none.

    JSON takes either ROS shape of times (`{secs, nsecs}` of ROS 1, `{sec, nanosec}` of ROS 2)."""
    if wire == "json":
        try:
            return model.model_validate_json(payload)
        except ValidationError as error:
            raise WireError(f"not a {TYPES[model]} in JSON: {brief(error)}") from error
    store = typestore(wire)
    ros: Any
    try:
        if wire == "ros1":
            ros = store.deserialize_ros1(payload, TYPES[model])
        else:
            ros = store.deserialize_cdr(payload, TYPES[model])
    except Exception as error:  # rosbags raises several kinds for truncated or garbled bytes
        raise WireError(f"not a {TYPES[model]} in {wire}: {type(error).__name__}: {error}") from error
    header = _header(ros.header)
    try:
        if model is JointState:
            return JointState(
                header=header,
                name=list(ros.name),
                position=ros.position.tolist(),
                velocity=ros.velocity.tolist(),
                effort=ros.effort.tolist(),
            )
        fields = {name: getattr(ros, name) for name in JointControllerState.model_fields if name != "header"}
        return JointControllerState(header=header, **fields)
    except ValidationError as error:
        raise WireError(f"not a valid {TYPES[model]} in {wire}: {brief(error)}") from error


def brief(error: ValidationError) -> str:
    """A validation error on one line: `field.path: message; ...`."""
    return "; ".join(f"{'.'.join(map(str, e['loc'])) or '-'}: {e['msg']}" for e in error.errors())


def _header(ros: Any) -> Header:
    return Header(
        seq=getattr(ros, "seq", 0), stamp=Duration(secs=ros.stamp.sec, nsecs=ros.stamp.nanosec), frame_id=ros.frame_id
    )


def _to_ros(store: Typestore, wire: Wire, message: BaseModel) -> Any:
    """The rosbags message object of one of the message models."""
    t = store.types

    def time(value: Duration, kind: str = "Time") -> Any:
        return t[f"builtin_interfaces/msg/{kind}"](sec=value.secs, nanosec=value.nsecs)

    def header(value: Header) -> Any:
        extra = {"seq": value.seq} if wire == "ros1" else {}
        return t["std_msgs/msg/Header"](stamp=time(value.stamp), frame_id=value.frame_id, **extra)

    def floats(values: Any) -> np.ndarray:
        return np.asarray(values, dtype=np.float64)

    def point(value: JointTrajectoryPoint) -> Any:
        return t["trajectory_msgs/msg/JointTrajectoryPoint"](
            positions=floats(value.positions),
            velocities=floats(value.velocities),
            accelerations=floats(value.accelerations),
            effort=floats(value.effort),
            time_from_start=time(value.time_from_start, "Duration"),
        )

    def pose(value: PlannedPose) -> Any:
        p, q = value.position, value.orientation
        return t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=p.x, y=p.y, z=p.z),
            orientation=t["geometry_msgs/msg/Quaternion"](x=q.x, y=q.y, z=q.z, w=q.w),
        )

    if isinstance(message, JointTrajectory):
        return t[TYPES[JointTrajectory]](
            header=header(message.header),
            joint_names=list(message.joint_names),
            points=[point(p) for p in message.points],
        )
    if isinstance(message, JointState):
        return t[TYPES[JointState]](
            header=header(message.header),
            name=list(message.name),
            position=floats(message.position),
            velocity=floats(message.velocity),
            effort=floats(message.effort),
        )
    if isinstance(message, PoseStamped):
        return t[TYPES[PoseStamped]](header=header(message.header), pose=pose(message.pose))
    if isinstance(message, Pr2GripperCommand):
        return t[TYPES[Pr2GripperCommand]](position=message.position, max_effort=message.max_effort)
    if isinstance(message, JointControllerState):
        fields = message.model_dump(exclude={"header"})
        return t[TYPES[JointControllerState]](header=header(message.header), **fields)
    raise TypeError(f"no ROS type for {type(message).__name__}")
