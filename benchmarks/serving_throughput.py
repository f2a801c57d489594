"""Throughput of the HTTP service with 1 and 2 worker processes, and a plan in-process next to a busy process
under each thread policy. Prints JSON.

    .venv/bin/python benchmarks/serving_throughput.py [--requests 40] [--concurrency 4] [--rounds 2]
        [--neighbour-runs 3] [--only throughput|neighbour]

Throughput: a real server (`handover serve --port P --workers N`, its queue set long enough that nothing is
refused), warmed up, then a separate load-generator process (this script with `--load URL`, which imports no
torch) sends `requests` small plans (the mug, 8 handover poses x 61 robot grasps, top 1) from `concurrency`
threads, each with its own `clients.http.HandoverClient`. The servers run one after the other, 1 then 2 workers,
`rounds` times (a shared machine drifts: compare the rounds' medians); each run reports plans/s, latency and the
CPU seconds of the API process and of its workers per plan.

Busy neighbour: the default plan (the mug, goal `shelf_right_upright`) in a fresh process per policy, alone and
next to one busy process (`python -c 'while True: pass'`), `neighbour-runs` timed plans after a warm-up:
torch's defaults (all cores, OpenMP threads spinning while they wait), `service.runtime.threads.configure()`
(all cores, `OMP_WAIT_POLICY=PASSIVE`), and `configure(1)` (one thread).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

from common import free_port, threaded_load

from clients.http import HandoverClient
from clients.retry import Retry
from service.wire import PlanRequest

SMALL = PlanRequest.model_validate(
    {
        "object": "mug",
        "region": {"counts": [1, 1, 2], "orientations": 4},
        "human_resolution": {"metres": 0.05, "radians": 1.0},
        "top_k": 1,
    }
)


def cpu_seconds(pid: int) -> float:
    """User and system CPU seconds of a process so far (Linux); NaN once it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return math.nan
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def children(pid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(stat[1]) == pid:
                found.append(int(entry.name))
    return found


def command_line(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def load(url: str, requests: int, concurrency: int) -> dict[str, Any]:
    """The load generator: `requests` plans from `concurrency` threads, each with its own client."""
    computed: list[float] = []  # the planner's own time, `timings_s.total`
    local = threading.local()

    def plan() -> None:
        if not hasattr(local, "client"):
            local.client = HandoverClient(url, timeout_s=120, retry=Retry(retries=0))
        computed.append(local.client.plan(SMALL).timings_s["total"])

    result = threaded_load(plan, requests, concurrency)
    return {**result, "planner_p50_ms": 1e3 * statistics.median(computed) if computed else None}


def serve(workers: int, requests: int, concurrency: int, torch_threads: int | None, log: Path | None) -> dict[str, Any]:
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    env = {**os.environ, "HANDOVER_LOG_LEVEL": "warning", "HANDOVER_COMPUTE_MAX_QUEUE": str(4 * concurrency)}
    if torch_threads is not None:
        env["HANDOVER_COMPUTE_TORCH_THREADS"] = str(torch_threads)
    handover = Path(sys.executable).with_name("handover")
    stderr = open(log, "ab") if log is not None else subprocess.DEVNULL  # noqa: SIM115
    server = subprocess.Popen(
        [handover, "serve", "--port", str(port), "--workers", str(workers)], env=env, stderr=stderr
    )
    try:
        with HandoverClient(url, timeout_s=120, retry=Retry(retries=50, backoff_s=0.2, max_backoff_s=0.5)) as client:
            health = client.health()
            warm = [threading.Thread(target=client.plan, args=(SMALL,)) for _ in range(2 * workers)]
            for thread in warm:  # every worker warm, and each has planned
                thread.start()
            for thread in warm:
                thread.join()
        pool = [pid for pid in children(server.pid) if "resource_tracker" not in command_line(pid)]
        before = cpu_seconds(server.pid), sum(cpu_seconds(p) for p in pool)
        generator = [sys.executable, __file__, "--load", url, "--requests", str(requests)]
        out = subprocess.run(
            [*generator, "--concurrency", str(concurrency)], capture_output=True, text=True, check=True
        )
        result: dict[str, Any] = {"workers": health.workers, **json.loads(out.stdout)}
        api, compute = cpu_seconds(server.pid) - before[0], sum(cpu_seconds(p) for p in pool) - before[1]
        result["api_cpu_ms_per_plan"] = 1e3 * api / requests
        result["worker_cpu_ms_per_plan"] = 1e3 * compute / requests
        return result
    finally:
        server.terminate()
        server.wait(timeout=60)


NEIGHBOUR_PLAN = """
import json, statistics, sys, time
policy, runs = sys.argv[1], int(sys.argv[2])
if policy != "torch default":
    from service.runtime.threads import configure
    configure(None if policy == "configure()" else 1)
import torch
from service.runtime.planning import run_plan
from service.wire import PlanRequest
request = PlanRequest(object="mug", goals=["shelf_right_upright"])
run_plan(request)
seconds = []
for _ in range(runs):
    start = time.perf_counter()
    run_plan(request)
    seconds.append(time.perf_counter() - start)
print(json.dumps({"threads": torch.get_num_threads(), "median_s": statistics.median(seconds), "min_s": min(seconds)}))
"""
POLICIES = ("torch default", "configure()", "configure(1)")


def plan_in_process(policy: str, runs: int) -> dict[str, Any]:
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_WAIT_POLICY", "OMP_NUM_THREADS")}
    command = [sys.executable, "-c", NEIGHBOUR_PLAN, policy, str(runs)]
    out = subprocess.run(command, capture_output=True, text=True, check=True, env=env)
    return json.loads(out.stdout)


def neighbour(runs: int) -> list[dict[str, Any]]:
    results = []
    for policy in POLICIES:
        alone = plan_in_process(policy, runs)
        busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        try:
            beside = plan_in_process(policy, runs)
        finally:
            busy.kill()
            busy.wait()
        results.append(
            {
                "policy": policy,
                "threads": alone["threads"],
                "alone_median_s": alone["median_s"],
                "busy_neighbour_median_s": beside["median_s"],
                "slowdown": beside["median_s"] / alone["median_s"],
            }
        )
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--requests", type=int, default=40)
    parser.add_argument("--concurrency", type=int, default=4)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--neighbour-runs", type=int, default=3)
    parser.add_argument("--only", choices=["throughput", "neighbour"])
    parser.add_argument("--torch-threads", type=int, help="each worker's (default: the cores // workers)")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--server-log", type=Path, help="append the servers' stderr to this file")
    parser.add_argument("--load", metavar="URL", help="run as the load generator against URL")
    args = parser.parse_args()
    if args.load:
        print(json.dumps(load(args.load, args.requests, args.concurrency)))
        return
    result: dict[str, Any] = {
        "benchmark": "serving_throughput",
        "cpus": os.cpu_count(),
        "torch_threads": args.torch_threads,
    }
    result["load_average_before"] = os.getloadavg()
    if args.only != "neighbour":
        runs = [
            serve(w, args.requests, args.concurrency, args.torch_threads, args.server_log)
            for _ in range(args.rounds)
            for w in args.workers
        ]
        result["throughput"] = runs
        rate = {w: statistics.median(r["plans_per_s"] for r in runs if r["workers"] == w) for w in args.workers}
        result["median_plans_per_s"] = rate
        if {1, 2} <= rate.keys():
            result["speedup_2_over_1"] = rate[2] / rate[1]
    if args.only != "throughput":
        result["busy_neighbour"] = neighbour(args.neighbour_runs)
    result["load_average_after"] = os.getloadavg()
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
