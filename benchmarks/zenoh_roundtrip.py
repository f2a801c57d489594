"""zenoh query round trip of a tiny plan beside HTTP, against one `handover serve --zenoh` in its own process.
Prints JSON.

    .venv/bin/python benchmarks/zenoh_roundtrip.py [--runs 100]

The server has the default settings (2 workers) and listens on free loopback ports (zenoh: a peer, multicast
scouting off). This process (no torch) sends the same tiny plan (the mug, 8 handover poses, 1 goal, coarse
grids, top 1) alternately as a zenoh query (`ZenohClient.plan`) and an HTTP POST (`HandoverClient.plan`, one
kept-alive connection), `runs` times each after a warm-up. Besides the latency, the overhead per request is
the latency minus the planner's own `timings_s.total`.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

from common import TINY, free_port

from clients.http import HandoverClient, Retry
from clients.zenoh import Retry as ZenohRetry
from clients.zenoh import ZenohClient
from service.wire import PlanRequest, PlanResponse


def percentiles(seconds: list[float]) -> dict[str, float]:
    ordered = sorted(seconds)
    return {
        "p50_ms": round(1e3 * statistics.median(ordered), 2),
        "p99_ms": round(1e3 * ordered[min(len(ordered) - 1, round(0.99 * len(ordered)) - 1)], 2),
        "mean_ms": round(1e3 * statistics.fmean(ordered), 2),
    }


def timed(call: Callable[[PlanRequest], PlanResponse]) -> tuple[float, PlanResponse]:
    start = time.perf_counter()
    response = call(TINY)
    return time.perf_counter() - start, response


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=100)
    args = parser.parse_args()
    zenoh_port, http_port = free_port(), free_port()
    endpoint, url = f"tcp/127.0.0.1:{zenoh_port}", f"http://127.0.0.1:{http_port}"
    handover = Path(sys.executable).with_name("handover")
    command = [handover, "serve", "--port", str(http_port), "--zenoh", "--zenoh-listen", endpoint]
    env = {**os.environ, "HANDOVER_LOG_LEVEL": "warning"}
    server = subprocess.Popen(command, env=env, stderr=subprocess.DEVNULL)
    try:
        with (
            HandoverClient(url, retry=Retry(retries=10, backoff_s=0.2)) as http,
            ZenohClient([endpoint], retry=ZenohRetry(retries=10, backoff_s=0.2)) as zenoh,
        ):
            http.health()
            transports: dict[str, Callable[[PlanRequest], PlanResponse]] = {"zenoh": zenoh.plan, "http": http.plan}
            for _ in range(5):  # warm-up
                for call in transports.values():
                    call(TINY)
            latency: dict[str, list[float]] = {name: [] for name in transports}
            overhead: dict[str, list[float]] = {name: [] for name in transports}
            for _ in range(args.runs):
                for name, call in transports.items():
                    seconds, response = timed(call)
                    latency[name].append(seconds)
                    overhead[name].append(seconds - response.timings_s["total"])
    finally:
        server.terminate()
        server.wait(30)
    result = {
        "runs": args.runs,
        "request": "mug, 8 handover poses, goal shelf_right_upright, 0.05 m / 1 rad grids, top 1",
        "latency": {name: percentiles(values) for name, values in latency.items()},
        "overhead": {name: percentiles(values) for name, values in overhead.items()},
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version()},
    }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
