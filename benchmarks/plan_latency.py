"""Latency of the default plan (mug, one goal) and how it grows with the number of candidates. Prints JSON.

    .venv/bin/python benchmarks/plan_latency.py [--runs 10]

The default plan is the README's default request; the curve varies the number of object orientations (so the
number of candidates) at the default resolution. Peak RSS is the process's own (it includes torch, ~300 MB).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import torch
from memory import peak_rss_kib, reset_peak_rss
from scipy import stats

from service.runtime.planning import run_plan
from service.wire import PlanRequest


def timed(request: PlanRequest, runs: int) -> dict:
    run_plan(request)  # warm-up: first-call set-up and caches
    before = reset_peak_rss()
    seconds, scoring, response = [], [], None
    for _ in range(runs):
        start = time.perf_counter()
        response = run_plan(request)
        seconds.append(time.perf_counter() - start)
        scoring.append(response.timings_s["score"])
    assert response is not None and response.plans, response
    ordered = sorted(seconds)
    return {
        "candidates": response.candidates,
        "human_ik_targets": response.handover_poses * response.human_grasps,
        "p50_s": statistics.median(seconds),
        "p90_s": ordered[max(0, round(0.9 * len(ordered)) - 1)],
        "min_s": ordered[0],
        "score_p50_s": statistics.median(scoring),
        "candidates_per_s": response.candidates / statistics.median(seconds),
        "checked_for_reach": response.checked_for_reach,
        "peak_rss_mb": peak_rss_kib() / 1024,
        "peak_rss_increase_mb": (peak_rss_kib() - before) / 1024,
        "phases_s": {k: round(v, 4) for k, v in response.timings_s.items()},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--orientations", type=int, nargs="+", default=[8, 16, 32, 64, 128])
    args = parser.parse_args()
    default = PlanRequest(object="mug", goals=["shelf_right_upright"])
    result = {"benchmark": "plan_latency", "threads": torch.get_num_threads(), "default": timed(default, args.runs)}
    curve = []
    for count in args.orientations:
        request = default.model_copy(update={"region": default.region.model_copy(update={"orientations": count})})
        curve.append({"orientations": count} | timed(request, max(3, args.runs // 2)))
    fit = stats.linregress([c["candidates"] for c in curve], [c["p50_s"] for c in curve])
    result["curve"] = curve
    result["linear_fit"] = {
        "seconds_per_1000_candidates": fit.slope * 1000,
        "intercept_s": fit.intercept,
        "r_squared": fit.rvalue**2,
    }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
