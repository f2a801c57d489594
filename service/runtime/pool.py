"""The compute pool: planner calls on at most `size` worker threads, off the event loop."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

import anyio
import torch

from service.core.errors import PlanningTimeoutError
from service.runtime.telemetry import Telemetry

T = TypeVar("T")


class ComputePool:
    """Runs planner calls on at most `size` worker threads, each with `torch_threads` intra-op threads (OpenMP's
    thread count is per calling thread, so each job sets it). `start` it on the event loop that awaits it."""

    def __init__(self, size: int, torch_threads: int, telemetry: Telemetry):
        self.size = size
        self.torch_threads = torch_threads
        self.telemetry = telemetry
        self.limiter: anyio.CapacityLimiter | None = None

    def start(self) -> None:
        self.limiter = anyio.CapacityLimiter(self.size)

    def stats(self) -> tuple[int, int]:
        """(running, waiting for a worker)."""
        if self.limiter is None:
            return 0, 0
        statistics = self.limiter.statistics()
        return statistics.borrowed_tokens, statistics.tasks_waiting

    async def run(self, job: Callable[[], T], deadline: float) -> T:
        """`job()` on a worker; PlanningTimeoutError if the deadline passes before a worker is free."""

        def timed() -> T:
            if time.perf_counter() > deadline:
                raise PlanningTimeoutError("the request waited for a free worker past its time budget")
            torch.set_num_threads(self.torch_threads)
            return job()

        with self.telemetry.computations.track_inprogress():
            return await anyio.to_thread.run_sync(timed, limiter=self.limiter)
