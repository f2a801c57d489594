"""Latency of the default plan (mug, one goal) beside the previous implementation, and how the scoring grows with
the number of candidates. Prints JSON.

    .venv/bin/python benchmarks/plan_latency.py [--runs 5] [--rounds 3] [--baseline main] [--threads N]

The previous implementation is a `git worktree` of `--baseline` (main by default), made for the run and removed
after it. Each measurement is a fresh process (this script with `--measure`, the tree to import on PYTHONPATH),
the two trees alternately, `--rounds` times: the baseline with its own defaults, the baseline with this tree's
defaults spelled out in the request, and this tree, so that the code's share and the grid's share of the change
show apart, and the ranked plans of the same request can be compared. The curves grow the search at this tree's
defaults along its two axes: the handover orientations (`--orientations`: handover poses, each with its own
human IK, up to about 10^6 candidates) and the robot's grasp grid (`--robot-metres`: robot grasps, which share
the human IK of a pose). Peak RSS is the process's own (it includes torch, ~300 MB); the process CPU time of a
plan moves less than its latency on a busy machine.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path
from typing import Any

from baseline import TREE, baseline_tree, run_in

DEFAULT: dict[str, Any] = {"object": "mug", "goals": ["shelf_right_upright"]}


def measure(body: dict[str, Any], runs: int, warm_up: bool, threads: int | None) -> dict[str, Any]:
    """Time `runs` plans of `body` in this process (the tree on PYTHONPATH): latency, process CPU time, phases,
    peak RSS, plans."""
    import torch
    from memory import peak_rss_kib, reset_peak_rss

    if threads:
        torch.set_num_threads(threads)
    from service.runtime.planning import run_plan
    from service.wire import PlanRequest

    request = PlanRequest.model_validate(body)
    if warm_up:
        run_plan(request)  # first-call set-up and caches
    before = reset_peak_rss()
    seconds, cpu, scoring, response = [], [], [], None
    for _ in range(runs):
        start, start_cpu = time.perf_counter(), time.process_time()
        response = run_plan(request)
        seconds.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
        # A bounded search counts the unscored poses' available candidates apart: that is scoring work too.
        scoring.append(response.timings_s["score"] + response.timings_s.get("available", 0.0))
    assert response is not None and response.plans, response
    return {
        "threads": torch.get_num_threads(),
        "candidates": response.candidates,
        "human_grasps": response.human_grasps,
        "robot_grasps": response.candidates // response.handover_poses,
        "human_ik_targets": response.handover_poses * response.human_grasps,
        "runs": runs,
        "p50_s": statistics.median(seconds),
        "min_s": min(seconds),
        "cpu_p50_s": statistics.median(cpu),
        "score_p50_s": statistics.median(scoring),
        "score_us_per_candidate": 1e6 * statistics.median(scoring) / response.candidates,
        "checked_for_reach": response.checked_for_reach,
        "peak_rss_mb": peak_rss_kib() / 1024,
        "peak_rss_increase_mb": (peak_rss_kib() - before) / 1024,
        "phases_s": {k: round(v, 4) for k, v in response.timings_s.items()},
        "plans": [
            {
                "robot_grasp_index": plan.robot_grasp_index,
                "world_T_object": plan.world_T_object.model_dump(),
                "expected_total_cost": plan.expected_total_cost,
            }
            for plan in response.plans
        ],
    }


def current_defaults() -> dict[str, Any]:
    """This tree's request defaults that set the grid, spelled out (so that an older tree plans the same)."""
    from service.wire import PlanRequest

    request = PlanRequest.model_validate(DEFAULT)
    return DEFAULT | request.model_dump(include={"human_resolution", "robot_resolution", "swivel_samples", "region"})


def same_plans(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """The same ranked plans: grasps and poses equal, expected costs within float32 rounding."""
    return len(a["plans"]) == len(b["plans"]) and all(
        x["robot_grasp_index"] == y["robot_grasp_index"]
        and all(
            abs(u - v) < 1e-6
            for part in ("position", "orientation")
            for u, v in zip(x["world_T_object"][part].values(), y["world_T_object"][part].values(), strict=True)
        )
        and abs(x["expected_total_cost"] - y["expected_total_cost"]) <= 1e-5 * abs(y["expected_total_cost"])
        for x, y in zip(a["plans"], b["plans"], strict=True)
    )


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Medians over rounds of the per-process medians; the rest from the last round."""
    last = dict(rows[-1])
    last["p50_s_per_round"] = [round(row["p50_s"], 4) for row in rows]
    for key in ("p50_s", "cpu_p50_s", "score_p50_s", "score_us_per_candidate", "peak_rss_mb", "peak_rss_increase_mb"):
        last[key] = statistics.median(row[key] for row in rows)
    return last


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=5, help="timed plans per process, after a warm-up")
    parser.add_argument("--rounds", type=int, default=3, help="alternations of the trees")
    parser.add_argument("--baseline", default="main", help="git revision of the previous implementation")
    parser.add_argument("--orientations", type=int, nargs="+", default=[8, 32, 128, 512, 608])
    parser.add_argument("--robot-metres", type=float, nargs="+", default=[0.02, 0.01, 0.005, 0.0025])
    parser.add_argument("--threads", type=int, help="torch threads per process (default: torch's)")
    parser.add_argument("--measure", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure:
        job = json.loads(args.measure)
        bodies = enumerate(job["bodies"])
        warm = job["warm_up_each"]
        print(json.dumps([measure(body, job["runs"], warm or i == 0, job["threads"]) for i, body in bodies]))
        return

    new_defaults = current_defaults()
    here = Path(__file__)
    cases: dict[str, list[dict[str, Any]]] = {"baseline": [], "baseline_new_grid": [], "now": []}
    with baseline_tree(args.baseline) as (baseline, revision):
        for _ in range(args.rounds):
            job = {"runs": args.runs, "bodies": [DEFAULT, new_defaults], "warm_up_each": True, "threads": args.threads}
            old, old_new_grid = run_in(baseline, here, job)
            cases["baseline"].append(old)
            cases["baseline_new_grid"].append(old_new_grid)
            cases["now"].append(run_in(TREE, here, job | {"bodies": [DEFAULT]})[0])
    result: dict[str, Any] = {"benchmark": "plan_latency", "baseline": f"{args.baseline} ({revision})"}
    result["cases"] = {name: summary(rows) for name, rows in cases.items()}
    now, old, old_new_grid = (result["cases"][k] for k in ("now", "baseline", "baseline_new_grid"))
    result["speedup"] = {"vs_baseline": old["p50_s"] / now["p50_s"], "code_alone": old_new_grid["p50_s"] / now["p50_s"]}
    result["same_plans_as_baseline_on_the_same_request"] = same_plans(now, old_new_grid)
    region, grid = new_defaults["region"], new_defaults["robot_resolution"]
    curves = {
        "curve": ("orientations", args.orientations, [region | {"orientations": n} for n in args.orientations],
                  "region"),
        "robot_grid_curve": ("robot_metres", args.robot_metres, [grid | {"metres": m} for m in args.robot_metres],
                             "robot_resolution"),
    }  # fmt: skip
    for name, (key, values, settings, field) in curves.items():
        bodies = [new_defaults | {field: setting} for setting in settings]
        job = {"runs": max(1, args.runs // 2), "bodies": bodies, "warm_up_each": False, "threads": args.threads}
        result[name] = [
            {key: value} | {k: v for k, v in row.items() if k != "plans"}
            for value, row in zip(values, run_in(TREE, here, job), strict=True)
        ]
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
