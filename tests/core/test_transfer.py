"""The transfer cost of the motion to the goal against brute-force path integrals and sums, and the regrasp
costed as the best grasp at the goal plus the penalty."""

from __future__ import annotations

import math

import pytest
import torch

from service.core.costs import WeightedDistance
from service.core.metrics import DTYPE, GoalCosts
from service.core.planner import discretise_grasps, score_candidates
from service.core.problem import solve_goals, solve_person
from service.core.regrasp import regrasp_at_best
from service.core.transfer import goal_distribution, transfer_costs
from service.runtime.problems import build_problem, region
from service.wire import PlanRequest

STEPS = 4000


def brute_path_cost(cost: WeightedDistance, h: torch.Tensor, g: torch.Tensor) -> float:
    """The midpoint rule of integral_0^1 C(h + t (g - h)) |g - h|_W dt, STEPS steps (float64)."""
    t = (torch.arange(STEPS, dtype=DTYPE) + 0.5) / STEPS
    path = h + t[:, None] * (g - h)
    length = math.sqrt(float(((g - h).square() * cost.weights).sum()))
    return float(cost(path).mean()) * length


def test_the_closed_form_path_cost_is_the_path_integral():
    generator = torch.Generator().manual_seed(0)
    cost = WeightedDistance(
        torch.rand(7, generator=generator, dtype=DTYPE), 0.2 + torch.rand(7, generator=generator, dtype=DTYPE)
    )
    handover = torch.rand(2, 3, 7, generator=generator, dtype=DTYPE) * 2 - 1  # [K, N, 7]
    goal = torch.rand(2, 4, 7, generator=generator, dtype=DTYPE) * 2 - 1  # [K, M, 7]
    goal[0, 0] = handover[0, 0]  # no motion
    goal[1, 1] = cost.rest + 2 * (cost.rest - handover[1, 2])  # a path through the rest configuration
    got = transfer_costs(cost, handover, goal)
    expected = torch.tensor(
        [[[brute_path_cost(cost, handover[k, n], goal[k, m]) for m in range(4)] for n in range(3)] for k in range(2)],
        dtype=DTYPE,
    )
    torch.testing.assert_close(got, expected, rtol=1e-6, atol=1e-9)
    assert float(got[0, 0, 0]) == 0.0


@pytest.fixture(scope="module")
def small():
    request = PlanRequest.model_validate(
        {
            "object": "mug",
            "goals": ["shelf_right_upright"],
            "human_resolution": {"metres": 0.05, "radians": 1.2},
            "robot_resolution": {"metres": 0.05, "radians": 1.2},
            "swivel_samples": 2,
            "region": {"counts": [1, 1, 1], "orientations": 2},
            "rationality": 2.0,
        }
    )
    return request


def test_the_expected_cost_adds_the_weighted_brute_force_expected_transfer(small):
    """E[C] with the transfer cost minus E[C] without it is, for each candidate, `sum_h P(h) x` (weight x
    `sum_g P(g | k(h)) d(h, g)`, d by the midpoint rule, where the grasp k(h) reaches the goal; the best grasp's
    expected goal cost, added to the penalty, where it does not)."""
    weight = 0.7
    base = build_problem(small)
    problem = build_problem(small.model_copy(update={"transfer_weight": weight}))
    grasps = discretise_grasps(problem)
    poses = region(small.region).poses(problem.person)
    goals = solve_goals(problem, grasps.human)
    assert goals is not None
    reaches = goals.costs.count > 0
    assert bool(reaches.any()) and not bool(reaches.all())
    best = float(goals.costs.expected[reaches].min())
    with_transfer, _ = score_candidates(problem, grasps, poses, goals)
    without, _ = score_candidates(base, grasps, poses, solve_goals(base, grasps.human))
    goal_q, goal_p = goal_distribution(goals, problem.rationality)
    hand = solve_person(problem, poses, grasps.human.object_T_grasp)
    cost = problem.cost
    assert isinstance(cost, WeightedDistance)
    checked = 0
    for p in range(poses.shape[0]):
        for r in range(len(grasps.robot)):
            if not bool(with_transfer.available[p, r]):
                continue
            valid = hand.valid[p] & grasps.free[:, r, None]
            k, n = valid.nonzero(as_tuple=True)
            c = hand.cost[p][k, n].to(DTYPE)
            probability = torch.exp(-problem.rationality * (c - c.min()))
            probability = probability / probability.sum()
            total = 0.0
            for i in range(k.shape[0]):
                grasp, h = int(k[i]), hand.q[p, k[i], n[i]].to(DTYPE)
                if not bool(reaches[grasp]):
                    total += float(probability[i]) * best
                    continue
                reached = goal_p[grasp] > 0
                distances = [brute_path_cost(cost, h, g) for g in goal_q[grasp][reached].to(DTYPE)]
                transfer = float((goal_p[grasp][reached] * torch.tensor(distances, dtype=DTYPE)).sum())
                total += float(probability[i]) * weight * transfer
            difference = float(with_transfer.expected[p, r] - without.expected[p, r])
            assert difference == pytest.approx(total, rel=1e-5)
            checked += 1
            if checked == 3:
                return
    assert checked > 0


def test_a_regrasp_costs_the_best_grasp_at_the_goal_plus_the_penalty():
    costs = GoalCosts(
        count=torch.tensor([3.0, 0.0, 5.0], dtype=DTYPE),
        expected=torch.tensor([4.0, 20.0, 2.5], dtype=DTYPE),
        average=torch.tensor([5.0, 20.0, 3.0], dtype=DTYPE),
    )
    got = regrasp_at_best(costs, 10.0)
    torch.testing.assert_close(got.expected, torch.tensor([4.0, 12.5, 2.5], dtype=DTYPE))
    torch.testing.assert_close(got.average, torch.tensor([5.0, 13.0, 3.0], dtype=DTYPE))
    torch.testing.assert_close(got.count, costs.count)
