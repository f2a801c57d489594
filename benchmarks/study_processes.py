"""Wall time of the simulation study's conditions on 1 and on 2 local worker processes, alternately in the same
run, and whether they give the same rows. Prints JSON.

    .venv/bin/python benchmarks/study_processes.py [--objects mug plate] [--goals-per-object 2] [--rounds 2]

Each run is `service.studies.simulation.simulate` on a fresh `Engine`: worker start-up (spawn, torch import) is
counted, as a study pays it. The statistics and figures after it take well under a second and are left out.
CPU seconds (this process and its ended workers) say how much work each run did, whatever else the machine ran.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import sys
import time

from service.batch.engine import Engine
from service.runtime.catalog import builtin_names
from service.runtime.threads import configure
from service.wire import PlanRequest


def cpu_seconds() -> float:
    """CPU time of this process and of its children that ended (the workers, once a run shuts them down)."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def main() -> None:
    configure()  # the thread policy of a process that plans, before the study loads torch
    from service.studies.simulation import simulate

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", nargs="+", default=list(builtin_names()))
    parser.add_argument("--goals-per-object", type=int, default=None)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--processes", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()
    request = PlanRequest(object="mug")  # the study's default search (each condition sets object and goal)
    seconds: dict[int, list[float]] = {n: [] for n in args.processes}
    cpu: dict[int, list[float]] = {n: [] for n in args.processes}
    rows: dict[int, str] = {}
    for _ in range(args.rounds):
        for processes in args.processes:
            start, cpu_start = time.perf_counter(), cpu_seconds()
            found = simulate(request, args.objects, args.goals_per_object, Engine(processes=processes), False)
            seconds[processes].append(time.perf_counter() - start)
            cpu[processes].append(cpu_seconds() - cpu_start)
            print(
                f"{processes} process(es): {seconds[processes][-1]:.1f} s, CPU {cpu[processes][-1]:.1f} s",
                file=sys.stderr,
                flush=True,
            )
            rows[processes] = json.dumps(found)
    medians = {n: statistics.median(s) for n, s in seconds.items()}
    first = args.processes[0]
    print(
        json.dumps(
            {
                "objects": args.objects,
                "goals_per_object": args.goals_per_object,
                "conditions": len(json.loads(rows[first])) // 4,
                "rounds": args.rounds,
                "seconds": {str(n): s for n, s in seconds.items()},
                "cpu_seconds": {str(n): s for n, s in cpu.items()},
                "load_average_1min_at_end": os.getloadavg()[0],
                "median_s": {str(n): m for n, m in medians.items()},
                "speed_up_over_1": {str(n): medians[first] / m for n, m in medians.items()},
                "same_rows": all(r == rows[first] for r in rows.values()),
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
