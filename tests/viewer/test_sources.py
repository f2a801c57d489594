"""`handover view --url`: the viewer plans on a running service over HTTP and shows what the runtime would plan
here; bad command lines are refused before any server starts."""

from typer.testing import CliRunner

from service.cli.main import app
from service.runtime.settings import Settings
from service.viewer.app import Viewer
from service.viewer.sources import LocalSource, RemoteSource
from service.wire import PlanRequest
from tests.live import TINY_PLAN, LiveServer, loopback_socket

REQUEST = PlanRequest.model_validate({**TINY_PLAN, "top_k": 2})
runner = CliRunner()


def free_port() -> int:
    sock = loopback_socket()
    port = sock.getsockname()[1]
    sock.close()
    return port


def test_a_viewer_on_a_running_service_shows_the_plans_the_runtime_makes():
    local = LocalSource()
    with LiveServer(Settings(compute={"workers": 1, "torch_threads": 1})) as live:
        remote = RemoteSource(live.url)
        assert remote.objects() == local.objects()
        assert remote.human_urdf(REQUEST.person) == local.human_urdf(REQUEST.person)
        viewer = Viewer(remote, REQUEST, port=free_port())
        try:
            expected = local.plan(REQUEST).plans[0]
            assert viewer.drawing.robot_q == expected.robot_q
            assert viewer.drawing.person_q == expected.grasp_distribution[0].best_q
        finally:
            viewer.server.stop()


def test_bad_command_lines_name_the_problem():
    unknown = runner.invoke(app, ["view", "cup"])
    assert unknown.exit_code == 2 and "unknown object 'cup'" in unknown.output
    goal = runner.invoke(app, ["view", "mug", "--goal", "nowhere"])
    assert goal.exit_code == 2 and "expected one goal of 'mug'" in " ".join(goal.output.split())
    refused = runner.invoke(app, ["view", "--url", f"http://127.0.0.1:{free_port()}"])
    assert refused.exit_code == 1 and "Error: the service at http://127.0.0.1:" in refused.output
