"""The planner end to end: determinism, the metrics' ordering on every object and goal, reachable plans whose
numbers can be recomputed from the detailed output, pluggable costs, and bad requests."""

import dataclasses
import math

import pytest
import torch

from kinematics.se3 import invert, pose_error
from service.core.costs import RulaScore
from service.core.errors import PlanningError
from service.runtime.catalog import builtin_names, builtin_object
from service.runtime.errors import RequestError
from service.runtime.planning import run_evaluate, run_plan
from service.runtime.poses import pose_to_matrix
from service.runtime.problems import build_problem, robot
from service.wire import EvaluateRequest, PlanRequest, RobotSpec

RESOLUTION = {
    "human_resolution": {"metres": 0.04, "radians": 0.8},
    "robot_resolution": {"metres": 0.04, "radians": 0.8},
}
SMALL = RESOLUTION | {"region": {"counts": [2, 2, 2], "orientations": 12}}


def small_request(**fields) -> PlanRequest:
    return PlanRequest.model_validate(SMALL | fields)


def without_timings(response) -> dict:
    return response.model_dump(exclude={"timings_s"})


def test_same_request_and_seed_give_the_same_ranked_answer():
    request = small_request(object="mug", goals=["shelf_right_upright"], top_k=3)
    first, second = run_plan(request), run_plan(request)
    assert len(first.plans) == 3 and without_timings(first) == without_timings(second)
    assert [p.rank for p in first.plans] == [1, 2, 3]
    totals = [p.scores.expected_cost for p in first.plans]
    assert totals == sorted(totals)


@pytest.mark.parametrize("name", ["glass", "mug", "pitcher", "plate"])
def test_expected_cost_plan_is_never_worse_than_the_baselines_plans_on_any_goal(name):
    assert name in builtin_names()
    for goal in [g.name for g in builtin_object(name).goals]:
        totals = {}
        for metric in ("expected", "average", "feasibility"):
            request = small_request(object=name, goals=[goal], metric=metric, top_k=1)
            response = run_plan(request)
            assert response.plans, f"{name}/{goal}/{metric}: {response.reason}"
            totals[metric] = response.plans[0].expected_total_cost
        assert totals["expected"] <= totals["average"] + 1e-9, (name, goal, totals)
        assert totals["expected"] <= totals["feasibility"] + 1e-9, (name, goal, totals)


def test_plans_are_reachable_by_the_pr2_and_within_its_limits():
    request = small_request(object="glass", goals=["table_front_upright"], top_k=3)
    response = run_plan(request)
    pr2 = robot(RobotSpec())
    for plan in response.plans:
        q = torch.tensor(plan.robot_q, dtype=torch.float64)
        assert pr2.arm.within_limits(q)
        base_T_tool = invert(pr2.world_T_base) @ pose_to_matrix(plan.world_T_tool)
        distance, angle = pose_error(pr2.arm.forward(q), base_T_tool)
        assert distance < 1e-4 and angle < 1e-3
        world_T_tool = pose_to_matrix(plan.world_T_object) @ pose_to_matrix(plan.object_T_tool)
        torch.testing.assert_close(world_T_tool, pose_to_matrix(plan.world_T_tool), atol=1e-6, rtol=0)


def test_evaluate_reproduces_the_plans_scores_and_its_output_recomputes_them():
    request = small_request(object="mug", goals=["rack_front_upside_down"], top_k=1)
    plan = run_plan(request).plans[0]
    evaluation = run_evaluate(
        EvaluateRequest.model_validate(
            RESOLUTION
            | {
                "object": "mug",
                "goals": ["rack_front_upside_down"],
                "world_T_object": plan.world_T_object.model_dump(),
                "object_T_tool": plan.object_T_tool.model_dump(),
            }
        )
    )
    assert evaluation.plan is not None and evaluation.plan.robot_q is not None
    for field in ("feasibility", "average_cost", "expected_cost"):
        assert getattr(evaluation.plan.scores, field) == pytest.approx(getattr(plan.scores, field), rel=1e-5)
    # Recompute equation 4 from the listed configurations alone.
    hand = evaluation.handover_configurations
    assert sum(c.probability for c in hand) == pytest.approx(1.0)
    expected_hand = sum(c.probability * c.cost for c in hand)
    grasp_probability: dict[int, float] = {}
    for c in hand:
        grasp_probability[c.grasp_index] = grasp_probability.get(c.grasp_index, 0.0) + c.probability
    expected_goal = 0.0
    for k, p_g in grasp_probability.items():
        at_goal = [c for c in evaluation.goal_configurations if c.grasp_index == k]
        goal_cost = sum(c.probability * c.cost for c in at_goal) if at_goal else evaluation.regrasp_penalty
        expected_goal += p_g * goal_cost
    assert expected_hand + expected_goal == pytest.approx(plan.expected_total_cost, rel=1e-5)
    assert plan.expected_total_cost == pytest.approx(plan.scores.expected_cost, rel=1e-9)
    # The most probable configuration is the argmax of P(q); the riskiest the argmax of P(q) (T(q) - T_min), T the
    # handover cost plus the grasp's expected goal cost, recomputed from the listed configurations.
    assert plan.most_probable.probability == pytest.approx(max(c.probability for c in hand), rel=1e-6)
    goal_cost = {g.grasp_index: g.expected_goal_cost for g in evaluation.plan.grasp_distribution}
    total = [c.cost + goal_cost[c.grasp_index] for c in hand]
    excess = [c.probability * (t - min(total)) for c, t in zip(hand, total, strict=True)]
    risky = plan.riskiest
    assert risky.probability * (risky.cost + goal_cost[risky.grasp_index] - min(total)) == pytest.approx(max(excess))
    assert max(excess) > 0 and plan.riskiest.q != plan.most_probable.q
    histogram = plan.histogram
    assert sum(histogram.counts) == len(hand) == histogram.great + histogram.ok + histogram.bad


def test_grasp_distribution_sums_to_one_and_reports_goal_costs():
    plan = run_plan(small_request(object="mug", goals=["shelf_right_upright"], top_k=1)).plans[0]
    choices = plan.grasp_distribution
    assert sum(c.probability for c in choices) == pytest.approx(1.0)
    assert [c.probability for c in choices] == sorted((c.probability for c in choices), reverse=True)
    for choice in choices:
        assert choice.expected_goal_cost is not None
        assert choice.regrasp == (choice.goal_configurations == 0)


def test_without_a_goal_the_goal_cost_is_zero():
    plan = run_plan(small_request(object="glass", top_k=1)).plans[0]
    assert plan.expected_goal_cost == 0.0 and plan.grasp_distribution[0].expected_goal_cost is None


def test_a_set_of_goals_pools_each_grasps_goal_configurations():
    goals = ["shelf_right_upright", {"position": {"x": 0.35, "y": -0.3, "z": 1.0}}]
    plan = run_plan(small_request(object="glass", goals=goals, top_k=1)).plans[0]
    evaluation = run_evaluate(
        EvaluateRequest.model_validate(
            RESOLUTION
            | {
                "object": "glass",
                "goals": goals,
                "world_T_object": plan.world_T_object.model_dump(),
                "object_T_tool": plan.object_T_tool.model_dump(),
            }
        )
    )
    at_goals = evaluation.goal_configurations
    assert at_goals and {c.goal_index for c in at_goals} <= {0, 1}
    for k in {c.grasp_index for c in at_goals}:
        # P(q | g) is normalised over the grasp's configurations at all goals together.
        assert sum(c.probability for c in at_goals if c.grasp_index == k) == pytest.approx(1.0)


def test_a_user_cost_function_is_used_unchanged():
    response = run_plan(small_request(object="glass", goals=["table_front_upright"], cost={"type": "rula"}, top_k=1))
    plan = response.plans[0]
    q = torch.tensor(plan.most_probable.q, dtype=torch.float32)
    assert plan.most_probable.cost == pytest.approx(float(RulaScore()(q)))
    assert 3 <= plan.most_probable.cost <= 12 and float(plan.most_probable.cost).is_integer()


def test_a_robot_grasp_that_blocks_every_human_grasp_gives_an_empty_result_with_the_reason():
    spec = builtin_object("glass").model_dump(mode="json")
    spec["name"] = "greedy_glass"
    # Every human grasp needs the glass's side or rim; the largest clearance makes every robot grasp block them all.
    response = run_plan(small_request(object=spec, clearance=0.5))
    assert response.plans == [] and response.available_candidates == 0
    assert "no candidate leaves the person a configuration" in response.reason


def test_bad_requests_are_refused_with_a_reason():
    with pytest.raises(RequestError, match="known goals") as error:
        run_plan(small_request(object="mug", goals=["moon"]))
    assert error.value.location == ("goals", 0)
    with pytest.raises(RequestError, match="built-in objects"):
        run_plan(small_request(object="teapot"))
    far_goal = {"position": {"x": 3.0, "y": 0.0, "z": 1.0}}
    with pytest.raises(PlanningError, match="out of the person's reach"):
        run_plan(small_request(object="mug", goals=[far_goal]))
    with pytest.raises(ValueError, match="rationality"):
        small_request(object="mug", rationality=-1.0)
    with pytest.raises(PlanningError, match="rationality"):
        dataclasses.replace(build_problem(PlanRequest(object="mug")), rationality=-math.inf)
