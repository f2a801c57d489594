"""What the body and arm collision checks cost in the default plan (mug, one goal), measured side by side with
the checks off (`body_clearance` null), alternately in the same process. Prints JSON.

    .venv/bin/python benchmarks/collision_cost.py [--runs 10]

- `plan`: the whole plan through the runtime (`run_plan`), checks on and off.
- `select`: the planner's selection alone (PR2 reach down the ranking, re-scoring, detail) on one scored search,
  checks on and off: the part the checks change, without the scoring's noise.
- `executor`: the robot side's check of the first plan's trajectory (`clients.executor.trajectory_clearance`).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import torch

from clients.executor import Motion, arm_model, prepare, trajectory_clearance
from clients.messages import JointState, JointTrajectory
from service.core.planner import search, select
from service.runtime.models import pr2_urdf
from service.runtime.planning import run_plan
from service.runtime.problems import build_problem, region
from service.wire import PlanRequest

REST = [-0.5, 0.3, -1.0, -1.2, 0.5, -0.8, 0.2]


def median(values: list[float]) -> float:
    return statistics.median(values)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=10)
    args = parser.parse_args()
    on = PlanRequest(object="mug", goals=["shelf_right_upright"])
    off = on.model_copy(update={"body_clearance": None})
    plans: dict[str, list[float]] = {"on": [], "off": []}
    selects: dict[str, list[float]] = {"on": [], "off": []}
    checked = {}
    problems = {"on": build_problem(on), "off": build_problem(off)}
    scored = search(problems["off"], region(on.region))
    for name, request in (("on", on), ("off", off)):  # warm-up
        run_plan(request)
        select(problems[name], scored, on.metric, on.top_k)
    for _ in range(args.runs):
        for name, request in (("off", off), ("on", on)):
            start = time.perf_counter()
            response = run_plan(request)
            plans[name].append(time.perf_counter() - start)
            checked[name] = response.checked_for_reach
            start = time.perf_counter()
            select(problems[name], scored, on.metric, on.top_k)
            selects[name].append(time.perf_counter() - start)
    arm = arm_model(pr2_urdf(on.robot))
    first = run_plan(on).plans[0]
    trajectory = prepare(arm, first, JointState(name=list(arm.joint_names), position=REST)).publications[0].message
    assert isinstance(trajectory, JointTrajectory)
    executor = []
    for _ in range(args.runs):
        start = time.perf_counter()
        closest = trajectory_clearance(arm, first, trajectory, Motion())
        executor.append(time.perf_counter() - start)
    assert closest is not None
    result = {
        "benchmark": "collision_cost",
        "threads": torch.get_num_threads(),
        "runs": args.runs,
        "plan": {
            "off_p50_s": median(plans["off"]),
            "on_p50_s": median(plans["on"]),
            "ratio": median(plans["on"]) / median(plans["off"]),
            "checked_for_reach": checked,
        },
        "select": {
            "off_p50_s": median(selects["off"]),
            "on_p50_s": median(selects["on"]),
            "added_p50_s": median([a - b for a, b in zip(selects["on"], selects["off"], strict=True)]),
        },
        "executor": {
            "check_p50_s": median(executor),
            "trajectory_s": trajectory.points[-1].time_from_start.to_seconds(),
            "step_s": Motion().clearance_step_s,
            "closest_m": closest.distance,
        },
    }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
