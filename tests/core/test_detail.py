"""The riskiest configuration: the largest contribution to the expected excess cost, not the most probable one;
and a plan's detail under the body checks."""

import math

import torch

from service.core import detail as detail_module
from service.core import planner
from service.core.collision import person_clear
from service.core.detail import describe, riskiest
from service.core.problem import solve_person
from service.runtime.problems import build_problem, region
from service.wire import PlanRequest


def boltzmann(costs: list[float], lam: float) -> torch.Tensor:
    weights = torch.tensor([math.exp(-lam * c) for c in costs], dtype=torch.float64)
    return weights / weights.sum()


def test_riskiest_is_a_likely_costly_choice_not_the_most_probable_one():
    # A great configuration, a tempting OK one and a bad one (the paper's "problematic" middle column).
    costs = [1.0, 1.1, 2.0]
    probability = boltzmann(costs, 10.0)
    total = torch.tensor(costs, dtype=torch.float64)
    assert int(probability.argmax()) == 0 and int((probability * total).argmax()) == 0  # the old reading
    excess = [p * (c - min(costs)) for p, c in zip(probability.tolist(), costs, strict=True)]
    assert riskiest(probability, total) == max(range(3), key=excess.__getitem__) == 1


def test_a_bad_choice_is_riskiest_only_when_it_is_likely_enough():
    costs = [1.0, 1.1, 2.0]
    assert riskiest(boltzmann(costs, 10.0), torch.tensor(costs)) == 1
    assert riskiest(boltzmann(costs, 1.0), torch.tensor(costs)) == 2  # a less rational person may well take it


def test_with_goals_the_total_cost_decides():
    # Configuration 0 is the cheapest at the handover but its grasp is costly at the goal.
    handover = [1.0, 1.1, 1.3]
    probability = boltzmann(handover, 10.0)
    total = torch.tensor(handover) + torch.tensor([2.0, 0.0, 0.0])
    assert riskiest(probability, total) == 0


def test_a_single_configuration_is_its_own_riskiest():
    assert riskiest(torch.tensor([1.0]), torch.tensor([0.7])) == 0


def test_the_plans_detail_under_the_body_checks_is_that_of_describing_them_afresh(monkeypatch):
    """`select` hands each plan's detail the person's configurations the search found clear of the PR2 (the
    detail checks none again) and the person's IK at its pose (solved once for the plans at one pose); the detail
    is the same as `describe` solving and checking them itself."""
    request = PlanRequest.model_validate(
        {
            "object": "mug",
            "goals": ["shelf_right_upright"],
            "top_k": 3,
            "region": {"counts": [2, 2, 2], "orientations": 8},
        }
    )
    problem = build_problem(request)
    assert problem.body_clearance is not None
    checks, solves = [], []
    monkeypatch.setattr(detail_module, "person_clear", lambda *args: checks.append(args) or person_clear(*args))
    monkeypatch.setattr(planner, "solve_person", lambda *args: solves.append(args) or solve_person(*args))
    scored, selection = planner.plan(problem, region(request.region), request.metric, request.top_k)
    assert len(selection.ranked) == 3 and not checks
    assert len(solves) == len({plan.pose_index for plan in selection.ranked}) < 3  # two plans share a pose
    grasps = scored.grasps
    for plan in selection.ranked:
        tool = grasps.robot.object_T_grasp[plan.robot_grasp_index]
        free = grasps.free[:, plan.robot_grasp_index]
        afresh = describe(problem, grasps.human, scored.goals, scored.poses[plan.pose_index], tool, free, plan.robot_q)
        for name in ("grasp_index", "q", "cost", "probability"):
            assert torch.equal(getattr(plan.detail.handover, name), getattr(afresh.handover, name)), name
        for name in ("expected", "average", "feasibility", "available"):
            assert torch.equal(getattr(plan.detail.metrics, name), getattr(afresh.metrics, name)), name
        assert plan.detail.closest == afresh.closest
    assert len(checks) == 3


def test_keeping_only_the_best_found_so_far_changes_no_plan(monkeypatch):
    """`_Found.prune` drops the re-scored candidates that can no longer rank among the best (their clear
    configurations would pile up): the plans are those of keeping every one, ties in the same order."""
    request = PlanRequest.model_validate(
        {"object": "mug", "metric": "average", "top_k": 4, "region": {"counts": [2, 2, 2], "orientations": 8}}
    )
    problem = build_problem(request)
    scored = planner.search(problem, region(request.region))
    pruned = planner.select(problem, scored, request.metric, request.top_k)
    sizes = []
    monkeypatch.setattr(planner._Found, "prune", lambda self, top_k: sizes.append(self.count))
    kept = planner.select(problem, scored, request.metric, request.top_k)
    assert max(sizes) > request.top_k  # more were re-scored than kept
    assert [(p.pose_index, p.robot_grasp_index) for p in pruned.ranked] == [
        (p.pose_index, p.robot_grasp_index) for p in kept.ranked
    ]
    for a, b in zip(pruned.ranked, kept.ranked, strict=True):
        assert torch.equal(a.robot_q, b.robot_q) and torch.equal(a.detail.metrics.average, b.detail.metrics.average)
