"""The `handover` command line."""

from xml.etree import ElementTree as ET

from typer.testing import CliRunner

import service.http.app
from service.cli.main import app
from service.runtime.settings import Settings, ZenohSettings
from service.zenoh.bridge import ZenohBridge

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


def test_plan_draws_the_best_plan_and_study_commands_are_mounted(tmp_path):
    image = tmp_path / "plan.png"
    arguments = ["plan", "glass", "--goal", "table_front_upright", "--orientations", "8", "--top-k", "1"]
    result = runner.invoke(app, [*arguments, "--resolution", "0.04", "0.8", "--plot", str(image)])
    assert result.exit_code == 0, result.output
    assert image.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert runner.invoke(app, ["study", "--help"]).exit_code == 0


def test_help_shows_the_wire_defaults():
    text = " ".join(runner.invoke(app, ["plan", "--help"], env={"COLUMNS": "300"}).output.split())
    assert "(default 3 3 3)" in text and "(default 32)" in text and "grid spacing (default 0.04 0.3927)" in text
    studies = " ".join(runner.invoke(app, ["study", "case", "--help"], env={"COLUMNS": "300"}).output.split())
    assert "(default 0.04 0.3927 and 0.02 0.3927)" in studies


def test_serve_options_override_the_variables(monkeypatch):
    for name in Settings.env_names():
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("HANDOVER_ZENOH_CONNECT", "tcp/10.0.0.1:7447")
    monkeypatch.setenv("HANDOVER_ZENOH_MODE", "peer")
    served: list[Settings] = []
    companions: list[list[object]] = []

    def serve(settings: Settings, with_it: list[object] | None = None) -> None:
        served.append(settings)
        companions.append(with_it or [])

    monkeypatch.setattr(service.http.app, "serve", serve)
    assert runner.invoke(app, ["serve", "--zenoh", "--zenoh-mode", "client", "--port", "0"]).exit_code == 0
    assert runner.invoke(app, ["serve", "--zenoh-listen", "tcp/127.0.0.1:7450"]).exit_code == 0
    with_zenoh, http_only = served
    assert with_zenoh.zenoh == ZenohSettings(enabled=True, mode="client", listen=[], connect=["tcp/10.0.0.1:7447"])
    assert with_zenoh.http.port == 0 and http_only.http.port == 8000 and not http_only.zenoh.enabled
    assert http_only.zenoh.listen == ["tcp/127.0.0.1:7450"]
    assert companions == [[ZenohBridge], []]  # the zenoh bridge runs beside HTTP only when enabled


def test_serve_names_a_bad_variable(monkeypatch):
    monkeypatch.setenv("HANDOVER_COMPUTE_WORKERS", "lots")
    result = runner.invoke(app, ["serve"])
    assert result.exit_code == 2 and "HANDOVER_COMPUTE_WORKERS" in result.output


def test_fit_reads_a_request_file_prints_the_model_and_names_a_bad_observation(tmp_path):
    import json

    from service.wire.fit import FitRequest, FitResponse

    observation = FitRequest.model_json_schema()["examples"][0]["observations"][0]
    request = {"observations": [observation], "human_resolution": {"metres": 0.05, "radians": 1.0}}
    good, bad = tmp_path / "fit.json", tmp_path / "bad.yaml"
    good.write_text(json.dumps(request))
    bad.write_text(json.dumps({**request, "observations": [observation, {**observation, "grasp": "handle"}]}))
    result = runner.invoke(app, ["fit", str(good), "--json"])
    assert result.exit_code == 0, result.output
    assert FitResponse.model_validate_json(result.output).observations == 1
    table = runner.invoke(app, ["fit", str(good)])
    assert table.exit_code == 0 and "lambda" in table.output and "q*[6]" in table.output
    refused = runner.invoke(app, ["fit", str(bad)], env={"COLUMNS": "300"})
    assert refused.exit_code == 2 and "observations.1.grasp" in " ".join(refused.output.split())
