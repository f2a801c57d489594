"""The compute pool runs planner calls on worker threads with their own torch threads."""

import math
import threading

import anyio
import torch

from service.runtime.pool import ComputePool
from service.runtime.telemetry import Telemetry


def test_the_pool_runs_jobs_off_the_loop_with_its_torch_threads():
    threads = torch.get_num_threads() + 1  # not what a new thread would get anyway
    pool = ComputePool(size=2, torch_threads=threads, telemetry=Telemetry())

    async def run() -> tuple[int, bool]:
        pool.start()
        loop_thread = threading.get_ident()
        return await pool.run(lambda: (torch.get_num_threads(), threading.get_ident() != loop_thread), math.inf)

    assert anyio.run(run) == (threads, True)
    assert torch.get_num_threads() == threads - 1
