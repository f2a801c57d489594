"""The ROS 1 node end to end: a real roscore on loopback, a planner over zenoh, the node started by roslaunch from
its launch file, and a stand-in for the PR2's controllers (Debian's rospy) that records what it receives and pulls
on the gripper."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from clients.executor import OPEN
from tests.clients.decoders import DEBIAN_PYTHON
from tests.test_layout import ROOT
from tests.zenoh_live import TINY_PLAN, Planner, free_port

REST = [-0.5, 0.3, -1.0, -1.2, 0.5, -0.8, 0.2]
PULL_DELAY_S = 1.5
PYTHON = Path(sys.executable)


@pytest.fixture(scope="module")
def ros_env(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, str]]:
    """A roscore of its own on a free loopback port, and the environment that reaches it."""
    port = free_port()
    env = {**os.environ, "ROS_MASTER_URI": f"http://127.0.0.1:{port}", "ROS_IP": "127.0.0.1"}
    env["ROS_HOME"] = str(tmp_path_factory.mktemp("ros_home"))
    core = subprocess.Popen(["roscore", "-p", str(port)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while subprocess.run(["rosnode", "list"], env=env, capture_output=True, timeout=30).returncode != 0:
            assert core.poll() is None and time.monotonic() < deadline, "roscore did not start"
            time.sleep(0.5)
        yield env
    finally:
        core.terminate()
        core.wait(30)


def hand_over(
    ros_env: dict[str, str], planner: Planner, scenario: str, pull_timeout_s: float, python: Path = PYTHON
) -> tuple[dict, str]:
    """The node, run by `python`'s environment and started by roslaunch, beside the stand-in in `scenario`: what
    the stand-in saw, and the node's output."""
    # As on a robot: ROS's Python libraries on PYTHONPATH, the node's package (of `python`'s client distribution)
    # on ROS_PACKAGE_PATH, and that Python first on PATH (the node's script runs `python3`).
    package = subprocess.run(
        [str(python), "-c", "import clients.ros1_node as n; print(n.PACKAGE)"],
        cwd="/", capture_output=True, text=True, check=True, timeout=60,
    ).stdout.strip()  # fmt: skip
    env = {**ros_env, "PYTHONPATH": "/usr/lib/python3/dist-packages", "ROS_PACKAGE_PATH": package}
    env["PATH"] = f"{python.parent}:{env['PATH']}"
    node = subprocess.Popen(
        ["roslaunch", "handover_clients", "handover_robot.launch", f"connect:={planner.endpoint}",
         "velocity_scale:=1.0", "pull_effort:=5", f"pull_timeout:={pull_timeout_s}"],
        env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    try:
        stand_in = subprocess.run(
            [DEBIAN_PYTHON, "tests/clients/ros1_controller.py", json.dumps(TINY_PLAN), json.dumps(REST),
             str(PULL_DELAY_S), scenario],
            env=ros_env, cwd=ROOT, capture_output=True, text=True, timeout=120,
        )  # fmt: skip
    finally:
        node.terminate()
        output, _ = node.communicate(timeout=30)
    assert stand_in.returncode == 0, stand_in.stderr
    return json.loads(stand_in.stdout.splitlines()[-1]), output


@pytest.mark.parametrize("where", ["this venv", "oldest"])
def test_the_node_sends_the_trajectory_and_opens_the_gripper_only_on_the_pull(
    ros_env, shared_planner, client_venv, where
):
    """The node on this venv's Python, and on the oldest Python the client distribution allows (ROS Noetic's 3.8,
    with Debian's rospy), in a venv of only that distribution."""
    python = PYTHON if where == "this venv" else client_venv(where) / "bin" / "python3"
    seen, output = hand_over(ros_env, shared_planner, "pull", pull_timeout_s=20, python=python)
    events = [s["event"] for s in seen["status"]]
    assert "gripper" in seen, (events, seen["status"], output[-3000:])
    trajectory = seen["trajectory"]
    assert trajectory["joint_names"][0] == "r_shoulder_pan_joint" and len(trajectory["joint_names"]) == 7
    assert trajectory["points"][0]["positions"] == REST and trajectory["points"][0]["time_from_start"] == 0.0
    assert seen["pose"]["frame_id"] == "world"
    assert {"position": seen["gripper"]["position"], "max_effort": seen["gripper"]["max_effort"]} == OPEN.model_dump()
    assert seen["pull_at"] is not None and seen["gripper"]["at"] >= seen["pull_at"], (
        "the gripper opened before the pull"
    )
    assert events[-2:] == ["moving", "released"]
    moving = seen["status"][-2]  # the trajectory's closest pair to the person, at the plan's 3 cm clearance
    assert moving["closest_m"] >= 0.03 and len(moving["closest_pair"]) == 2 and moving["closest_at_s"] >= 0.0


def test_malformed_joint_states_are_reported_once_and_without_a_pull_the_gripper_stays_closed(ros_env, shared_planner):
    seen, output = hand_over(ros_env, shared_planner, "keep", pull_timeout_s=2)
    status = seen["status"]
    events = [s["event"] for s in status]
    assert events[-3:] == ["failed", "moving", "kept"], (status, output[-3000:])
    malformed = [s for s in status if s["event"] == "malformed"]
    assert seen["malformed_published"] >= 20 and len(malformed) == 1, (seen["malformed_published"], status)
    assert malformed[0]["topic"] == "/joint_states" and "9 names but 8 positions" in malformed[0]["reason"]
    failed = status[events.index("failed")]["reason"]
    counted = re.search(r"no joint state on /joint_states yet \((\d+) malformed message\(s\) on /joint_states", failed)
    assert counted and int(counted.group(1)) > 1, failed
    assert status[-1]["reason"] == "no pull within 2 s" and "gripper" not in seen and "trajectory" in seen
