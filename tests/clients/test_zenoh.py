"""The zenoh interface end to end: planners (`handover serve --zenoh`) and robot clients in separate processes over
loopback zenoh (explicit tcp/127.0.0.1 endpoints on free ports, multicast scouting off)."""

from __future__ import annotations

import json
import re
import selectors
import subprocess
import sys
import time
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from prometheus_client.parser import text_string_to_metric_families
from pydantic import TypeAdapter

from clients.executor import OPEN, Publication
from clients.messages import JointTrajectory
from kinematics import PR2Arm
from service.wire import PlanResponse
from service.wire.zenoh import URDF_ENCODING, encoding
from tests.zenoh_live import TINY_PLAN, Planner, robot, robot_process
from tests.zenoh_robot import HANDOVER_ROBOT


@pytest.fixture(scope="module")
def planners() -> Iterator[tuple[Planner, Planner]]:
    """Two planners serving the same keys, started at once; both must shut down cleanly when told to stop."""
    pair = (Planner().start(), Planner().start())
    try:
        yield pair[0].wait_ready(), pair[1].wait_ready()
    finally:
        assert [p.stop() for p in pair] == [True, True]


@pytest.fixture(scope="module")
def planner(planners: tuple[Planner, Planner]) -> Planner:
    return planners[0]


def over_http(planner: Planner, payload: str) -> dict[str, Any]:
    response = httpx.post(
        f"{planner.url}/v1/plan", content=payload, headers={"content-type": "application/json"}, timeout=60
    )
    return {"ok": response.json()} if response.is_success else {"status": response.status_code, "body": response.json()}


def without_timings(response: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in response.items() if k != "timings_s"}


def read_line(process: subprocess.Popen[str], timeout_s: float) -> str:
    assert process.stdout is not None
    with selectors.DefaultSelector() as selector:
        selector.register(process.stdout, selectors.EVENT_READ)
        assert selector.select(timeout_s), "no line from the robot process in time"
    return process.stdout.readline()


def test_the_robot_side_imports_without_torch():
    modules = "clients.zenoh, clients.executor, clients.urdf, clients.messages, clients.cli, service.wire.zenoh"
    code = f"import sys; import {modules}; assert 'torch' not in sys.modules, 'torch'"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def test_query_round_trip_gives_the_http_answer(planner):
    result = robot("round_trip", [planner.endpoint], TINY_PLAN)
    plan = PlanResponse.model_validate(result["plan"])
    assert len(plan.plans) == 1 and plan.plans[0].robot_q is not None and len(plan.plans[0].robot_q) == 7
    assert without_timings(result["plan"]) == without_timings(over_http(planner, json.dumps(TINY_PLAN))["ok"])
    evaluation = result["evaluation"]["plan"]
    assert evaluation["scores"]["expected_cost"] == pytest.approx(plan.plans[0].scores.expected_cost, rel=1e-4)
    assert result["fit"]["observations"] == 1 and result["fit"]["model"]["rationality"] > 0
    assert len(result["planners"]) == 1  # the planner's zenoh id, in hex without leading zeros
    assert re.fullmatch(r"[0-9a-f]{1,32}", result["planners"][0])


SLOW_PLAN = {"object": "mug", "region": {"orientations": 128}, "top_k": 5}  # about half a second: 10x the timeout
HUGE_REGION = {"counts": [50, 50, 50], "orientations": 4096}
BAD = {
    "malformed JSON": ('{"object": "mug", ', 422, ["body"]),
    "NaN": ('{"object": "mug", "goals": [{"position": {"x": NaN, "y": 0, "z": 1}}]}', 422, ["body"]),  # not JSON
    "unknown goal": (json.dumps({**TINY_PLAN, "goals": ["moon"]}), 422, ["body", "goals", 0]),
    "over a limit": (json.dumps({**TINY_PLAN, "region": HUGE_REGION}), 413, ["body"]),
}


def test_bad_payloads_get_the_http_error_bodies_and_the_next_query_succeeds(planner):
    payloads = [["plan", payload.encode().hex()] for payload, _, _ in BAD.values()]
    results = robot("raw_queries", [planner.endpoint], [*payloads, ["plan", json.dumps(TINY_PLAN).encode().hex()]])
    for (name, (payload, status, loc)), result in zip(BAD.items(), results, strict=False):
        assert result == over_http(planner, payload), name
        assert result["status"] == status and result["body"]["detail"][0]["loc"][: len(loc)] == loc, name
    assert len(results[-1]["ok"]["plans"]) == 1


def test_a_payload_over_the_body_size_limit_is_refused_at_once_as_over_http(planner):
    size = 5 * 1024 * 1024  # over the default 4 MiB
    result = robot("oversized", [planner.endpoint], size, TINY_PLAN)
    padded = '{"object": "mug", "goals": [' + '"a", ' * ((size - 34) // 5) + '"b"]}'
    assert result["refused"] == over_http(planner, padded)
    assert result["refused"]["status"] == 413 and "HANDOVER_LIMITS_MAX_BODY_BYTES" in str(result["refused"]["body"])
    assert result["seconds"] < 2.0 and result["after"]


def test_pubsub_round_trip_answers_each_request_on_its_own_key(planner):
    bad = {**TINY_PLAN, "goals": ["moon"]}
    results = robot("pubsub", [planner.endpoint], "pr2", [TINY_PLAN, bad, TINY_PLAN])
    assert [len(r["ok"]["plans"]) if "ok" in r else r["status"] for r in results] == [1, 422, 1]
    assert results[1]["body"]["detail"][0]["loc"] == ["body", "goals", 0]


def test_no_answer_within_the_client_timeout_raises_a_timeout(planner):
    assert robot("timeout", [planner.endpoint], SLOW_PLAN, 0.05) == "PlannerTimeoutError"


def test_with_no_planner_the_retries_end_in_an_error():
    nowhere = Planner().endpoint  # a free port nobody listens on
    assert robot("nobody", [nowhere], TINY_PLAN) == ["NoPlannerError", "NoPlannerError"]


def test_planners_share_the_keys_and_a_query_reaches_one(planners):
    result = robot("share_keys", [p.endpoint for p in planners], TINY_PLAN)
    assert len(result["planners"]) == 2
    assert result["best_matching"] == [200] and result["all"] == [200, 200]
    assert result["plans"] == 1


def zenoh_answers(planner: Planner) -> float:
    """The plans a planner has answered over zenoh (its /metrics)."""
    text = httpx.get(f"{planner.url}/metrics", timeout=10).text
    return sum(
        sample.value
        for family in text_string_to_metric_families(text)
        for sample in family.samples
        if sample.name == "handover_zenoh_answers_total" and sample.labels.get("key") == "plan"
    )


def test_two_planners_behind_one_router_share_a_clients_queries():
    router = Planner(mode="router").start().wait_ready()
    behind = Planner(mode="client", connect=[router.endpoint]).start().wait_ready()
    try:
        result = robot("spread", [router.endpoint], "client", TINY_PLAN, 6)
        assert len(result["planners"]) == 2 and result["answered"] == [1] * 6
        assert zenoh_answers(router) == zenoh_answers(behind) == 3  # round robin over the two
    finally:
        assert [p.stop() for p in (behind, router)] == [True, True]


def test_the_planner_answers_the_pr2_urdf_as_over_http_and_refuses_bad_parameters(planner):
    result = robot(
        "urdf", [planner.endpoint], [0.0, 0.33, 0.5], ["", "torso=0.1", "torso=abc", "torso=nan", "torso=-1"]
    )
    over_http = {
        t: httpx.get(f"{planner.url}/v1/models/pr2.urdf", params={"torso": t}, timeout=30) for t in (0.0, 0.33)
    }
    assert result["default"] == PR2Arm().urdf == httpx.get(f"{planner.url}/v1/models/pr2.urdf", timeout=30).text
    assert [r.get("ok") for r in result["texts"][:2]] == [over_http[0.0].text, over_http[0.33].text]
    assert result["texts"][1]["ok"] == PR2Arm(torso=0.33).urdf
    too_high = result["texts"][2]
    assert too_high["status"] == 422 and too_high["body"]["detail"][0]["loc"] == ["query", "torso"]
    (default,), (low,) = result["raw"][:2]
    assert default == {"encoding": URDF_ENCODING, "payload": PR2Arm().urdf}
    assert low == {"encoding": URDF_ENCODING, "payload": PR2Arm(torso=0.1).urdf}
    for (answer,), value in zip(result["raw"][2:], ["abc", "nan", "-1"], strict=True):
        http = httpx.get(f"{planner.url}/v1/models/pr2.urdf", params={"torso": value}, timeout=30)
        assert answer["encoding"] == encoding(422) and http.status_code == 422, value
        assert json.loads(answer["payload"]) == http.json(), value  # the HTTP error body, loc ["query", "torso"]


TINY_CLI = ["--object", "mug", "-g", "shelf_right_upright", "--resolution", "0.05", "1.0", "--region", "1", "1", "2"]
TINY_CLI += ["--orientations", "4", "--top-k", "1", "--velocity-scale", "1.0"]
REST = [-0.5, 0.3, -1.0, -1.2, 0.5, -0.8, 0.2]


def test_the_robot_command_executes_the_plan_on_the_controller_keys(planner):
    """Without --urdf, the arm model is the planner's URDF, fetched over zenoh."""
    result = robot("controllers", [planner.endpoint], REST, TINY_CLI)
    assert result["returncode"] == 0, result["stderr"]
    assert "plan 1 (" in result["stderr"] and "then the gripper opens" in result["stderr"]
    (arm,) = result["received"]["pr2/r_arm_controller/command"]
    trajectory = JointTrajectory.model_validate(arm)
    assert trajectory.joint_names == result["joint_names"] == PR2Arm().joint_names
    assert trajectory.points[0].positions == REST
    assert result["received"]["pr2/r_gripper_controller/command"] == [OPEN.model_dump()]


def robot_command(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(HANDOVER_ROBOT), *args], capture_output=True, text=True, timeout=90)


def test_a_dry_run_with_a_urdf_file_prints_the_commands_for_its_arm_model(planner, tmp_path):
    urdf = tmp_path / "pr2.urdf"
    slow = 0.25  # rad/s for every joint: the trajectory must keep to the file's velocity limits, not the planner's
    urdf.write_text(re.sub(r'velocity="[^"]*"', f'velocity="{slow}"', PR2Arm().urdf))
    current = [str(q) for q in REST]
    result = robot_command(
        "plan", *TINY_CLI, "--urdf", str(urdf), "--dry-run", "--current", *current, "--connect", planner.endpoint
    )
    assert result.returncode == 0, result.stderr
    arm, pose, gripper = TypeAdapter(list[Publication]).validate_json(result.stdout)
    assert (arm.key, pose.key, gripper.key) == (
        "pr2/r_arm_controller/command",
        "pr2/handover_pose",
        "pr2/r_gripper_controller/command",
    )
    assert isinstance(arm.message, JointTrajectory) and gripper.message == OPEN
    assert arm.message.joint_names == PR2Arm().joint_names and arm.message.points[0].positions == REST
    velocities = [abs(v) for point in arm.message.points for v in point.velocities]
    assert max(velocities) <= slow + 1e-9  # --velocity-scale 1.0 in TINY_CLI


def test_a_urdf_file_without_the_arm_is_refused_before_connecting(tmp_path):
    urdf = tmp_path / "other.urdf"
    urdf.write_text('<robot name="other"><link name="torso_lift_link"/></robot>')
    nowhere = Planner().endpoint  # nobody listens: the file is read first
    result = robot_command("plan", *TINY_CLI, "--urdf", str(urdf), "--dry-run", "--connect", nowhere)
    assert result.returncode == 2 and "no link 'r_gripper_tool_frame'" in result.stderr, result.stderr
    urdf.write_text("<robot><link></robot")
    result = robot_command("plan", *TINY_CLI, "--urdf", str(urdf), "--dry-run", "--connect", nowhere)
    assert result.returncode == 2 and "malformed XML" in result.stderr, result.stderr


def wait_until_computing(planner: Planner, timeout_s: float = 30.0) -> None:
    """Until the planner's compute pool (shared by HTTP and zenoh) runs a computation."""
    deadline = time.monotonic() + timeout_s
    while httpx.get(f"{planner.url}/healthz", timeout=5).json()["running"] == 0:
        assert time.monotonic() < deadline, "the planner computes nothing"
        time.sleep(0.02)


def test_a_client_waiting_across_a_planner_restart_gets_its_answer_and_a_stop_answers_the_query_in_flight():
    first = Planner().start().wait_ready()
    client = robot_process("across_restart", [first.endpoint], TINY_PLAN, SLOW_PLAN)
    assert client.stdin is not None
    second: Planner | None = None
    try:
        assert json.loads(read_line(client, 60)) == {"first": 1}
        assert first.stop()
        client.stdin.write("go\n")
        time.sleep(1.0)
        assert client.poll() is None, "the client gave up while the planner was down"
        second = Planner(first.zenoh_port, first.http_port).start()
        restarted = json.loads(read_line(client, 90))
        assert restarted["planners_before"] == [] and restarted["second"] == 1 and restarted["retries"] >= 1
        second.wait_ready()
        client.stdin.write("go\n")
        wait_until_computing(second)
        assert second.stop(), "the planner did not shut down cleanly with a query in flight"
        second = None
        assert len(json.loads(read_line(client, 60))["slow"]["ok"]["plans"]) == 5
        assert client.wait(30) == 0
    finally:
        client.kill()
        if second is not None:
            second.stop()
