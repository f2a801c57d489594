"""docs/zenoh.md, docs/robot.md and the README's zenoh example: the serve command is the tests' planner, and the
robot-side commands and Python example work as written against a planner (on free ports instead of the defaults;
zenoh is opened only in child processes). The command run on a robot, which needs its joint states, is run as
`tests/clients/test_zenoh.py::test_the_robot_command_executes_the_plan_on_the_controller_keys`."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

from service.wire.zenoh import DEFAULT_ENDPOINT
from tests.docs.pages import DOCS, README, block_after, blocks, commands
from tests.zenoh_live import ROOT, Planner

ZENOH = (DOCS / "zenoh.md").read_text()
ROBOT = (DOCS / "robot.md").read_text()
README_ZENOH = commands(block_after(README.read_text(), "**zenoh**", "bash"))
REST = [-0.5, 0.3, -1.0, -1.2, 0.5, -0.8, 0.2]
KEYS = ["pr2/r_arm_controller/command", "pr2/handover_pose", "pr2/r_gripper_controller/command"]


@pytest.fixture(scope="module")
def planner():
    planner = Planner().start()
    try:
        yield planner.wait_ready()
    finally:
        assert planner.stop()


def run(command: str, planner: Planner) -> str:
    assert DEFAULT_ENDPOINT in command
    command = command.replace(DEFAULT_ENDPOINT, planner.endpoint)
    result = subprocess.run(["bash", "-c", command], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    return result.stdout


def test_the_serve_commands_are_the_tests_planner():
    serve = " ".join([".venv/bin/handover", *Planner(7447, 8000).arguments()])
    assert commands(blocks(ZENOH, "bash")[0]) == [serve]
    assert README_ZENOH[0] == serve


def test_the_robot_commands_run(planner):
    planners, dry_run = commands(blocks(ROBOT, "bash")[0])
    assert re.fullmatch(r"[0-9a-f]{1,32}\n", run(planners, planner))  # a zenoh id: hex, leading zeros dropped
    for command in (dry_run, README_ZENOH[1]):
        publications = json.loads(run(command, planner))
        assert [p["key"] for p in publications] == KEYS
        assert publications[0]["message"]["points"][0]["positions"] == REST


def test_the_python_example_runs(planner):
    (block,) = blocks(ROBOT, "python")
    assert DEFAULT_ENDPOINT in block
    code = block.replace(DEFAULT_ENDPOINT, planner.endpoint)
    result = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "1 planner(s)" in out and "1 plan published on handover/v1/plans/pr2/<request id>" in out
    assert "422 ['body', 'goals', 0]" in out and re.search(r"^\d+ points, the gripper opens after [\d.]+ s$", out, re.M)
