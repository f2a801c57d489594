"""The client distribution (`clients/pyproject.toml`, `handover-clients`): the minimum Python of its code, its
dependencies, and fresh virtual environments with only it installed (the newest Python here, and the oldest it allows
with the releases pip picks there and with its dependencies' lower bounds), each of which plans against a running
planner in every wire format; the payloads they write decode, by decoders other than rosbags, to the values of the
JSON form."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from clients import ros
from tests.clients.decoders import cdr_decode, genpy_decode, without_seq
from tests.clients.venvs import CLIENTS, VENVS, python_of
from tests.test_layout import ROOT
from tests.test_packaging import GROUPS, names

FORBIDDEN = {"torch", "pytorch-kinematics", "scipy", "matplotlib", "fastapi", "uvicorn"}
REST = ["-0.5", "0.3", "-1.0", "-1.2", "0.5", "-0.8", "0.2"]
TINY = ["--object", "mug", "-g", "shelf_right_upright", "--resolution", "0.05", "1.0", "--region", "1", "1", "2"]
TINY += ["--orientations", "4", "--top-k", "1", "--current", *REST]
KINDS = {"r_arm_controller/command": "JointTrajectory", "handover_pose": "PoseStamped"}
KINDS["r_gripper_controller/command"] = "Pr2GripperCommand"


def minimum_python(*paths: Path) -> str:
    """The minimum Python 3 version vermin computes for the code under `paths` (e.g. "3.8"), annotations taken
    as evaluated (pydantic and typer evaluate them at runtime) and `X | Y` unions detected."""
    vermin = [str(Path(sys.executable).with_name("vermin")), "--no-tips", "--violations", "-t=3.8-"]
    result = subprocess.run(
        [*vermin, "--eval-annotations", "--feature", "union-types", *map(str, paths)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    found = re.search(r"Minimum required versions: (?:~2, )?([\d.]+)", result.stdout)
    assert found, result.stdout + result.stderr
    return found.group(1)


def test_the_clients_code_is_python_3_8_source():
    assert minimum_python(ROOT / "clients") == "3.8"


def test_requires_python_is_the_minimum_of_everything_the_distribution_ships():
    shipped = minimum_python(ROOT / "clients", ROOT / "service" / "wire")
    assert CLIENTS["requires-python"] == f">={shipped}"


def test_its_dependencies_are_the_base_groups_and_none_of_the_planners():
    assert names(CLIENTS["dependencies"]) == names(GROUPS["base"])
    assert not names(CLIENTS["dependencies"]) & FORBIDDEN


@pytest.fixture(scope="module", params=list(VENVS))
def venv(request: pytest.FixtureRequest, client_venv) -> Path:
    return client_venv(request.param)


def test_a_fresh_venv_has_it_without_the_planners_libraries(venv, tmp_path, request):
    script = (
        "import json, os, sys, importlib.metadata as m; import clients.cli, clients.executor, clients.http,"
        " clients.ros,"
        " clients.ros1_node, clients.zenoh, service.wire; print(json.dumps({'version': sys.version_info[:2],"
        " 'modules': sorted(sys.modules), 'clients': clients.__file__,"
        " 'node': os.access(clients.ros1_node.PACKAGE + '/scripts/handover_robot', os.X_OK),"
        " 'launch': os.path.isfile(clients.ros1_node.PACKAGE + '/launch/handover_robot.launch'),"
        " 'installed': sorted(d.metadata['Name'].lower() for d in m.distributions())}))"
    )
    python = str(venv / "bin" / "python")  # run away from the repository, whose packages a `-c` would import
    result = subprocess.run([python, "-c", script], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    found = json.loads(result.stdout)
    which = VENVS[request.node.callspec.params["venv"]][0]
    expected = subprocess.run(
        [str(python_of(which)), "-c", "import sys; print(list(sys.version_info[:2]))"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert found["version"] == json.loads(expected.stdout)
    assert found["clients"].startswith(str(venv)) and found["node"] and found["launch"]
    assert "handover-clients" in found["installed"] and "handover-planner" not in found["installed"]
    assert not FORBIDDEN & set(found["installed"]) and "torch" not in found["modules"]


def test_a_fresh_venv_plans_a_dry_run_in_every_wire_whose_payloads_decode_to_the_json_values(
    venv, shared_planner, tmp_path
):
    robot = venv / "bin" / "handover-robot"
    for wire in ros.WIRES:
        command = [str(robot), "plan", *TINY, "--dry-run", "--wire", wire, "--payloads", str(tmp_path / wire)]
        result = subprocess.run(
            [*command, "--connect", shared_planner.endpoint], capture_output=True, text=True, timeout=120
        )
        assert result.returncode == 0, result.stderr
    json_form = {topic: json.loads((tmp_path / "json" / "pr2" / topic).read_bytes()) for topic in KINDS}
    ros1_files = {
        path: KINDS["/".join(path.relative_to(tmp_path / "ros1").parts[2:])]
        for path in (tmp_path / "ros1").rglob("*")
        if path.is_file()
    }
    assert len(ros1_files) == len(KINDS)
    decoded = genpy_decode(ros1_files, (ROOT / "clients" / "msg" / "Pr2GripperCommand.msg").read_text())
    for path, kind in ros1_files.items():
        topic = "/".join(path.relative_to(tmp_path / "ros1").parts[2:])
        assert decoded[str(path)]["value"] == json_form[topic], kind
    for topic, kind in KINDS.items():
        assert cdr_decode(kind, (tmp_path / "ros2" / topic).read_bytes()) == without_seq(json_form[topic]), kind
