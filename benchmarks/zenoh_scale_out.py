"""Throughput of planners behind one zenoh router: 1 and 2 planner processes side by side in one run. Prints
JSON.

    .venv/bin/python benchmarks/zenoh_scale_out.py [--requests 60] [--concurrency 4] [--rounds 2]

A zenoh router (a bare zenoh session in router mode, in its own process, on a free loopback port), and behind
it `planners` processes (`handover serve --zenoh --zenoh-mode client --zenoh-connect ROUTER`, each with one
worker of one torch thread, as one process per core would be deployed). After every planner is warm, a
separate load-generator process (this script with `--load ROUTER`, which imports no torch) sends `requests`
small plans (the mug, 8 handover poses, one goal, coarse grids, top 1) from `concurrency` threads through one
`clients.zenoh.ZenohClient` (a client of the router), which spreads its queries over the planners it sees
alive. Each planner's share of the queries is read from its `/metrics` (`handover_zenoh_answers_total`).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx
from common import TINY, free_port, threaded_load

from clients.zenoh import Retry, ZenohClient

ROUTER = """
import sys, zenoh
from service.wire.zenoh import session_config
session = zenoh.open(session_config("router", [sys.argv[1]], []))
print("ready", flush=True)
sys.stdin.read()  # until the benchmark closes our stdin
session.close()
"""
ANSWERED = re.compile(r'handover_zenoh_answers_total\{key="plan",status="200"\} ([0-9.e+]+)')


def load(router: str, requests: int, concurrency: int, planners: int) -> dict[str, Any]:
    """The load generator: `requests` plans from `concurrency` threads over one client of the router."""
    with ZenohClient([router], mode="client", timeout_s=120, retry=Retry(retries=10, backoff_s=0.2)) as client:
        deadline = time.monotonic() + 60
        while len(client.planners()) < planners:  # every planner's liveliness token seen
            assert time.monotonic() < deadline, "the planners did not all appear"
        for _ in range(2 * planners):  # the client's own warm-up: each planner asked at least once
            client.plan(TINY)
        return threaded_load(lambda: client.plan(TINY), requests, concurrency)


def answered(url: str) -> float:
    return sum(float(n) for n in ANSWERED.findall(httpx.get(f"{url}/metrics", timeout=10).text))


def run(planners: int, requests: int, concurrency: int) -> dict[str, Any]:
    router = f"tcp/127.0.0.1:{free_port()}"
    env = {
        **os.environ,
        "HANDOVER_LOG_LEVEL": "warning",
        "HANDOVER_COMPUTE_WORKERS": "1",
        "HANDOVER_COMPUTE_TORCH_THREADS": "1",
        "HANDOVER_COMPUTE_MAX_QUEUE": str(4 * concurrency),
    }
    zenohd = subprocess.Popen([sys.executable, "-c", ROUTER, router], stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    assert zenohd.stdout is not None and zenohd.stdout.readline().strip() == b"ready"
    handover = Path(sys.executable).with_name("handover")
    servers, urls = [], []
    try:
        for _ in range(planners):
            port = free_port()
            urls.append(f"http://127.0.0.1:{port}")
            command = [handover, "serve", "--port", str(port), "--zenoh", "--zenoh-mode", "client"]
            command += ["--zenoh-connect", router]
            servers.append(subprocess.Popen(command, env=env, stderr=subprocess.DEVNULL))
        for url in urls:
            deadline = time.monotonic() + 120
            while True:
                try:
                    if httpx.get(f"{url}/healthz", timeout=1).status_code == 200:
                        break
                except httpx.TransportError:
                    pass
                assert time.monotonic() < deadline, f"the planner at {url} did not start"
                time.sleep(0.2)
        before = [answered(url) for url in urls]
        generator = [sys.executable, __file__, "--load", router, "--requests", str(requests)]
        generator += ["--concurrency", str(concurrency), "--planners", str(planners)]
        out = subprocess.run(generator, capture_output=True, text=True, check=True)
        result: dict[str, Any] = {"planners": planners, **json.loads(out.stdout)}
        result["answered_by_each"] = [answered(url) - b for url, b in zip(urls, before, strict=True)]
        return result
    finally:
        for server in servers:
            server.terminate()
        for server in servers:
            server.wait(timeout=60)
        assert zenohd.stdin is not None
        zenohd.stdin.close()
        zenohd.wait(timeout=30)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--requests", type=int, default=60)
    parser.add_argument("--concurrency", type=int, default=4)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--load", metavar="ROUTER", help="run as the load generator against ROUTER")
    parser.add_argument("--planners", type=int, default=1, help="with --load: how many planners to wait for")
    args = parser.parse_args()
    if args.load:
        print(json.dumps(load(args.load, args.requests, args.concurrency, args.planners)))
        return
    result: dict[str, Any] = {"benchmark": "zenoh_scale_out", "cpus": os.cpu_count()}
    result["load_average_before"] = os.getloadavg()
    runs = [run(n, args.requests, args.concurrency) for _ in range(args.rounds) for n in (1, 2)]
    result["runs"] = runs
    rate = {n: statistics.median(r["plans_per_s"] for r in runs if r["planners"] == n) for n in (1, 2)}
    result["median_plans_per_s"] = rate
    result["speedup_2_over_1"] = rate[2] / rate[1]
    result["load_average_after"] = os.getloadavg()
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
