"""Overhead and throughput of the HTTP service on a tiny plan, beside `run_plan` in-process. Prints JSON.

    .venv/bin/python benchmarks/http_overhead.py [--runs 40] [--concurrency 1 2 4 8] [--requests 40]

The server is `handover serve` in its own process with the default settings (2 workers), once with each
worker's torch intra-op threads at 1 (the default here: 2 cores / 2 workers) and once at 2.

Latency: the same tiny plan alternately in this process (at the same torch threads) and over HTTP with the
sync client (one kept-alive connection), `runs` times each, after a warm-up. The plan's own time varies from
run to run by more than HTTP costs, so the overhead is taken per request as latency minus the planner's
`timings_s.total`, over HTTP less in-process (the in-process remainder is `run_plan`'s set-up of the problem,
which the server does too).

Throughput: a separate load-generator process (this script with `--load URL`, which imports no torch) sends
`requests` plans with the async client, at most `concurrency` at a time.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

from clients.http import AsyncHandoverClient, HandoverClient, Retry
from service.wire import PlanRequest

TINY = PlanRequest.model_validate(
    {
        "object": "mug",
        "region": {"counts": [1, 1, 2], "orientations": 4},
        "human_resolution": {"metres": 0.05, "radians": 1.0},
        "top_k": 1,
    }
)


def percentiles(seconds: list[float]) -> dict[str, float]:
    ordered = sorted(seconds)
    return {
        "p50_ms": 1e3 * statistics.median(ordered),
        "p99_ms": 1e3 * ordered[min(len(ordered) - 1, round(0.99 * len(ordered)) - 1)],
        "mean_ms": 1e3 * statistics.fmean(ordered),
    }


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM, socket.IPPROTO_TCP) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def start_server(port: int, torch_threads: int) -> subprocess.Popen[bytes]:
    handover = Path(sys.executable).with_name("handover")
    env = {**os.environ, "HANDOVER_LOG_LEVEL": "warning", "HANDOVER_COMPUTE_TORCH_THREADS": str(torch_threads)}
    return subprocess.Popen([handover, "serve", "--port", str(port)], env=env, stderr=subprocess.DEVNULL)


def latency(url: str, runs: int, torch_threads: int) -> dict[str, object]:
    import torch  # here, so that the load generator never imports torch

    from service.runtime.planning import run_plan

    torch.set_num_threads(torch_threads)
    local, remote, health = [], [], []
    local_outside, remote_outside = [], []  # latency minus the planner's own `timings_s.total`
    with HandoverClient(url, retry=Retry(retries=10, backoff_s=0.2)) as client:
        for _ in range(3):  # warm-up, both sides
            run_plan(TINY)
            client.plan(TINY)
        for _ in range(runs):
            start = time.perf_counter()
            response = run_plan(TINY)
            local.append(time.perf_counter() - start)
            local_outside.append(local[-1] - response.timings_s["total"])
            start = time.perf_counter()
            response = client.plan(TINY)
            remote.append(time.perf_counter() - start)
            remote_outside.append(remote[-1] - response.timings_s["total"])
            start = time.perf_counter()
            client.health()
            health.append(time.perf_counter() - start)
    local_p, remote_p = percentiles(local), percentiles(remote)
    outside_local, outside_remote = percentiles(local_outside), percentiles(remote_outside)
    return {
        "in_process": local_p,
        "http": remote_p,
        "difference_ms": {k: remote_p[k] - local_p[k] for k in local_p},
        "outside_planner": {"in_process": outside_local, "http": outside_remote},
        "http_overhead_ms": {k: outside_remote[k] - outside_local[k] for k in outside_local},
        "healthz_round_trip": percentiles(health),
        "in_process_plans_per_s": 1 / statistics.fmean(local),
    }


async def load(url: str, concurrency: int, requests: int) -> dict[str, object]:
    """The load generator: `requests` plans, at most `concurrency` in flight."""
    gate = asyncio.Semaphore(concurrency)
    seconds: list[float] = []
    failures = 0
    async with AsyncHandoverClient(url, timeout_s=120) as client:

        async def one() -> None:
            nonlocal failures
            async with gate:
                start = time.perf_counter()
                try:
                    await client.plan(TINY)
                except Exception:
                    failures += 1
                seconds.append(time.perf_counter() - start)

        start = time.perf_counter()
        await asyncio.gather(*(one() for _ in range(requests)))
        wall = time.perf_counter() - start
    summary = {"concurrency": concurrency, "requests": requests, "failures": failures, "plans_per_s": requests / wall}
    return summary | percentiles(seconds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=40)
    parser.add_argument("--concurrency", type=int, nargs="+", default=[1, 2, 4, 8])
    parser.add_argument("--requests", type=int, default=40)
    parser.add_argument("--load", metavar="URL", help="run as the load generator against URL")
    args = parser.parse_args()
    if args.load:
        print(json.dumps([asyncio.run(load(args.load, c, args.requests)) for c in args.concurrency]))
        return
    servers = []
    for torch_threads in (1, 2):
        port = free_port()
        url = f"http://127.0.0.1:{port}"
        server = start_server(port, torch_threads)
        try:
            run: dict[str, object] = {"torch_threads": torch_threads, "latency": latency(url, args.runs, torch_threads)}
            generator = [sys.executable, __file__, "--load", url, "--requests", str(args.requests), "--concurrency"]
            out = subprocess.run([*generator, *map(str, args.concurrency)], capture_output=True, text=True, check=True)
            run["throughput"] = json.loads(out.stdout)
        finally:
            server.terminate()
            server.wait(timeout=30)
        servers.append(run)
    result = {"benchmark": "http_overhead", "cpus": os.cpu_count(), "workers": 2, "servers": servers}
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
