"""Brute force on small problems: no candidate that the PR2 reaches beats the planner's best under any metric.

Reachability is re-derived independently for every candidate (numeric IK from many seeded starts, beside the
closed form the planner uses), the metrics are the search's (checked against the paper's sums in test_metrics).
"""

import math

import pytest

from kinematics.se3 import invert
from service.core.metrics import METRICS
from service.core.planner import reach, search, select
from service.runtime.problems import build_problem, region
from service.wire import PlanRequest

SMALL = {
    "human_resolution": {"metres": 0.05, "radians": 0.8},
    "robot_resolution": {"metres": 0.05, "radians": math.pi / 2},
    "region": {"counts": [1, 1, 1], "orientations": 8},
    "body_clearance": None,  # the unmasked ranking (tests/core/test_collision.py checks the masked one)
}


@pytest.mark.parametrize(("name", "goal"), [("mug", "shelf_right_upright"), ("glass", "table_front_upright")])
def test_no_reachable_candidate_beats_the_returned_best_under_any_metric(name, goal):
    request = PlanRequest.model_validate(SMALL | {"object": name, "goals": [goal]})
    problem = build_problem(request)
    scored = search(problem, region(request.region))
    R = len(scored.grasps.robot)
    world_T_tool = (scored.poses[:, None] @ scored.grasps.robot.object_T_grasp[None]).reshape(-1, 4, 4)
    arm = problem.robot.arm
    numeric = arm.inverse(invert(problem.robot.world_T_base) @ world_T_tool, seed=0, retries=24, early_stop=False)
    closed, _, _ = reach(problem, world_T_tool)
    reachable = numeric.valid.any(-1) | closed
    assert reachable.any()
    for metric in METRICS:
        best = select(problem, scored, metric, top_k=1).ranked[0]
        score = getattr(scored.metrics, metric).flatten()
        value = score[best.pose_index * R + best.robot_grasp_index]
        others = score[reachable & scored.metrics.available.flatten()]
        if metric == "feasibility":
            assert value >= others.max(), metric
        else:
            assert value <= others.min() + 1e-12, metric
