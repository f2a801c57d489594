"""The planning service on real worker processes and the real planner: answers as in-process, as a model or as
JSON; a client that goes away frees the worker within a second; the deadline; load shedding from the settings;
stop drains. One service (one worker) serves the module, on an event loop of its own thread; the last test stops
it.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Iterator
from typing import Any

import pytest

from service.core.errors import PlanningTimeoutError
from service.runtime.errors import CancelledRequestError, OverloadedError, ShuttingDownError
from service.runtime.planning import run_evaluate, run_plan
from service.runtime.replies import error_reply
from service.runtime.service import PlanningService
from service.runtime.settings import Settings
from service.wire import EvaluateRequest, EvaluateResponse, PlanRequest, PlanResponse
from tests.live import TINY_PLAN
from tests.runtime.test_pool import Loop, Switch, timed

# One thread: a second one would wait for a core whenever another process is busy (a shared test machine).
SETTINGS = Settings(
    compute={"workers": 1, "torch_threads": 1, "max_queue": 1},
    limits={"max_human_ik_targets": 3_000_000, "max_ik_solutions": 2_000_000_000},
)
TINY = PlanRequest.model_validate(TINY_PLAN)
# About 6.5 s on one thread (2026-12-20, the bounded search: 2.7 s bounding and scoring the poses that may hold its
# plans, 2.5 s counting the others' available candidates), in parts of a few milliseconds: far past the tests'
# waits, on a faster machine too (1.4 billion IK solutions in the full search, within SETTINGS' limits; 0.8 GB).
SLOW = PlanRequest.model_validate(
    {"object": "mug", "swivel_samples": 256, "region": {"counts": [4, 4, 4], "orientations": 128}}
)
POSE = {"position": {"x": 0.4, "y": -0.1, "z": 1.2}}
EVALUATE = EvaluateRequest.model_validate(
    {"object": "mug", "human_resolution": TINY_PLAN["human_resolution"], "world_T_object": POSE, "object_T_tool": POSE}
)


@pytest.fixture(scope="module")
def loop() -> Iterator[Loop]:
    running = Loop()
    yield running
    running.close()


@pytest.fixture(scope="module")
def service(loop: Loop) -> Iterator[PlanningService]:
    planning = PlanningService(SETTINGS)

    async def start() -> None:
        planning.start()
        await planning.ready()

    loop.run(start())
    yield planning
    loop.run(planning.stop(5))


@pytest.fixture()
def idle(service: PlanningService, loop: Loop) -> PlanningService:
    async def settle() -> None:
        await service.ready()  # a test may have replaced the worker
        while service.pool.stats() != (0, 0):
            await asyncio.sleep(0.02)

    loop.run(settle())
    return service


def without_timings(response: PlanResponse | EvaluateResponse) -> dict[str, Any]:
    return response.model_dump(exclude={"timings_s"})


def test_plans_and_evaluations_answer_as_in_process_as_models_or_json(idle, loop):
    scored = idle.telemetry.registry.get_sample_value("handover_candidates_scored_total") or 0.0
    model = loop.run(idle.plan(TINY, time.perf_counter()))
    text = loop.run(idle.plan_json(TINY, time.perf_counter()))
    assert isinstance(model, PlanResponse) and isinstance(text, str)
    expected = without_timings(run_plan(TINY))
    assert without_timings(model) == expected == without_timings(PlanResponse.model_validate_json(text))
    assert idle.telemetry.registry.get_sample_value("handover_candidates_scored_total") == scored + 2 * model.candidates
    evaluation = loop.run(idle.evaluate(EVALUATE, time.perf_counter()))
    evaluation_text = loop.run(idle.evaluate_json(EVALUATE, time.perf_counter()))
    expected_evaluation = without_timings(run_evaluate(EVALUATE))
    assert without_timings(evaluation) == expected_evaluation
    assert without_timings(EvaluateResponse.model_validate_json(evaluation_text)) == expected_evaluation


def test_a_client_that_goes_away_frees_the_worker_within_a_second(idle, loop):
    (pid,) = idle.pool.pids()
    gone = Switch()

    async def scenario() -> tuple[Any, float]:
        job = asyncio.ensure_future(timed(idle.plan(SLOW, time.perf_counter(), disconnected=gone)))
        await asyncio.sleep(1.0)  # scoring by now
        assert idle.pool.stats() == (1, 0)
        gone.on = True
        start = time.perf_counter()
        result, _ = await job
        while idle.pool.stats()[0]:
            await asyncio.sleep(0.01)
        freed_s = time.perf_counter() - start
        return result, freed_s

    result, freed_s = loop.run(scenario())
    assert isinstance(result, CancelledRequestError) and gone.asked >= 4  # asked every 0.2 s
    # The planner stopped at its next check, within the grace (else its worker would have been replaced); freed_s
    # adds the poll (0.2 s) to that.
    assert freed_s < 1.0 + 0.2 + 0.1 and idle.pool.pids() == [pid]
    reply = error_reply(result, SETTINGS)
    assert reply is not None and (reply.status, reply.kind) == (499, "cancelled")


def test_a_plan_past_its_budget_stops_in_the_worker_and_answers_504(idle, loop):
    budget = SETTINGS.compute.plan_time_budget_s
    result, seconds = loop.run(timed(idle.plan(SLOW, time.perf_counter() - budget + 0.5)))
    assert isinstance(result, PlanningTimeoutError) and "exceeded its time budget" in str(result)
    assert seconds < 0.5 + SETTINGS.compute.cancel_grace_s
    reply = error_reply(result, SETTINGS)
    assert reply is not None and reply.status == 504 and "HANDOVER_COMPUTE_PLAN_TIME_BUDGET_S" in reply.details[0].msg


def test_past_the_queue_of_the_settings_a_request_is_refused_with_retry_after(idle, loop):
    gone = Switch()

    async def scenario() -> tuple[list[Any], Any]:
        accepted = [asyncio.ensure_future(idle.plan(SLOW, time.perf_counter(), disconnected=gone)) for _ in range(2)]
        await asyncio.sleep(0.2)
        assert idle.pool.stats() == (1, 1)  # one on the worker, one waiting (compute.max_queue = 1)
        refused, _ = await timed(idle.plan(TINY, time.perf_counter()))
        gone.on = True
        return await asyncio.gather(*accepted, return_exceptions=True), refused

    results, refused = loop.run(scenario())
    assert all(isinstance(r, CancelledRequestError) for r in results) and isinstance(refused, OverloadedError)
    reply = error_reply(refused, SETTINGS)
    assert reply is not None and reply.status == 503 and reply.kind == "overloaded"
    assert reply.headers["Retry-After"] == str(reply.retry_after_s)
    assert "1 requests already wait for its 1 workers" in reply.details[0].msg


def test_stop_lets_the_accepted_requests_finish_refuses_new_ones_and_ends_the_workers(idle, loop):
    processes = [w.process for w in idle.pool.workers]

    async def scenario() -> tuple[Any, Any, list[int | None]]:
        accepted = asyncio.ensure_future(idle.plan(TINY, time.perf_counter()))
        await asyncio.sleep(0.05)
        stopping = asyncio.ensure_future(idle.stop(grace_s=20))
        await asyncio.sleep(0.05)
        refused, _ = await timed(idle.plan(TINY, time.perf_counter()))
        await stopping
        return await accepted, refused, [p.exitcode for p in processes]

    answered, refused, exit_codes = loop.run(scenario())
    assert isinstance(answered, PlanResponse) and answered.plans
    assert isinstance(refused, ShuttingDownError)
    reply = error_reply(refused, SETTINGS)
    assert reply is not None and (reply.status, reply.kind) == (503, "shutting_down")
    assert exit_codes == [0] and idle.pool.pids() == []
