"""The bounded search (`service.core.bounds`): its least-cost bound is below the cost of every configuration that
reaches a target, a target it puts out of reach has no solution, its existence test agrees with the sums, a
pose's metrics are the same bits scored alone, and a bounded plan is the full search's plan: the same ranked
plans, scores, counts and reasons, with fewer poses scored."""

import dataclasses
from typing import Any

import numpy as np
import pytest
import torch

from kinematics import HumanArm
from kinematics.srs_bounds import least_cost_bounds, solvable
from service.core import bounds, planner
from service.core.costs import WeightedDistance
from service.core.metrics import candidate_metrics
from service.core.problem import IK_DTYPE, shoulder_T, solve_goals, sum_person
from service.runtime.problems import build_problem, region
from service.runtime.responses import plan_response
from service.wire import PlanRequest

COARSE: dict[str, Any] = {
    "human_resolution": {"metres": 0.04, "radians": 0.8},
    "robot_resolution": {"metres": 0.04, "radians": 0.8},
    "region": {"counts": [2, 2, 2], "orientations": 16},
}
REQUESTS: list[dict[str, Any]] = [
    {"object": "mug", "goals": ["shelf_right_upright"]},
    {"object": "mug", "goals": ["shelf_right_upright", "table_front_upright"], "metric": "average", "top_k": 8},
    {"object": "glass", "body_clearance": None, "top_k": 3},
    {"object": "plate", "goals": ["table_front_flat"], "person": {"side": "left"}, "top_k": 20},
    {"object": "pitcher", "goals": ["table_front_upright"], "rationality": 200.0, "swivel_samples": 5},
    # 8 cm from the PR2: the pool under the body checks walks past the poses the ranking had scored
    {"object": "mug", "goals": ["shelf_right_upright"], "body_clearance": 0.08},
    {
        "object": "mug",
        "goals": ["shelf_right_upright"],
        "cost": {  # a personalised model: the wrist does not rest straight, so its term is left out
            "type": "weighted_distance",
            "rest": [0.3, 0.2, 0.1, 1.0, 0.2, 0.1, 0.05],
            "weights": [2, 1, 1, 1, 0.5, 0.5, 0.1],
        },
    },
]


def scene(body):
    request = PlanRequest.model_validate(COARSE | body)
    problem = build_problem(request)
    grasps = planner.discretise_grasps(problem)
    return request, problem, grasps, region(request.region).poses(problem.person)


def bound_of(problem, poses, object_T_palm):
    cost = problem.cost
    arm = problem.person.arm
    least = least_cost_bounds(
        arm, shoulder_T(problem, poses), object_T_palm, (cost.rest, cost.weights, cost.scale), IK_DTYPE
    )
    return torch.from_numpy(least).view(poses.shape[0], object_T_palm.shape[0])


@pytest.mark.parametrize("straight_wrist", [True, False])
def test_the_bound_is_below_the_cost_of_any_configuration_reaching_the_target(straight_wrist):
    """Random configurations within the limits reach their own palm poses: each pose's bound is finite and at
    most that configuration's cost, for the default person and for random rests and weights."""
    arm = HumanArm()
    generator = torch.Generator().manual_seed(7)
    limits = arm.joint_limits
    q = limits[:, 0] + torch.rand(20_000, 7, generator=generator, dtype=torch.float64) * (limits[:, 1] - limits[:, 0])
    shoulder_T_palm = arm.forward(q)
    for trial in range(3):
        rest = limits[:, 0] + torch.rand(7, generator=generator, dtype=torch.float64) * (limits[:, 1] - limits[:, 0])
        if straight_wrist:
            rest[5:] = 0.0
        weights = 0.1 + 2 * torch.rand(7, generator=generator, dtype=torch.float64)
        cost = WeightedDistance(rest, weights)
        least = least_cost_bounds(arm, shoulder_T_palm, torch.eye(4, dtype=torch.float64)[None],
                                  (rest, weights, cost.scale), torch.float32)  # fmt: skip
        assert np.isfinite(least).all(), trial
        assert (least <= cost(q).numpy()).all(), trial
        assert (least > 0).mean() > 0.9, trial  # it bounds something


@pytest.mark.parametrize("body", REQUESTS)
def test_the_bound_is_below_the_least_cost_and_inf_only_without_solutions(body):
    _, problem, grasps, poses = scene(body)
    hand = sum_person(problem, poses, grasps.human.object_T_grasp)
    least = bound_of(problem, poses, grasps.human.object_T_grasp)
    solved = hand.count > 0
    assert 0 < int(solved.sum()) < solved.numel()
    assert bool((least[solved] <= hand.least[solved]).all())
    assert not bool((solved & torch.isinf(least)).any())
    assert float((least[solved] / hand.least[solved]).median()) > 0.3  # a bound with something to prune by


@pytest.mark.parametrize("body", REQUESTS[:3])
def test_existence_agrees_with_the_sums(body):
    _, problem, grasps, poses = scene(body)
    hand = sum_person(problem, poses, grasps.human.object_T_grasp)
    reached = torch.isfinite(bound_of(problem, poses, grasps.human.object_T_grasp)).flatten()
    targets = reached.nonzero().squeeze(-1).numpy()
    arm, samples = problem.person.arm, problem.swivel_samples
    has = solvable(arm, shoulder_T(problem, poses), grasps.human.object_T_grasp, samples, IK_DTYPE, targets)
    assert np.array_equal(has, (hand.count.flatten() > 0).numpy()[targets])
    assert has.any() and not has.all()


def test_a_poses_metrics_are_the_same_bits_scored_alone_or_with_others():
    _, problem, grasps, poses = scene(REQUESTS[0])
    goals = solve_goals(problem, grasps.human)
    hand = sum_person(problem, poses, grasps.human.object_T_grasp)
    whole = candidate_metrics(hand, grasps.free, goals.costs)
    rows = torch.tensor([5, 3, 77, 40])
    part = candidate_metrics(
        dataclasses.replace(hand, **{f: getattr(hand, f)[rows] for f in ("count", "Z", "E", "S", "least", "shift")}),
        grasps.free,
        goals.costs,
    )
    for field in dataclasses.fields(whole):
        assert torch.equal(
            getattr(part, field.name).nan_to_num(-1.0), getattr(whole, field.name)[rows].nan_to_num(-1.0)
        )


@pytest.mark.parametrize("body", [REQUESTS[0], REQUESTS[1], REQUESTS[6]])
def test_tightened_bounds_are_the_solved_least_costs_and_still_bound_every_pose(body):
    """`tighten` solves the targets of least bound below a value: their bounds become their least costs (less
    the margin), the others stay, and every pose's bound stays at most the least of its candidates' metric."""
    request, problem, grasps, poses = scene(body)
    scored = planner.bounded_search(problem, region(request.region), request.metric)
    full = planner.search(problem, region(request.region))
    state = scored.bounds
    before, solved_before, goal_costs = state.least.clone(), state.exact.clone(), scored.goals.costs
    rows = (~state.scored & torch.isfinite(state.pose)).nonzero().squeeze(-1)
    value = float(state.pose[rows].quantile(0.5))
    at_most = int((state.pose[rows] <= value).sum())
    bounds.tighten(problem, poses, grasps.human.object_T_grasp, goal_costs, value, state, rows)
    solved = state.exact
    assert (solved & ~solved_before).any() and not (solved & ~solved_before)[state.scored].any()  # rows' only
    assert torch.equal(state.least[solved], full.hand.least[solved] - bounds.EXACT_MARGIN)
    assert torch.equal(state.least[~solved], before[~solved])
    metric = getattr(full.metrics, request.metric).nan_to_num(torch.inf).amin(-1)
    assert bool((state.pose[rows] <= metric[rows]).all())
    assert int((state.pose[rows] <= value).sum()) < at_most // 4  # far fewer poses left to score


def ranked(selection, metric):
    return [
        (r.pose_index, r.robot_grasp_index, r.robot_q.tolist(), float(getattr(r.detail.metrics, metric).flatten()[0]))
        for r in selection.ranked
    ]


@pytest.mark.parametrize("body", REQUESTS)
def test_a_bounded_plan_is_the_full_searchs_plan(body):
    request, problem, _, _ = scene(body)
    hand_region = region(request.region)
    full = planner.search(problem, hand_region)
    want = planner.select(problem, full, request.metric, request.top_k)
    scored, got = planner.plan(problem, hand_region, request.metric, request.top_k)
    assert scored.bounds is not None
    assert int(scored.bounds.scored.sum()) < scored.poses.shape[0]  # poses were left unscored
    assert ranked(got, request.metric) == ranked(want, request.metric) and len(want.ranked) > 0
    assert (got.available, got.checked, got.reason) == (want.available, want.checked, want.reason)
    keep = {"timings_s"}
    assert plan_response(problem, scored, got).model_dump(exclude=keep) == plan_response(
        problem, full, want
    ).model_dump(exclude=keep)
    rows = scored.bounds.scored
    for field in dataclasses.fields(full.metrics):  # what was scored is the full search's, to the bit
        assert torch.equal(getattr(scored.metrics, field.name)[rows].nan_to_num(-1.0),
                           getattr(full.metrics, field.name)[rows].nan_to_num(-1.0))  # fmt: skip


@pytest.mark.parametrize(
    "body",
    [
        {"object": "mug", "metric": "feasibility"},
        {"object": "mug", "metric": "average_pooled", "goals": ["shelf_right_upright"]},
        {"object": "mug", "cost": {"type": "rula"}},
        {"object": "mug", "goals": ["shelf_right_upright"], "transfer_weight": 1.0},
    ],
)
def test_the_search_is_full_where_the_bound_does_not_apply(body):
    request, problem, _, _ = scene(body)
    assert not bounds.applies(problem, request.metric, problem.goals.shape[0] > 0)
    scored, _ = planner.plan(problem, region(request.region), request.metric, request.top_k)
    assert scored.bounds is None


def test_a_bounded_search_selects_by_its_own_metric_only():
    request, problem, _, _ = scene(REQUESTS[0])
    scored = planner.bounded_search(problem, region(request.region), "expected")
    with pytest.raises(ValueError, match="bounded for 'expected', not 'average'"):
        planner.select(problem, scored, "average", 5)


def test_the_existence_test_stops_once_cancelled():
    _, problem, grasps, poses = scene(REQUESTS[0])
    targets = torch.isfinite(bound_of(problem, poses, grasps.human.object_T_grasp)).flatten().nonzero()[:, 0].numpy()
    arm, samples, palms = problem.person.arm, problem.swivel_samples, grasps.human.object_T_grasp
    asked = []
    has = solvable(arm, shoulder_T(problem, poses), palms, samples, IK_DTYPE, targets, lambda: bool(asked.append(1)))
    assert has is not None and has.any()
    assert solvable(arm, shoulder_T(problem, poses), palms, samples, IK_DTYPE, targets, lambda: True) is None
    assert len(asked) >= 4  # asked before each part
