"""The PR2 reach check: the closed form over sampled upper-arm roll angles beside the numeric IK it replaced
(pytorch-kinematics, 10 seeded starts x 20 fixed iterations, as the planner ran it), on the same poses, in the
same process. Prints one JSON document.

    .venv/bin/python benchmarks/pr2_reach.py [--poses 2000] [--repeats 5]

Two sets of poses, checked in the planner's batches of 64: random reachable tool poses (uniform in the joint
limits, each limited joint pinned at one of its limits with probability 0.2), for the share found; and the first
640 candidates of the default plan's ranking (min E[C]; most of them are out of the arm's reach), for the time
the planner spends.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import torch

from kinematics.numeric_ik import solve_numeric
from kinematics.pr2_ik import farthest_from_limits, solve_pr2
from kinematics.se3 import invert
from service.core.metrics import ranking
from service.core.planner import REACH_BATCH, search
from service.runtime.problems import build_problem, region
from service.wire import PlanRequest


def numeric(arm, base_T_tool: torch.Tensor) -> torch.Tensor:
    return solve_numeric(arm, base_T_tool, seed=0, max_iterations=20, early_stop=False).valid.any(-1)


def closed_form(arm, base_T_tool: torch.Tensor) -> torch.Tensor:
    return farthest_from_limits(arm, solve_pr2(arm, base_T_tool))[0]


def reachable_poses(arm, count: int) -> torch.Tensor:
    generator = torch.Generator().manual_seed(0)
    limits = arm.sampling_limits
    q = limits[:, 0] + torch.rand(count, 7, generator=generator, dtype=torch.float64) * (limits[:, 1] - limits[:, 0])
    pinned = (torch.rand(count, 7, generator=generator) < 0.2) & ~arm.continuous
    upper = torch.rand(count, 7, generator=generator) < 0.5
    return arm.forward(torch.where(pinned, torch.where(upper, limits[:, 1], limits[:, 0]), q))


def planner_poses(count: int):
    """Tool poses in `base_link` of the default plan's first `count` ranked candidates, within the arm's
    stretched length (the planner's distance filter, which both solvers share)."""
    request = PlanRequest(object="mug", goals=["shelf_right_upright"])
    problem = build_problem(request)
    scored = search(problem, region(request.region))
    R = len(scored.grasps.robot)
    order = ranking(scored.metrics, "expected")[:count]
    world_T_tool = scored.poses[order // R] @ scored.grasps.robot.object_T_grasp[order % R]
    arm = problem.robot.arm
    base_T_tool = invert(problem.robot.world_T_base) @ world_T_tool
    near = (base_T_tool[:, :3, 3] - arm.pan_position).norm(dim=-1) <= arm.reach
    return arm, base_T_tool[near], int(near.sum())


def timed(solver, arm, poses: torch.Tensor, repeats: int) -> dict:
    solver(arm, poses[:REACH_BATCH])  # warm-up
    per_run, found = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        found = torch.cat([solver(arm, batch) for batch in poses.split(REACH_BATCH)])
        per_run.append(time.perf_counter() - start)
    assert found is not None
    median = statistics.median(per_run)
    batches = -(-poses.shape[0] // REACH_BATCH)
    return {"found": float(found.float().mean()), "median_s": median, "ms_per_batch_of_64": 1000 * median / batches}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--poses", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    arm, planned, within = planner_poses(640)
    random_poses = reachable_poses(arm, args.poses)
    result: dict = {"benchmark": "pr2_reach", "threads": torch.get_num_threads(), "batch": REACH_BATCH}
    cases = (("random_reachable", random_poses, 1), ("default_plan_ranking", planned, args.repeats))
    for name, poses, repeats in cases:
        old, new = timed(numeric, arm, poses, repeats), timed(closed_form, arm, poses, repeats)
        result[name] = {
            "poses": poses.shape[0],
            "numeric_20x10": old,
            "closed_form": new,
            "speedup": old["median_s"] / new["median_s"],
        }
    result["default_plan_ranking"]["candidates_within_reach_of_640"] = within
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
