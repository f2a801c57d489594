"""Deadlines in every phase: a request whose budget runs out stops between chunks of goal IK, scoring, the PR2's
reach, the bounded search's tightening of its bounds and count of available candidates, or the plans' detail,
within about a second of its deadline (one chunk of work; measured ~0.1-0.3 s)."""

import time

import pytest
import torch

from service.core import bounds, planner
from service.core.errors import PlanningTimeoutError
from service.runtime.planning import run_evaluate, run_plan
from service.runtime.problems import build_problem, region
from service.wire import EvaluateRequest, PlanRequest

OVERSHOOT_S = 1.0
POSE = {
    "position": {"x": 0.4025, "y": -0.42, "z": 1.085},
    "orientation": {"x": 0.0805, "y": 0.201, "z": -0.1346, "w": 0.967},
}
TOOL = {"position": {"x": 0.063, "y": 0.0, "z": 0.065}, "orientation": {"x": -0.1494, "y": 0.9888, "z": 0.0, "w": 0.0}}
GOALS = ["shelf_right_upright", "table_front_upright", "rack_front_upside_down"] * 400  # 1,200 goals, ~1-3 s of IK


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def overshoot(job, budget_s: float, stage: str) -> float:
    """Seconds past its deadline that `job(deadline)` raised PlanningTimeoutError naming `stage`."""
    start = time.perf_counter()
    deadline = start + budget_s
    with pytest.raises(PlanningTimeoutError, match=stage):
        job(deadline)
    return time.perf_counter() - deadline


def test_goal_ik_stops_between_chunks():
    request = PlanRequest(object="mug", goals=GOALS)
    assert overshoot(lambda deadline: run_plan(request, deadline), 0.2, "solving the goals' IK") < OVERSHOOT_S


def test_an_evaluation_stops_in_its_goal_ik():
    request = EvaluateRequest(object="mug", goals=GOALS, world_T_object=POSE, object_T_tool=TOOL)
    late = overshoot(lambda deadline: run_evaluate(request, deadline=deadline), 0.2, "solving the goals' IK")
    assert late < OVERSHOOT_S


def test_scoring_stops_between_chunks():
    # ~5.5 s of scoring on one thread (2026-12-20; 64 swivel samples on the default grid took 0.41 s, which a faster
    # machine finished within the 0.3 s budget): 699 M solutions in some 1,300 chunks of a few milliseconds. By
    # feasibility, which scores every pose (the cost metrics' bounded search scores a few, `test_bounds.py`).
    request = PlanRequest(
        object="mug", swivel_samples=256, region={"counts": [4, 4, 4], "orientations": 64}, metric="feasibility"
    )
    assert overshoot(lambda deadline: run_plan(request, deadline), 0.3, "scoring candidates") < OVERSHOOT_S


def test_the_bounded_searchs_count_of_available_candidates_stops_between_parts():
    # ~3 s of existence tests on one thread (2026-12-20): the poses the bounded search left unscored, 5,800 of them.
    request = PlanRequest(object="mug", swivel_samples=256, region={"counts": [4, 4, 4], "orientations": 128})
    problem = build_problem(request)
    scored = planner.bounded_search(problem, region(request.region), "expected")
    assert scored.bounds is not None
    grasps, pose_bounds = scored.grasps, scored.bounds

    def count(deadline):
        return bounds.available(problem, scored.poses, grasps.human.object_T_grasp, grasps.free, pose_bounds, deadline)

    assert overshoot(count, 0.2, "counting the available candidates") < OVERSHOOT_S


def test_the_bounded_searchs_tightening_stops_between_parts():
    # Every target within reach of the unscored poses solved (~860,000, some 10 s on one thread, 2026-12-20).
    request = PlanRequest(object="mug", swivel_samples=256, region={"counts": [4, 4, 4], "orientations": 128})
    problem = build_problem(request)
    scored = planner.bounded_search(problem, region(request.region), "expected")
    assert scored.bounds is not None and scored.goals is None
    state = scored.bounds
    rows = (~state.scored & torch.isfinite(state.pose)).nonzero().squeeze(-1)
    value = float(state.pose[rows].max())

    def tighten(deadline):
        bounds.tighten(problem, scored.poses, scored.grasps.human.object_T_grasp, None, value, state, rows, deadline)

    assert overshoot(tighten, 0.2, "bounding the handover poses") < OVERSHOOT_S


def test_the_reach_stops_between_batches():
    # The PR2 across at 1.4 m reaches few candidates: ~24,000 checked in ~370 batches of 64 (0.3-0.5 s) for 100 plans.
    request = PlanRequest.model_validate(
        {"object": "mug", "top_k": 100, "human_resolution": {"metres": 0.05, "radians": 1.0}, "robot": {"x": 1.4}}
    )
    problem = build_problem(request)
    scored = planner.search(problem, region(request.region))
    late = overshoot(lambda d: planner.select(problem, scored, "expected", 100, d), 0.1, "checking the PR2's reach")
    assert late < OVERSHOOT_S


def test_the_details_stop_between_plans(monkeypatch):
    # Without the body checks, whose re-scoring of reached candidates would take the budget before the details.
    region_ = {"counts": [2, 2, 2], "orientations": 8}
    request = PlanRequest.model_validate({"object": "mug", "region": region_, "body_clearance": None})
    problem = build_problem(request)
    scored = planner.search(problem, region(request.region))

    def reaches_all(problem, world_T_tool):  # the reach made instant: the budget runs out in the details
        n = world_T_tool.shape[0]
        return torch.ones(n, dtype=torch.bool), torch.zeros(n, 7), torch.zeros(n, dtype=torch.bool)

    # The 100 plans' details take ~0.18 s on one thread (2026-12-20; the plans at one pose share its IK), what
    # comes before them ~5 ms.
    monkeypatch.setattr(planner, "reach", reaches_all)
    late = overshoot(lambda d: planner.select(problem, scored, "expected", 100, d), 0.03, "describing the plans")
    assert late < OVERSHOOT_S
