"""How much of the default plan's human IK a lower bound computed before the joint values could skip. Prints JSON.

    .venv/bin/python benchmarks/pose_bounds.py [--metrics expected average]

The cheapest bound of a (handover pose, human grasp): the elbow's flexion is fixed by the shoulder-wrist distance,
so C(q) >= scale sqrt(w_elbow) |elbow - rest_elbow| for every configuration (the weighted distance); a candidate's
cost is at least the least, over the grasps it leaves free that have a feasible swivel arc (the kernel's arc
search, before the joint values), of the bound plus the grasp's goal term. A pose must be solved in full only where
some candidate's bound is at most the top_k-th plan's score. The script reports, per cost metric, the poses and
the share of the targets with a feasible arc (the joint values' work) that remain, beside the same count with each
grasp's exact least cost (the best any bound could do).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math

import torch

from kinematics.se3 import invert
from service.core.costs import WeightedDistance
from service.core.masking import cost_bounds
from service.core.planner import search, select
from service.runtime.problems import build_problem, region
from service.wire import PlanRequest


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--metrics", nargs="+", default=["expected", "average"], choices=["expected", "average"])
    args = parser.parse_args()
    request = PlanRequest(object="mug", goals=["shelf_right_upright"])
    problem = build_problem(request)
    assert isinstance(problem.cost, WeightedDistance)
    scored = search(problem, region(request.region))
    assert scored.goals is not None
    arm = problem.person.arm
    shoulder_T_hand = (
        (invert(problem.person.world_T_shoulder) @ scored.poses)[:, None]
        @ scored.grasps.human.object_T_grasp[None]
        @ invert(arm.hand_T_palm.to(torch.float64))
    )
    distance_sq = shoulder_T_hand[..., :3, 3].square().sum(-1)  # [P, K]
    upper, fore = arm.geometry.upper, arm.geometry.fore
    low, high = arm.geometry.limits[3].tolist()
    elbow = torch.acos(((distance_sq - upper**2 - fore**2) / (2 * upper * fore)).clamp(-1, 1)).clamp(low, high)
    cost = problem.cost
    elbow_bound = cost.scale * math.sqrt(float(cost.weights[3])) * (elbow - float(cost.rest[3])).abs()
    feasible = scored.hand.count > 0  # targets with a feasible swivel arc
    assert bool((elbow_bound[feasible] <= scored.hand.least[feasible] + 1e-9).all()), "the bound is not a bound"
    result: dict[str, object] = {
        "request": request.model_dump(include={"object", "goals"}),
        "handover_poses": scored.poses.shape[0],
        "human_grasps": len(scored.grasps.human),
        "targets": int(feasible.numel()),
        "targets_with_a_feasible_arc": int(feasible.sum()),
    }
    metrics: dict[str, object] = {}
    for metric in args.metrics:
        selection = select(problem, scored, metric, request.top_k)
        kth = float(getattr(selection.ranked[-1].detail.metrics, metric).flatten()[0])
        rows = {}
        for name, least in (("elbow_bound", elbow_bound), ("exact_least", scored.hand.least)):
            # The planner's own bound on a candidate's cost from its grasps' least costs, with the bound for them.
            hand = dataclasses.replace(scored.hand, least=torch.where(feasible, least, torch.inf))
            below = math.nextafter(kth, math.inf)  # at most the top_k-th score
            candidates, _ = cost_bounds(hand, scored.grasps.free, scored.goals.costs, metric, below)
            kept = torch.zeros(scored.poses.shape[0], dtype=torch.bool)
            kept[candidates // len(scored.grasps.robot)] = True
            rows[name] = {
                "poses_kept": int(kept.sum()),
                "feasible_targets_kept": int(feasible[kept].sum()),
                "share_of_joint_value_work": float(feasible[kept].sum() / feasible.sum()),
            }
        metrics[metric] = {"top_k_th_score": kth, **rows}
    print(json.dumps(result | {"metrics": metrics}, indent=2))


if __name__ == "__main__":
    main()
