"""Cost of the personalisation features. Prints JSON.

    .venv/bin/python benchmarks/personalization.py [--runs 3]

- the fit (`POST /v1/fit`'s work, in-process) of 5, 20 and 80 observed handovers of the mug at the default
  resolution, with joint angles: the observations' IK and the optimisation, medians over runs;
- the default plan (mug, one goal) without and with the transfer cost (`transfer_weight` 1), run alternately,
  medians and their ratio.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import torch

from service.runtime.fitting import run_fit
from service.runtime.planning import run_plan
from service.studies.personalization import people
from service.wire import PlanRequest
from service.wire.fit import FitRequest

DEFAULT = PlanRequest(object="mug", goals=["shelf_right_upright"])


def fits(runs: int) -> list[dict]:
    person = people(DEFAULT, 1, 80)[0]
    rows = []
    for n in (5, 20, 80):
        request = FitRequest(observations=list(person.observations[:n]))
        timings = [run_fit(request).timings_s for _ in range(runs)]
        rows.append(
            {
                "observations": n,
                "ik_s": statistics.median(t["ik"] for t in timings),
                "fit_s": statistics.median(t["fit"] for t in timings),
                "total_s": statistics.median(t["total"] for t in timings),
            }
        )
    return rows


def transfer(runs: int) -> dict:
    with_transfer = DEFAULT.model_copy(update={"transfer_weight": 1.0})
    run_plan(DEFAULT)  # warm-up
    off, on = [], []
    for _ in range(runs):  # alternately, so that the machine's load falls on both alike
        for request, seconds in ((DEFAULT, off), (with_transfer, on)):
            start = time.perf_counter()
            run_plan(request)
            seconds.append(time.perf_counter() - start)
    return {
        "plan_p50_s": statistics.median(off),
        "plan_with_transfer_p50_s": statistics.median(on),
        "ratio": statistics.median(on) / statistics.median(off),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=3)
    runs = parser.parse_args().runs
    print(
        json.dumps({"torch_threads": torch.get_num_threads(), "fit": fits(runs), "transfer": transfer(runs)}, indent=2)
    )


if __name__ == "__main__":
    main()
