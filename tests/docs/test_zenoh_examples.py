"""The README's zenoh section: its settings are documented, and its commands and Python example work as written
against a planner (on free ports instead of the defaults; zenoh is opened only in child processes). The example
run on a robot, which needs its joint states, is run as `test_the_robot_command_executes_the_plan_on_the_...`."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from service.zenoh_settings import ENV
from service.zenoh_wire import DEFAULT_ENDPOINT
from tests.zenoh_live import ROOT, Planner

README = Path(__file__).resolve().parents[1] / "README.md"
SECTION = README.read_text().split("\n## zenoh interface\n", 1)[1].split("\n## ", 1)[0]
BASH = re.findall(r"```bash\n(.*?)```", SECTION, flags=re.S)
PYTHON = re.findall(r"```python\n(.*?)```", SECTION, flags=re.S)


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


def test_every_zenoh_setting_is_documented():
    for name in ENV.values():
        assert f"`{name}`" in SECTION, name


def test_the_serve_command_is_the_tests_planner():
    planner = Planner(7447, 8000)
    assert BASH[0].strip() == " ".join([".venv/bin/handover", *planner.arguments()])


def test_the_robot_commands_run(planner):
    planners, dry_run = BASH[1].strip().splitlines()
    assert re.fullmatch(r"[0-9a-f]{32}\n", run(planners, planner))
    publications = json.loads(run(dry_run, planner))
    assert [p["key"] for p in publications] == ["pr2/r_arm_controller/command", "pr2/r_gripper_controller/command"]
    assert publications[0]["message"]["points"][0]["positions"] == [-0.5, 0.3, -1.0, -1.2, 0.5, -0.8, 0.2]


def test_the_python_example_runs(planner):
    (block,) = PYTHON
    assert DEFAULT_ENDPOINT in block
    code = block.replace(DEFAULT_ENDPOINT, planner.endpoint)
    result = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "1 planner(s)" in out and "1 plan published on handover/v1/plans/pr2/<request id>" in out
    assert "422 ['body', 'goals', 0]" in out and re.search(r"^\d+ points, the gripper opens after [\d.]+ s$", out, re.M)
