"""The `handover` command line."""

import json
from xml.etree import ElementTree as ET

from typer.testing import CliRunner

from service.cli import app

runner = CliRunner()


def test_urdf_prints_loadable_models():
    human = runner.invoke(app, ["urdf", "human", "--stature", "1.6", "--side", "left"])
    assert human.exit_code == 0
    assert ET.fromstring(human.stdout.split("?>", 1)[1]).get("name") == "human_left_arm"
    pr2 = runner.invoke(app, ["urdf", "pr2", "--torso", "0.1"])
    assert pr2.exit_code == 0 and "r_gripper_tool_frame" in pr2.stdout


def test_urdf_rejects_bad_values_with_the_parameter_named():
    result = runner.invoke(app, ["urdf", "human", "--stature", "9"])
    assert result.exit_code == 2 and "stature" in result.output
    assert runner.invoke(app, ["urdf", "robot"]).exit_code == 2


def test_demo_reports_solutions_and_throughput():
    result = runner.invoke(app, ["demo", "--seed", "1"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert report["human_arm"]["solutions"] > 0 and report["human_arm"]["max_position_error_m"] < 1e-4
    assert report["pr2"]["solutions"] > 0
    assert report["closed_form_batch"]["solved_fraction"] >= 0.995


def test_plan_draws_the_best_plan_and_study_commands_are_mounted(tmp_path):
    image = tmp_path / "plan.png"
    arguments = ["plan", "glass", "--goal", "table_front_upright", "--orientations", "8", "--top-k", "1"]
    result = runner.invoke(app, [*arguments, "--resolution", "0.04", "0.8", "--plot", str(image)])
    assert result.exit_code == 0, result.output
    assert image.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert runner.invoke(app, ["study", "--help"]).exit_code == 0
