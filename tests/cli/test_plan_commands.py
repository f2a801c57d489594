"""The service commands of the `handover` CLI: plan, objects, serve."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import pytest
from typer.testing import CliRunner

from service.cli.main import app
from service.wire import ObjectSummary, PlanResponse
from tests.live import loopback_socket

runner = CliRunner()
TINY = ["--region", "1", "1", "2", "--orientations", "4", "--resolution", "0.05", "1.0"]
HANDOVER = Path(sys.executable).with_name("handover")


def test_plan_prints_a_table_of_the_ranked_plans():
    result = runner.invoke(app, ["plan", "mug", "-g", "shelf_right_upright", *TINY, "--top-k", "2"])
    assert result.exit_code == 0, result.output
    summary, _, header, rule, *rows = result.stdout.strip().splitlines()
    assert summary.startswith("mug -> shelf_right_upright, ranked by expected cost: ") and "candidates" in summary
    assert header.split()[:3] == ["rank", "robot", "grasp"] and set(rule) <= {"-", " "}
    assert [row.split()[0] for row in rows] == ["1", "2"]


def test_plan_json_is_a_plan_response_with_the_options_applied():
    result = runner.invoke(app, ["plan", "mug", *TINY, "--metric", "feasibility", "--top-k", "1", "--json"])
    assert result.exit_code == 0, result.output
    response = PlanResponse.model_validate_json(result.stdout)
    assert response.metric == "feasibility" and len(response.plans) == 1 and response.handover_poses == 8


def test_plan_names_the_bad_argument():
    unknown = runner.invoke(app, ["plan", "cup"])
    assert unknown.exit_code == 2 and "'OBJECT'" in unknown.output and "unknown object 'cup'" in unknown.output
    goal = runner.invoke(app, ["plan", "mug", "-g", "moon"])
    assert goal.exit_code == 2 and "'--goal'" in goal.output and "no goal 'moon'" in goal.output
    bad = runner.invoke(app, ["plan", "mug", "--resolution", "0", "1"])
    assert bad.exit_code == 2 and "human_resolution.metres" in bad.output


def test_objects_lists_the_built_in_objects():
    table = runner.invoke(app, ["objects"])
    assert table.exit_code == 0 and [line.split()[0] for line in table.stdout.splitlines()[2:]] == [
        "glass",
        "mug",
        "pitcher",
        "plate",
    ]
    listed = [ObjectSummary.model_validate(o) for o in json.loads(runner.invoke(app, ["objects", "--json"]).stdout)]
    assert [o.name for o in listed] == ["glass", "mug", "pitcher", "plate"] and listed[1].goals


def test_serve_runs_the_service_until_interrupted_and_its_first_request_works():
    sock = loopback_socket()
    port = sock.getsockname()[1]
    sock.close()
    env = {**os.environ, "HANDOVER_COMPUTE_WORKERS": "3"}
    process = subprocess.Popen(
        [HANDOVER, "serve", "--port", str(port), "--workers", "1"], env=env, stderr=subprocess.PIPE, text=True
    )
    try:
        banner = [process.stderr.readline() for _ in range(2)]
        deadline = time.monotonic() + 60
        while True:
            try:
                health = httpx.get(f"http://127.0.0.1:{port}/healthz").json()
                break
            except httpx.ConnectError:
                assert process.poll() is None and time.monotonic() < deadline, "the server did not start"
                time.sleep(0.1)
        assert health["workers"] == 1  # the option over the variable
        first = banner[1].strip()
        assert first.startswith(f"curl -s http://127.0.0.1:{port}/v1/plan -H 'content-type: application/json'")
        answer = subprocess.run(["bash", "-c", first], capture_output=True, text=True, check=True)
        assert len(PlanResponse.model_validate_json(answer.stdout).plans) == 3
    finally:
        process.send_signal(signal.SIGINT)
        process.communicate(timeout=30)
    assert process.returncode == 0


def test_sigterm_answers_the_plans_in_flight_then_exits_0():
    sock = loopback_socket()
    port = sock.getsockname()[1]
    sock.close()
    url = f"http://127.0.0.1:{port}"
    process = subprocess.Popen([HANDOVER, "serve", "--port", str(port)], stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                httpx.get(f"{url}/healthz")
                break
            except httpx.ConnectError:
                assert process.poll() is None and time.monotonic() < deadline, "the server did not start"
                time.sleep(0.1)
        # About a second on this machine (2026-12-20); the signal goes once the server reports it running.
        slow = {"object": "mug", "goals": ["shelf_right_upright"], "region": {"counts": [4, 4, 4], "orientations": 64}}
        answers: list[httpx.Response] = []
        client = threading.Thread(target=lambda: answers.append(httpx.post(f"{url}/v1/plan", json=slow, timeout=60)))
        client.start()
        while httpx.get(f"{url}/healthz").json()["running"] == 0:
            assert client.is_alive(), "the plan ended before the server reported it running"
            time.sleep(0.01)
        stopped = time.monotonic()
        process.send_signal(signal.SIGTERM)
        client.join(timeout=30)
        assert process.wait(timeout=30) == 0
        assert time.monotonic() - stopped < 15
        assert answers and answers[0].status_code == 200 and PlanResponse.model_validate_json(answers[0].text).plans
        with pytest.raises(httpx.ConnectError):
            httpx.get(f"{url}/healthz")
    finally:
        if process.poll() is None:
            process.kill()
