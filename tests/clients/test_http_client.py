"""The HTTP clients against a real server: typed round trips, errors, retries, timeouts, concurrency."""

from __future__ import annotations

import asyncio
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from xml.etree import ElementTree as ET

import httpx
import pytest

from clients.http import AsyncHandoverClient, HandoverClient, Retry, ServiceError
from clients.retry import retry_after
from service.runtime.settings import Settings
from service.wire import EvaluateRequest, ObjectSpec, PlanRequest, PlanResponse
from service.wire.fit import FitRequest, FitResponse, ObservedHandover, personalised
from tests.live import TINY_PLAN, LiveServer, loopback_socket

TINY = PlanRequest.model_validate(TINY_PLAN)
FAST_RETRY = Retry(retries=3, backoff_s=0.05)


@pytest.fixture(scope="module")
def server() -> Iterator[LiveServer]:
    """A server whose queue holds the concurrent tests' requests (shedding is tested in tests/runtime)."""
    with LiveServer(Settings(compute={"max_queue": 32})) as live:
        yield live


@pytest.fixture()
def client(server: LiveServer) -> Iterator[HandoverClient]:
    with HandoverClient(server.url, timeout_s=30) as c:
        yield c


class CountingTransport(httpx.HTTPTransport):
    """Counts the requests it sends (each try of a retried call)."""

    def __init__(self) -> None:
        super().__init__()
        self.sent = 0

    def handle_request(self, request: httpx.Request) -> httpx.Response:
        self.sent += 1
        return super().handle_request(request)


class AsyncCountingTransport(httpx.AsyncHTTPTransport):
    def __init__(self) -> None:
        super().__init__()
        self.sent = 0

    async def handle_async_request(self, request: httpx.Request) -> httpx.Response:
        self.sent += 1
        return await super().handle_async_request(request)


def without_timings(response: PlanResponse) -> dict[str, object]:
    return response.model_dump(exclude={"timings_s"})


def test_the_client_imports_without_torch():
    modules = "clients.http, clients.executor, clients.urdf, service.wire"
    code = f"import sys; import {modules}; assert 'torch' not in sys.modules, 'torch'"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def test_plan_and_evaluate_round_trip_as_wire_models(client):
    request = TINY.model_copy(update={"goals": ["shelf_right_upright"]})
    response = client.plan(request)
    assert isinstance(response, PlanResponse) and response.object == "mug" and len(response.plans) == 1
    best = response.plans[0]
    evaluation = client.evaluate(
        EvaluateRequest(
            object="mug",
            goals=["shelf_right_upright"],
            human_resolution=TINY.human_resolution,
            world_T_object=best.world_T_object,
            object_T_tool=best.object_T_tool,
        )
    )
    assert evaluation.plan is not None and evaluation.plan.robot_q is not None
    assert evaluation.plan.scores.expected_cost == pytest.approx(best.scores.expected_cost, rel=1e-4)
    assert sum(c.probability for c in evaluation.handover_configurations) == pytest.approx(1.0, abs=1e-6)
    observed = ObservedHandover(
        object="mug",
        world_T_object=best.world_T_object.model_dump(),
        object_T_tool=best.object_T_tool.model_dump(),
        grasp=best.grasp_distribution[0].grasp,
        q=best.most_probable.q,
    )
    fit = client.fit(FitRequest(observations=[observed], human_resolution=TINY.human_resolution))
    assert isinstance(fit, FitResponse) and fit.observations == 1 and fit.converged
    assert client.plan(personalised(request, fit.model)).person_model == fit.model


def test_objects_urdfs_health_and_metrics(client):
    names = [o.name for o in client.objects()]
    assert names == ["glass", "mug", "pitcher", "plate"]
    spec = client.object_spec("glass")
    assert isinstance(spec, ObjectSpec) and spec.name == "glass" and spec.human_grasps[0].Bw
    assert ET.fromstring(client.human_urdf(1.6, "left").split("?>", 1)[1]).get("name") == "human_left_arm"
    assert "r_gripper_tool_frame" in client.pr2_urdf(0.1)
    health = client.health()
    assert health.status == "ok" and health.workers == 2
    assert "handover_http_requests_total" in client.metrics()


def test_error_statuses_raise_with_the_status_and_body_and_are_not_retried(server):
    transport = CountingTransport()
    with HandoverClient(server.url, retry=FAST_RETRY, transport=transport) as client:
        with pytest.raises(ServiceError) as unknown_goal:
            client.plan(TINY.model_copy(update={"goals": ["moon"]}))
        with pytest.raises(ServiceError) as unknown_object:
            client.object_spec("cup")
    assert unknown_goal.value.status_code == 422 and unknown_goal.value.body is not None
    assert unknown_goal.value.body.detail[0].loc == ["body", "goals", 0]
    assert "body.goals.0: object 'mug' has no goal 'moon'" in str(unknown_goal.value)
    assert unknown_object.value.status_code == 404 and "HTTP 404" in str(unknown_object.value)
    assert transport.sent == 2


def test_connection_failures_are_retried_with_backoff_then_raised():
    sock = loopback_socket()  # bound, not listening: connections are refused
    transport = CountingTransport()
    url = f"http://127.0.0.1:{sock.getsockname()[1]}"
    start = time.perf_counter()
    with HandoverClient(url, retry=FAST_RETRY, transport=transport) as client, pytest.raises(httpx.ConnectError):
        client.health()
    sock.close()
    assert transport.sent == 4
    assert time.perf_counter() - start >= 0.05 + 0.1 + 0.2


def test_a_server_that_comes_up_during_the_retries_answers():
    sock = loopback_socket()
    live = LiveServer(sock=sock)
    starter = threading.Timer(0.3, live.__enter__)
    starter.start()
    try:
        with HandoverClient(live.url, retry=Retry(retries=8, backoff_s=0.05)) as client:
            assert client.health().status == "ok"
    finally:
        starter.join()
        live.__exit__()


def test_a_read_timeout_is_raised_not_retried(server):
    transport = CountingTransport()
    # The default mug request at 128 orientations: about half a second, ten times the client's timeout.
    slow = PlanRequest.model_validate({"object": "mug", "region": {"orientations": 128}})
    with (
        HandoverClient(server.url, timeout_s=0.05, retry=FAST_RETRY, transport=transport) as client,
        pytest.raises(httpx.ReadTimeout),
    ):
        client.plan(slow)
    assert transport.sent == 1


def test_twenty_concurrent_plans_all_succeed_with_the_same_answer(server):
    async def run() -> list[PlanResponse]:
        async with AsyncHandoverClient(server.url, timeout_s=60) as client:
            return await asyncio.gather(*(client.plan(TINY) for _ in range(20)))

    responses = asyncio.run(run())
    assert len(responses) == 20
    assert all(without_timings(r) == without_timings(responses[0]) for r in responses)
    assert len(responses[0].plans) == 1


def test_the_async_client_raises_service_errors_and_retries_connections(server):
    async def run() -> None:
        async with AsyncHandoverClient(server.url) as client:
            with pytest.raises(ServiceError) as error:
                await client.plan(TINY.model_copy(update={"object": "cup"}))
            assert error.value.status_code == 422 and error.value.body is not None
            assert error.value.body.detail[0].loc == ["body", "object"]
            assert (await client.health()).status == "ok"
        sock = loopback_socket()
        transport = AsyncCountingTransport()
        url = f"http://127.0.0.1:{sock.getsockname()[1]}"
        async with AsyncHandoverClient(url, retry=FAST_RETRY, transport=transport) as refused:
            with pytest.raises(httpx.ConnectError):
                await refused.objects()
        sock.close()
        assert transport.sent == 4

    asyncio.run(run())


def test_a_shedding_planners_retry_after_is_honoured_then_its_answer_taken():
    """503 with Retry-After twice, then the answer: the client waits as told (not its own backoff) and succeeds."""
    answers = iter([(503, {"retry-after": "0.3"}), (503, {"retry-after": "0"}), (200, {})])
    times: list[float] = []

    def planner(request: httpx.Request) -> httpx.Response:
        times.append(time.monotonic())
        status, headers = next(answers)
        body = {"detail": [{"loc": [], "msg": "busy", "type": "overloaded"}]}
        return httpx.Response(status, headers=headers, json=body if status != 200 else [])

    transport = httpx.MockTransport(planner)
    with HandoverClient("http://planner", retry=Retry(retries=3, backoff_s=5.0), transport=transport) as client:
        assert client.objects() == []
    assert len(times) == 3 and 0.3 <= times[1] - times[0] < 2.0 and times[2] - times[1] < 2.0  # 0.3 s plus jitter
    assert retry_after("Wed, 21 Oct 2015 07:28:00 GMT") == 0.0 and retry_after("soon") is None
    assert retry_after(None) is None and retry_after("2.5") == 2.5


def test_a_retry_after_is_waited_in_full_and_spread_by_the_jitter():
    """Clients refused together come back spread over [Retry-After, (1 + jitter) Retry-After], never sooner."""
    waits = [Retry(jitter=0.5).delay(0, 2.0) for _ in range(200)]
    assert min(waits) >= 2.0 and max(waits) <= 3.0 and max(waits) - min(waits) > 0.5
    assert Retry(jitter=0.0).delay(0, 2.0) == 2.0 and Retry(max_retry_after_s=1.0, jitter=0.0).delay(0, 9.0) == 1.0
