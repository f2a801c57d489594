"""The compute pool, with real worker processes: jobs run there with the pool's torch threads; a full queue
refuses at once; cancelled jobs free their worker; dead, stuck and bloated workers are replaced.

One pool serves the whole module (a worker takes seconds to start), on an event loop of its own thread. The
jobs are this module's functions: a worker imports them by name.
"""

from __future__ import annotations

import asyncio
import logging
import math
import os
import signal
import threading
import time
from collections.abc import Awaitable, Callable, Coroutine, Iterator
from typing import Any, TypeVar

import pytest

from service.core.errors import PlanningTimeoutError
from service.runtime.errors import CancelledRequestError, OverloadedError, RequestError, WorkerLostError
from service.runtime.pool import ComputePool, Deadline, WorkerError
from service.runtime.replies import INTERNAL, error_reply
from service.runtime.settings import Settings
from service.runtime.telemetry import Telemetry

T = TypeVar("T")
WORKERS, QUEUE, GRACE_S, MAX_RSS_MB = 2, 2, 0.5, 1200
BALLAST: list[bytes] = []  # what `hog` keeps, in its worker


# Jobs: `job(deadline, *args)` in a worker.


def whoami(deadline: float) -> dict[str, Any]:
    import torch

    return {
        "pid": os.getpid(),
        "threads": torch.get_num_threads(),
        "interop": torch.get_num_interop_threads(),
        "wait_policy": os.environ.get("OMP_WAIT_POLICY"),
        "deadline_type": type(deadline).__name__,
    }


def nap(deadline: float, seconds: float) -> str:
    """Sleeps in slices, stopping as the planner does, at its deadline or once cancelled."""
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        if time.perf_counter() > deadline:
            raise PlanningTimeoutError("the nap exceeded its time budget")
        time.sleep(0.01)
    return "rested"


def stubborn(deadline: float, seconds: float) -> str:
    """Ignores its deadline and any cancellation."""
    time.sleep(seconds)
    return "done"


def refuse(deadline: float) -> None:
    raise RequestError(("body", "goals", 1), "object 'mug' has no goal 'moon'")


def invalid(deadline: float) -> None:
    """Raises pydantic's ValidationError, whose type cannot be rebuilt from its args alone."""
    from service.wire import Vector3

    Vector3.model_validate({"x": 11.0, "y": 0.0, "z": 0.0})


def die(deadline: float) -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def hog(deadline: float, megabytes: int) -> int:
    """Keeps `megabytes` resident after it returns."""
    BALLAST.append(b"\x01" * (megabytes * 2**20))
    return os.getpid()


class Loop:
    """An event loop on a thread of its own, for a pool that outlives one test."""

    def __init__(self) -> None:
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self.loop.run_forever, daemon=True)
        self.thread.start()

    def run(self, coroutine: Coroutine[Any, Any, T], timeout_s: float = 60) -> T:
        return asyncio.run_coroutine_threadsafe(coroutine, self.loop).result(timeout_s)

    def close(self) -> None:
        self.loop.call_soon_threadsafe(self.loop.stop)
        self.thread.join(timeout=10)
        self.loop.close()


@pytest.fixture(scope="module")
def loop() -> Iterator[Loop]:
    running = Loop()
    yield running
    running.close()


@pytest.fixture(scope="module")
def pool(loop: Loop) -> Iterator[ComputePool]:
    compute = ComputePool(
        WORKERS,
        torch_threads=1,
        telemetry=Telemetry(),
        max_queue=QUEUE,
        cancel_grace_s=GRACE_S,
        max_rss_mb=MAX_RSS_MB,
        warm=(),
    )

    async def start() -> None:
        compute.start()
        await compute.wait_ready()

    loop.run(start())
    yield compute
    loop.run(compute.stop(5))


@pytest.fixture()
def ready(pool: ComputePool, loop: Loop) -> ComputePool:
    """The pool with every worker warm and none busy (a test may have replaced one)."""

    async def settle() -> None:
        await pool.wait_ready()
        while pool.stats() != (0, 0):
            await asyncio.sleep(0.02)

    loop.run(settle())
    return pool


def sample(pool: ComputePool, name: str, **labels: str) -> float:
    value = pool.telemetry.registry.get_sample_value(name, labels or None)
    return 0.0 if value is None else value


class Switch:
    """A `disconnected` callable for the pool, turned on from the test."""

    def __init__(self) -> None:
        self.on = False
        self.asked = 0

    async def __call__(self) -> bool:
        self.asked += 1
        return self.on


async def after(seconds: float, action: Callable[[], object]) -> None:
    await asyncio.sleep(seconds)
    action()


async def timed(awaitable: Awaitable[T]) -> tuple[T | BaseException, float]:
    start = time.perf_counter()
    try:
        result: T | BaseException = await awaitable
    except Exception as error:
        result = error
    return result, time.perf_counter() - start


def test_jobs_run_in_the_worker_processes_with_the_pools_torch_threads(ready, loop):
    async def two() -> list[dict[str, Any]]:
        return await asyncio.gather(ready.run(whoami), ready.run(whoami))

    first, second = loop.run(two())
    assert {first["pid"], second["pid"]} <= set(ready.pids()) and os.getpid() not in ready.pids()
    assert first["threads"] == second["threads"] == 1 and first["interop"] == 1
    assert first["wait_policy"] == "PASSIVE" and first["deadline_type"] == "Deadline"

    async def side_by_side() -> float:
        start = time.perf_counter()
        await asyncio.gather(ready.run(nap, 0.5), ready.run(nap, 0.5))
        return time.perf_counter() - start

    assert loop.run(side_by_side()) < 0.9  # one job on each worker at once


def test_the_deadline_travels_as_a_time_of_the_worker_and_turns_true_when_cancelled():
    flag = type("Flag", (), {"value": 0})()
    deadline = Deadline(time.perf_counter() + 60, flag)
    assert not time.perf_counter() > deadline and time.perf_counter() < deadline and not deadline.passed()
    flag.value = 1
    assert time.perf_counter() > deadline and not time.perf_counter() < deadline and deadline.passed()
    assert deadline - 1 == float(deadline) - 1  # arithmetic is a plain float's


def test_an_error_comes_back_with_its_fields_and_the_workers_traceback(ready, loop):
    with pytest.raises(RequestError) as raised:
        loop.run(ready.run(refuse))
    assert raised.value.location == ("body", "goals", 1) and raised.value.message == "object 'mug' has no goal 'moon'"
    assert "in the worker process" in str(raised.value.__cause__) and "in refuse" in str(raised.value.__cause__)
    reply = error_reply(raised.value, Settings())
    assert reply is not None and (reply.status, reply.kind) == (422, "unknown_name")


def test_an_error_that_cannot_be_rebuilt_here_is_an_internal_error_not_a_hang(ready, loop):
    async def bounded() -> Any:
        return await asyncio.wait_for(ready.run(invalid), timeout=30)

    with pytest.raises(WorkerError) as raised:
        loop.run(bounded())
    assert "ValidationError in the worker" in str(raised.value) and "less than or equal" in str(raised.value.__cause__)
    assert error_reply(raised.value, Settings()) is None  # answered as INTERNAL, and logged
    assert loop.run(ready.run(whoami))["pid"] in ready.pids()  # the worker serves on


def test_a_full_queue_refuses_at_once_with_503_and_retry_after(ready, loop):
    gone = Switch()
    shed_before = sample(ready, "handover_requests_shed_total")

    async def overload() -> tuple[list[Any], Any, float, int]:
        accepted = [asyncio.ensure_future(ready.run(nap, 30, disconnected=gone)) for _ in range(WORKERS + QUEUE)]
        await asyncio.sleep(0.3)
        queued = int(sample(ready, "handover_compute_queue_length"))
        refused, seconds = await timed(ready.run(nap, 0))
        gone.on = True
        results = await asyncio.gather(*accepted, return_exceptions=True)
        return results, refused, seconds, queued

    results, refused, seconds, queued = loop.run(overload())
    assert isinstance(refused, OverloadedError) and seconds < 0.05 and queued == QUEUE
    assert all(isinstance(r, CancelledRequestError) for r in results)
    assert sample(ready, "handover_requests_shed_total") == shed_before + 1
    reply = error_reply(refused, Settings())
    assert reply is not None and (reply.status, reply.kind) == (503, "overloaded")
    assert reply.retry_after_s is not None and reply.retry_after_s >= 1
    assert reply.headers == {"Retry-After": str(reply.retry_after_s)}
    message = reply.details[0].msg
    assert "compute.max_queue" in message and "HANDOVER_COMPUTE_MAX_QUEUE" in message
    assert f"retry after {reply.retry_after_s} s" in message


def test_a_disconnected_job_is_dropped_or_stopped_and_frees_its_worker_within_a_second(ready, loop):
    pids = set(ready.pids())
    cancelled = sample(ready, "handover_requests_cancelled_total", reason="disconnected")
    gone = Switch()

    async def scenario() -> tuple[list[Any], float]:
        jobs = [asyncio.ensure_future(ready.run(nap, 30, disconnected=gone)) for _ in range(WORKERS + 1)]
        await asyncio.sleep(0.3)
        assert ready.stats() == (WORKERS, 1)
        gone.on = True
        start = time.perf_counter()
        results = await asyncio.gather(*jobs, return_exceptions=True)
        while ready.stats()[0]:
            await asyncio.sleep(0.01)
        return results, time.perf_counter() - start

    results, freed_s = loop.run(scenario())
    assert all(isinstance(r, CancelledRequestError) for r in results)
    assert freed_s < 1.0  # the poll (0.2 s) and the job's next check
    assert set(ready.pids()) == pids  # stopped cooperatively: no worker replaced
    assert sample(ready, "handover_requests_cancelled_total", reason="disconnected") == cancelled + WORKERS + 1
    assert loop.run(ready.run(nap, 0)) == "rested"


def test_deadlines_a_waiting_job_times_out_there_and_a_running_one_stops_itself(ready, loop):
    cancelled = sample(ready, "handover_requests_cancelled_total", reason="deadline")

    async def scenario() -> tuple[Any, float, Any, float]:
        soon = time.perf_counter() + 0.4
        running = [asyncio.ensure_future(timed(ready.run(nap, 30, deadline=soon))) for _ in range(WORKERS)]
        await asyncio.sleep(0.05)
        waiting, waited_s = await timed(ready.run(nap, 0, deadline=time.perf_counter() + 0.2))
        ran, ran_s = (await asyncio.gather(*running))[0]
        return waiting, waited_s, ran, ran_s

    waiting, waited_s, ran, ran_s = loop.run(scenario())
    assert isinstance(waiting, PlanningTimeoutError) and "waited for a free worker" in str(waiting)
    assert 0.15 < waited_s < 0.4
    assert isinstance(ran, PlanningTimeoutError) and "the nap exceeded its time budget" in str(ran)
    assert ran_s < 0.4 + GRACE_S
    assert sample(ready, "handover_requests_cancelled_total", reason="deadline") == cancelled + WORKERS + 1
    reply = error_reply(waiting, Settings())
    assert reply is not None and reply.status == 504


def test_a_job_that_does_not_stop_is_killed_with_its_worker_after_the_grace(ready, loop):
    gone = Switch()
    stuck = sample(ready, "handover_worker_restarts_total", reason="stuck")

    async def scenario() -> tuple[int, float]:
        job = asyncio.ensure_future(ready.run(stubborn, 30, disconnected=gone))
        await asyncio.sleep(0.3)
        (busy,) = [w for w in ready.workers if w.job is not None]
        gone.on = True
        with pytest.raises(CancelledRequestError):
            await job
        start = time.perf_counter()
        await busy.exited.wait()
        return busy.process.pid or 0, time.perf_counter() - start

    pid, killed_after_s = loop.run(scenario())
    assert killed_after_s < GRACE_S + 1.0 and pid not in ready.pids()
    assert sample(ready, "handover_worker_restarts_total", reason="stuck") == stuck + 1
    loop.run(ready.wait_ready())
    assert len(ready.pids()) == WORKERS


def test_a_crashed_worker_is_replaced_and_its_job_answers_500(ready, loop, caplog):
    crashed = sample(ready, "handover_worker_restarts_total", reason="crashed")
    with caplog.at_level(logging.ERROR, logger="service.runtime.pool"), pytest.raises(WorkerLostError) as raised:
        loop.run(ready.run(die))
    assert error_reply(raised.value, Settings()) == INTERNAL
    assert any("died (exit status -9) computing a job" in r.getMessage() for r in caplog.records)
    assert sample(ready, "handover_worker_restarts_total", reason="crashed") == crashed + 1
    loop.run(ready.wait_ready())
    assert len(ready.pids()) == WORKERS and loop.run(ready.run(nap, 0)) == "rested"


def test_a_worker_past_the_memory_limit_is_replaced_after_its_job(ready, loop):
    memory = sample(ready, "handover_worker_restarts_total", reason="memory")
    pid = loop.run(ready.run(hog, MAX_RSS_MB))  # the job itself is answered
    assert pid not in ready.pids()
    assert sample(ready, "handover_worker_restarts_total", reason="memory") == memory + 1

    async def gone() -> None:
        while any(w.process.pid == pid for w in ready.workers):
            await asyncio.sleep(0.02)

    loop.run(gone(), timeout_s=10)
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)
    loop.run(ready.wait_ready())
    assert len(ready.pids()) == WORKERS


def test_the_retry_after_follows_the_queue_and_job_times(ready):
    saved = ready.job_s
    try:
        ready.job_s = 3.0
        assert ready.retry_after() == math.ceil(3.0 * 1 / WORKERS)
        ready.job_s = 1000.0
        assert ready.retry_after() == 60
    finally:
        ready.job_s = saved
