"""The cost of the motion from the handover to the goal (optional; off unless a problem's `transfer_weight` > 0),
and the regrasp at the goal costed as a real action.

The motion from a handover configuration h to a goal configuration g is the straight joint-space path
q(t) = h + t (g - h), at unit speed in the metric of the cost weights W; its cost is the ergonomic cost integrated
along it, `d(h, g) = integral_0^1 C(q(t)) |g - h|_W dt` (cost units x weighted radians: the posture's cost times
the distance moved through it), in closed form for the weighted distance C (the integral of the square root of a
quadratic in t). Under the choice model the handover and goal configurations are independent given the grasp k,
so the expected transfer of a grasp at a handover pose p is
`T[p, k] = sum_h P(h | p, k) sum_g P(g | k) d(h, g)`, and eq. 4 becomes
`E[C] = sum_q P(q) (C(q) + E_goal[k(q)] + transfer_weight T[p, k(q)])`: the term joins the goal stage
(`expected_goal`). Batched over handover configurations x goal configurations, in chunks of poses.

With the transfer cost on, a grasp with no configuration at any goal costs a regrasp as a real action
(`service.core.regrasp`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch

from service.core.costs import WeightedDistance
from service.core.errors import PlanningError
from service.core.metrics import DTYPE, CandidateMetrics, GraspStats, finite_shift

if TYPE_CHECKING:
    from service.core.problem import GoalSolutions, Problem, Solutions

PAIRS_PER_CHUNK = 2**21  # (handover configuration, goal configuration) pairs per batch: ~100 MB of float64


def weighted_distance(problem: Problem) -> WeightedDistance:
    if not isinstance(problem.cost, WeightedDistance):
        raise PlanningError("transfer cost: needs the weighted-distance cost (its path integral has a closed form)")
    return problem.cost


def _antiderivative(u: torch.Tensor, k: torch.Tensor) -> torch.Tensor:
    """F(u) with F' = sqrt(u^2 + k), k >= 0: (u sqrt(u^2 + k) + k asinh(u / sqrt k)) / 2 (u |u| / 2 at k = 0)."""
    root_k = k.sqrt().clamp_min(1e-150)
    return 0.5 * (u * (u.square() + k).sqrt() + k * torch.asinh(u / root_k))


def path_cost(a: torch.Tensor, b: torch.Tensor, c: torch.Tensor, scale: float) -> torch.Tensor:
    """`integral_0^1 s sqrt(a t^2 + 2 b t + c) sqrt(a) dt` for the path's quadratic forms a = |g - h|_W^2,
    b = (h - q*)' W (g - h), c = |h - q*|_W^2 (any shape)."""
    moving = a > 1e-12
    safe_a = torch.where(moving, a, 1.0)
    k = (c / safe_a - (b / safe_a).square()).clamp_min(0.0)  # >= 0 by Cauchy-Schwarz, up to rounding
    u0 = b / safe_a
    exact = safe_a * (_antiderivative(u0 + 1.0, k) - _antiderivative(u0, k))
    midpoint = a.clamp_min(0).sqrt() * (c + b + a / 4).clamp_min(0).sqrt()  # a tiny motion: the midpoint's cost
    return scale * torch.where(moving, exact, midpoint)


def transfer_costs(cost: WeightedDistance, handover: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
    """d(h, g) [..., K, N, M] of handover configurations [..., K, N, 7] with each goal configuration [K, M, 7] of
    the same grasp."""
    w, rest = cost.weights.to(DTYPE), cost.rest.to(DTYPE)
    h, g = handover.to(DTYPE), goal.to(DTYPE)
    r = h - rest
    hW, rW = h * w, r * w
    cross_h = torch.einsum("...knd,kmd->...knm", hW, g)  # h' W g
    cross_r = torch.einsum("...knd,kmd->...knm", rW, g)  # r' W g
    a = (hW * h).sum(-1)[..., None] + (g * w * g).sum(-1)[:, None, :] - 2 * cross_h
    b = cross_r - (rW * h).sum(-1)[..., None]
    c = (rW * r).sum(-1)[..., None]
    return path_cost(a.clamp_min(0.0), b, c.expand_as(a), cost.scale)


def goal_distribution(goals: GoalSolutions, rationality: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Each grasp's goal configurations pooled over the goals, q [K, G N, 7], and P(q | k) [K, G N] (0 where
    invalid), as `service.core.metrics.goal_costs` weighs them."""
    K = goals.solutions.q.shape[0]
    q = goals.solutions.q.reshape(K, -1, 7)
    valid = goals.solutions.valid.reshape(K, -1)
    cost = goals.solutions.cost.reshape(K, -1).to(DTYPE)
    shift = finite_shift(torch.where(valid, cost, torch.inf).amin(-1))
    weight = torch.where(valid, torch.exp(-rationality * (cost - shift[:, None])), 0.0)
    return q, weight / weight.sum(-1, keepdim=True).clamp_min(torch.finfo(DTYPE).tiny)


def handover_transfer(
    problem: Problem, solutions: Solutions, goals: GoalSolutions, shift: torch.Tensor
) -> torch.Tensor:
    """`sum_h exp(-lam (C(h) - shift_p)) sum_g P(g | k) d(h, g)` [P, K] of handover solutions [P, K, N] (the
    weights of `service.core.metrics.reduce_solutions`, so that this over Z is T[p, k])."""
    cost = weighted_distance(problem)
    goal_q, goal_p = goal_distribution(goals, problem.rationality)
    P, K, N = solutions.valid.shape
    step = max(1, PAIRS_PER_CHUNK // max(K * N * goal_q.shape[1], 1))
    sums = torch.zeros(P, K, dtype=DTYPE)
    for start in range(0, P, step):
        rows = slice(start, start + step)
        expected = (transfer_costs(cost, solutions.q[rows], goal_q) * goal_p[:, None, :]).sum(-1)  # [p, K, N]
        valid = solutions.valid[rows]
        weight = torch.where(
            valid, torch.exp(-problem.rationality * (solutions.cost[rows].to(DTYPE) - shift[rows, None, None])), 0.0
        )
        sums[rows] = (weight * torch.where(valid, expected, 0.0)).sum(-1)
    return sums


def with_transfer(
    metrics: CandidateMetrics, hand: GraspStats, transfer: torch.Tensor, free: torch.Tensor, weight: float
) -> CandidateMetrics:
    """The metrics [P, R] with `weight` x the expected transfer (`transfer` [P, K] from `handover_transfer`, the
    handover stats [P, K] and the free-grasp matrix A [K, R]) in the goal stage of the expected cost."""
    A = free.to(DTYPE)
    denominator = torch.where(metrics.available, hand.Z @ A, 1.0)
    extra = torch.where(metrics.available, weight * (transfer @ A) / denominator, torch.nan)
    metrics.expected_goal = metrics.expected_goal + extra
    metrics.expected = metrics.expected + extra
    return metrics
