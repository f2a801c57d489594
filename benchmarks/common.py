"""What the serving benchmarks share: free loopback ports, the small plan they send, and a threaded load loop."""

from __future__ import annotations

import socket
import statistics
import threading
import time
from collections.abc import Callable
from typing import Any

from clients.errors import ServiceError
from service.wire import PlanRequest

# The mug, 8 handover poses, one goal, coarse grids, top 1: a few tenths of a second.
TINY = PlanRequest.model_validate(
    {
        "object": "mug",
        "goals": ["shelf_right_upright"],
        "region": {"counts": [1, 1, 2], "orientations": 4},
        "human_resolution": {"metres": 0.05, "radians": 1.0},
        "robot_resolution": {"metres": 0.05, "radians": 1.0},
        "top_k": 1,
    }
)


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM, socket.IPPROTO_TCP) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, round(q * len(ordered)) - 1))]


def threaded_load(call: Callable[[], Any], requests: int, concurrency: int) -> dict[str, Any]:
    """`requests` calls of `call` from `concurrency` threads: plans/s, latency, and failures by status."""
    seconds: list[float] = []
    failures: dict[str, int] = {}
    lock = threading.Lock()
    remaining = iter(range(requests))

    def worker() -> None:
        while True:
            with lock:
                if next(remaining, None) is None:
                    return
            start = time.perf_counter()
            try:
                call()
            except ServiceError as error:
                with lock:
                    failures[str(error.status_code)] = failures.get(str(error.status_code), 0) + 1
            with lock:
                seconds.append(time.perf_counter() - start)

    threads = [threading.Thread(target=worker) for _ in range(concurrency)]
    start = time.perf_counter()
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    wall = time.perf_counter() - start
    return {
        "requests": requests,
        "concurrency": concurrency,
        "failures": failures,
        "wall_s": wall,
        "plans_per_s": requests / wall,
        "p50_ms": 1e3 * statistics.median(seconds),
        "p90_ms": 1e3 * percentile(seconds, 0.9),
    }
