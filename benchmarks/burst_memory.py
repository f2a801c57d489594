"""Resident memory and answers of a server under a burst of 100 concurrent default plans. Prints JSON.

    .venv/bin/python benchmarks/burst_memory.py [--clients 100] [--retries 0 20]

The server is `handover serve` with its default settings (one worker per core, the default queue) in its own
process. For each value of `retries`, a separate load-generator process (this script with `--load URL`, which
imports no torch) opens `clients` connections and sends one default plan (the mug, goal
`shelf_right_upright`) on each at once, with the async client and that many retries (honouring the server's
Retry-After). Meanwhile this process samples, every 50 ms, the resident memory (VmRSS) of the server and of
its worker processes; it reports the peak of their sum during the burst, the sum before it, just after it and
5 s later, and each process's peak (VmHWM) at the end.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import statistics
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Any

from common import free_port

from clients.errors import ServiceError
from clients.http import AsyncHandoverClient, HandoverClient, Retry
from service.wire import PlanRequest

DEFAULT = PlanRequest(object="mug", goals=["shelf_right_upright"])
MB = 1024


def status_kib(pid: int, field: str) -> int:
    """A memory field of /proc/PID/status in KiB (0 once the process is gone)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith(field + ":"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0


def tree(pid: int) -> list[int]:
    """`pid` and its children (the server's workers and multiprocessing's resource tracker)."""
    found = [pid]
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    found.append(int(entry.name))
            except OSError:
                continue
    return found


async def burst(url: str, clients: int, retries: int) -> dict[str, Any]:
    """The load generator: `clients` default plans at once, each on its own connection."""
    statuses: Counter[str] = Counter()
    seconds: list[float] = []

    async def one() -> None:
        async with AsyncHandoverClient(url, timeout_s=300, retry=Retry(retries=retries)) as client:
            start = time.perf_counter()
            try:
                await client.plan(DEFAULT)
                statuses["200"] += 1
                seconds.append(time.perf_counter() - start)
            except ServiceError as error:
                statuses[str(error.status_code)] += 1

    start = time.perf_counter()
    await asyncio.gather(*(one() for _ in range(clients)))
    return {
        "clients": clients,
        "retries": retries,
        "statuses": dict(statuses),
        "wall_s": time.perf_counter() - start,
        "answered_p50_s": statistics.median(seconds) if seconds else None,
        "answered_max_s": max(seconds) if seconds else None,
    }


def measure(url: str, server: int, clients: int, retries: int) -> dict[str, Any]:
    def total() -> int:
        return sum(status_kib(pid, "VmRSS") for pid in tree(server))

    samples: list[int] = []
    done = threading.Event()

    def sample() -> None:
        while not done.is_set():
            samples.append(total())
            time.sleep(0.05)

    before = total()
    sampler = threading.Thread(target=sample)
    sampler.start()
    generator = [sys.executable, __file__, "--load", url, "--clients", str(clients), "--retries", str(retries)]
    try:
        out = subprocess.run(generator, capture_output=True, text=True, check=True)
    finally:
        done.set()
        sampler.join()
    after = total()
    time.sleep(5)
    return {
        **json.loads(out.stdout),
        "rss_mb": {
            "before": before / MB,
            "peak_during": max(samples, default=0) / MB,
            "just_after": after / MB,
            "5_s_after": total() / MB,
        },
        "peak_rss_per_process_mb": {str(pid): status_kib(pid, "VmHWM") / MB for pid in tree(server)},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--clients", type=int, default=100)
    parser.add_argument("--retries", type=int, nargs="+", default=[0, 20])
    parser.add_argument("--load", metavar="URL", help="run as the load generator against URL")
    args = parser.parse_args()
    if args.load:
        print(json.dumps(asyncio.run(burst(args.load, args.clients, args.retries[0]))))
        return
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    handover = Path(sys.executable).with_name("handover")
    env = {**os.environ, "HANDOVER_LOG_LEVEL": "warning"}
    server = subprocess.Popen([handover, "serve", "--port", str(port)], env=env, stderr=subprocess.DEVNULL)
    try:
        with HandoverClient(url, timeout_s=120, retry=Retry(retries=50, backoff_s=0.2, max_backoff_s=0.5)) as client:
            health = client.health()
            client.plan(DEFAULT)
        runs = [measure(url, server.pid, args.clients, r) for r in args.retries]
    finally:
        server.terminate()
        server.wait(timeout=60)
    print(json.dumps({"benchmark": "burst_memory", "cpus": os.cpu_count(), "workers": health.workers, "runs": runs}))


if __name__ == "__main__":
    main()
