"""The ROS wire formats (`clients.ros`): keys as zenoh's ROS 1 bridge and zenoh-bridge-ros2dds map topics, payloads
that decoders other than rosbags read to the JSON form's values, joint states in either ROS shape, and a malformed
joint state reported once."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from pydantic import ValidationError

from clients import ros
from clients.executor import Keys
from clients.messages import (
    Duration,
    Header,
    JointState,
    JointTrajectory,
    JointTrajectoryPoint,
    PoseStamped,
    Pr2GripperCommand,
)
from service.wire import PlannedPose
from tests.clients.decoders import cdr_decode, genpy_decode, without_seq

GRIPPER_MSG = (Path(ros.__file__).parent / "msg" / "Pr2GripperCommand.msg").read_text()
STAMP = Duration(secs=1_700_000_000, nsecs=123)
MESSAGES = {
    "JointTrajectory": JointTrajectory(
        header=Header(seq=4, stamp=STAMP, frame_id="torso_lift_link"),
        joint_names=["r_shoulder_pan_joint", "r_shoulder_lift_joint"],
        points=[
            JointTrajectoryPoint(positions=[0.1, -0.2], time_from_start=Duration()),
            JointTrajectoryPoint(
                positions=[0.3, -0.4],
                velocities=[0.5, -0.25],
                accelerations=[1.0, 2.0],
                time_from_start=Duration(secs=2, nsecs=500_000_000),
            ),
        ],
    ),
    "PoseStamped": PoseStamped(
        header=Header(stamp=STAMP, frame_id="world"),
        pose=PlannedPose.model_validate(
            {"position": {"x": 0.5, "y": -0.1, "z": 1.2}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.6, "w": 0.8}}
        ),
    ),
    "Pr2GripperCommand": Pr2GripperCommand(position=0.08, max_effort=-1.0),
    "JointState": JointState(
        header=Header(seq=9, stamp=STAMP), name=["a", "b"], position=[0.5, -1.5], velocity=[0.0, 0.1], effort=[]
    ),
}


def test_keys_are_the_bridges_mappings_of_the_topics():
    assert Keys.of("robot7") == Keys("robot7/r_arm_controller/command", "robot7/r_gripper_controller/command",
                                     "robot7/handover_pose", "robot7/joint_states")  # fmt: skip
    assert Keys.of("robot7", "ros2") == Keys(
        "r_arm_controller/command", "r_gripper_controller/command", "handover_pose", "joint_states", "ros2"
    )
    ros1 = Keys.of("robot7", "ros1")
    assert (
        ros1.arm
        == b"trajectory_msgs/JointTrajectory".hex() + "/65b4f94a94d1ed67169da35a02f33d3f/r_arm_controller/command"
    )
    assert ros1.gripper.split("/")[:2] == [
        b"pr2_controllers_msgs/Pr2GripperCommand".hex(),
        "680acaff79486f017132a7f198d40f08",
    ]
    with pytest.raises(ValueError, match="not a topic name: '/'"):
        ros.key("ros2", "/", JointState)


def test_ros1_payloads_decode_with_genpy_to_the_json_values_and_the_keys_carry_genpys_md5(tmp_path):
    files = {}
    for kind, message in MESSAGES.items():
        path = tmp_path / kind
        path.write_bytes(ros.encode("ros1", message))
        files[path] = kind
    decoded = genpy_decode(files, GRIPPER_MSG)
    for path, kind in files.items():
        message = MESSAGES[kind]
        assert decoded[str(path)]["value"] == json.loads(ros.encode("json", message)), kind
        hex_type, md5 = ros.key("ros1", "/t", type(message)).split("/")[:2]
        assert (bytes.fromhex(hex_type).decode(), md5) == (decoded[str(path)]["type"], decoded[str(path)]["md5"])


def test_ros2_payloads_decode_with_an_independent_cdr_reader_to_the_json_values():
    for kind, message in MESSAGES.items():
        assert cdr_decode(kind, ros.encode("ros2", message)) == without_seq(json.loads(ros.encode("json", message)))


@pytest.mark.parametrize("wire", ros.WIRES)
def test_joint_states_read_back_in_every_wire(wire):
    state = MESSAGES["JointState"]
    expected = (
        state if wire != "ros2" else state.model_copy(update={"header": state.header.model_copy(update={"seq": 0})})
    )
    assert ros.decode(wire, ros.encode(wire, state), JointState) == expected


def test_json_joint_states_come_in_either_ros_shape_and_bad_ones_say_why():
    ros1 = '{"header": {"seq": 2, "stamp": {"secs": 5, "nsecs": 6}}, "name": ["a"], "position": [1.0]}'
    ros2 = '{"header": {"stamp": {"sec": 5, "nanosec": 6}, "frame_id": ""}, "name": ["a"], "position": [1.0]}'
    assert (
        ros.decode("json", ros1.encode(), JointState).header.stamp
        == ros.decode("json", ros2.encode(), JointState).header.stamp
        == Duration(secs=5, nsecs=6)
    )
    with pytest.raises(ValidationError, match="either ROS 1's secs/nsecs or ROS 2's sec/nanosec"):
        Duration.model_validate({"sec": 1, "nsecs": 2})
    with pytest.raises(
        ros.WireError, match=r"not a sensor_msgs/msg/JointState in JSON: -: Value error, 1 names but 2 positions"
    ):
        ros.decode("json", b'{"name": ["a"], "position": [1.0, 2.0]}', JointState)
    with pytest.raises(ros.WireError, match="not a sensor_msgs/msg/JointState in ros1"):
        ros.decode("ros1", ros.encode("ros1", MESSAGES["JointState"])[:-5], JointState)
    names_only = ros.encode("ros2", MESSAGES["JointState"].model_copy(update={"position": [0.5, 1.5, 2.5]}))
    with pytest.raises(
        ros.WireError, match=r"not a valid sensor_msgs/msg/JointState in ros2: -: Value error, 2 names but 3 positions"
    ):
        ros.decode("ros2", names_only, JointState)


@pytest.mark.parametrize("wire", ["json", "ros2"])
def test_a_malformed_joint_state_is_reported_once_then_counted(wire):
    bad = 30
    result = subprocess.run(
        [sys.executable, "-m", "tests.zenoh_robot", "joint_states", json.dumps([wire, bad])],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    outcome = json.loads(result.stdout.splitlines()[-1])
    assert len(outcome["warnings"]) == 1 and "further malformed messages are only counted" in outcome["warnings"][0]
    count = int(outcome["error"].split("(")[1].split(" ")[0])
    assert bad // 2 <= count <= bad and "malformed message(s) on" in outcome["error"]
    assert outcome["state"]["header"]["stamp"] == {"secs": 7, "nsecs": 9} and outcome["state"]["position"] == [0.5]
