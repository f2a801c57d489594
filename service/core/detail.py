"""One candidate in full: every configuration available to the person at the handover with P(q), every goal
configuration of each available grasp with P(q | g), what the model expects of each grasp, the metrics
recomputed from them and the cost histogram. Batched over configurations and grasps.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import torch

from service.core.collision import ClosestPair, PlacedCapsule, closest_pair, person_clear, person_in_world
from service.core.errors import PlanningError
from service.core.grasps import GraspSet
from service.core.masking import solution_metrics
from service.core.metrics import DTYPE, CandidateMetrics, finite_shift
from service.core.problem import GoalSolutions, Problem, Solutions, Thresholds, solve_person

HISTOGRAM_BINS = 20


@dataclass
class Configurations:
    """Rows of the person's arm configurations: `grasp_index` [M] (in the discretised human grasps), `q` [M, 7],
    `cost` [M], `probability` [M] and, at goals, `goal_index` [M]."""

    grasp_index: torch.Tensor
    q: torch.Tensor
    cost: torch.Tensor
    probability: torch.Tensor
    goal_index: torch.Tensor | None = None


@dataclass
class GraspOutlook:
    """Each human grasp [A] the candidate leaves available, most probable first: P(g), its configurations at the
    handover, the cheapest of them, its expected handover cost and, with goals, its expected goal cost and goal
    configurations (0 where the person would have to regrasp)."""

    grasp_index: torch.Tensor
    probability: torch.Tensor
    configurations: torch.Tensor
    best_q: torch.Tensor
    best_cost: torch.Tensor
    expected_handover: torch.Tensor
    expected_goal: torch.Tensor | None
    goal_configurations: torch.Tensor | None


@dataclass
class Histogram:
    """Costs of the configurations at the handover: bin `edges` [B + 1], `counts` [B] and the great / OK / bad
    counts at `thresholds`."""

    edges: torch.Tensor
    counts: torch.Tensor
    great: int
    ok: int
    bad: int
    thresholds: Thresholds


@dataclass
class Detail:
    """Every configuration of one candidate, with the model's probabilities and expectations; `most_probable`
    and `riskiest` (see `riskiest`) are rows of `handover`. The goal configurations (`goal`) are listed when
    first asked for (an evaluation lists them; a plan does not, and they are goals x grasps x solutions)."""

    human: GraspSet
    world_T_object: torch.Tensor
    object_T_tool: torch.Tensor
    handover: Configurations
    goals: GoalSolutions | None
    available: torch.Tensor  # [K]: the human grasps with a configuration at the handover
    rationality: float
    grasps: GraspOutlook
    metrics: CandidateMetrics
    histogram: Histogram
    most_probable: int
    riskiest: int
    person: list[PlacedCapsule]  # the person's capsules in `world`, the arm at the likeliest configuration
    closest: ClosestPair | None  # the closest robot-person pair at the likeliest configuration, given the PR2's

    @property
    def world_T_tool(self) -> torch.Tensor:
        return self.world_T_object @ self.object_T_tool

    @cached_property
    def goal(self) -> Configurations:
        """Every goal configuration of the available grasps, with P(q | g)."""
        return _goal_configurations(self.rationality, self.goals, self.available)


def describe(
    problem: Problem,
    human: GraspSet,
    goals: GoalSolutions | None,
    world_T_object: torch.Tensor,
    object_T_tool: torch.Tensor,
    free: torch.Tensor,
    robot_q: torch.Tensor | None = None,
    clear: torch.Tensor | None = None,
    solved: Solutions | None = None,
) -> Detail:
    """Every available configuration of one candidate (the human grasps `free` [K] leaves and, with the PR2 at
    robot_q [7] and `body_clearance` set, those clear of the PR2's arm: `clear` [K, N] where the search has
    them already, `service.core.masking`); PlanningError if it leaves the person none at the handover. With
    robot_q, `closest` is the closest robot-person pair at the likeliest one. `solved` [1, K, N]: the person's
    IK at the pose, where the caller has it (`solve_person`)."""
    lam = problem.rationality
    hand = solve_person(problem, world_T_object[None], human.object_T_grasp) if solved is None else solved
    valid = hand.valid[0] & free[:, None]
    if robot_q is not None and problem.body_clearance is not None:
        if clear is None:
            clear = person_clear(problem, hand.q.reshape(1, -1, 7), valid.reshape(1, -1), robot_q[None])
        if valid.any() and not clear.any():
            raise PlanningError(
                f"the candidate leaves the person no configuration at the handover {problem.body_clearance} m clear "
                "of the PR2's arm"
            )
        valid = clear.reshape(valid.shape)
    cost = hand.cost[0].to(DTYPE)
    stats, metrics = solution_metrics(problem, hand, valid[None], goals)
    total_Z = stats.Z.sum()
    if total_Z == 0:
        raise PlanningError("the candidate leaves the person no configuration at the handover")
    weight = torch.where(valid, torch.exp(-lam * (cost - stats.shift[0])), torch.zeros_like(cost)) / total_Z

    k, n = valid.nonzero(as_tuple=True)
    handover = Configurations(grasp_index=k, q=hand.q[0, k, n], cost=cost[k, n], probability=weight[k, n])
    total = handover.cost + (goals.costs.expected[k] if goals is not None else 0.0)
    available = valid.any(-1)
    most_probable = int(handover.probability.argmax())
    person = person_in_world(problem.person, handover.q[most_probable])
    return Detail(
        human=human,
        world_T_object=world_T_object,
        object_T_tool=object_T_tool,
        handover=handover,
        goals=goals,
        available=available,
        rationality=lam,
        grasps=_outlook(hand.q[0], cost, valid, weight, stats.Z[0], stats.E[0], goals),
        metrics=metrics,
        histogram=histogram(cost[valid], problem.thresholds),
        most_probable=most_probable,
        riskiest=riskiest(handover.probability, total),
        person=person,
        closest=closest_pair(problem, robot_q, person) if robot_q is not None else None,
    )


def riskiest(probability: torch.Tensor, total: torch.Tensor) -> int:
    """The configuration with the largest contribution P(q) (C(q) - C_min) to the expected excess cost over the
    best available configuration (the paper's "largest contribution to the total cost", a choice likely enough
    to matter yet costly): probabilities and total costs [M] (the handover cost plus, with goals, the grasp's
    expected goal cost). The cheapest configuration contributes nothing; where every one costs C_min, the first.
    """
    return int((probability * (total - total.min())).argmax())


def _outlook(
    q: torch.Tensor,
    cost: torch.Tensor,
    valid: torch.Tensor,
    weight: torch.Tensor,
    Z: torch.Tensor,
    E: torch.Tensor,
    goals: GoalSolutions | None,
) -> GraspOutlook:
    """Per available grasp (of q [K, N, 7], cost, valid, weight [K, N], Z, E [K]), most probable first."""
    available = valid.any(-1).nonzero().squeeze(-1)
    probability = weight.sum(-1)[available]
    order = available[torch.sort(-probability, stable=True).indices]
    best = torch.where(valid, cost, torch.inf).argmin(-1)[order]
    best_cost = cost[order, best]
    expected = torch.where(Z[order] > 0, E[order] / torch.where(Z[order] > 0, Z[order], 1.0), best_cost)
    return GraspOutlook(
        grasp_index=order,
        probability=weight.sum(-1)[order],
        configurations=valid.sum(-1)[order],
        best_q=q[order, best],
        best_cost=best_cost,
        expected_handover=expected,
        expected_goal=goals.costs.expected[order] if goals is not None else None,
        goal_configurations=goals.costs.count[order].long() if goals is not None else None,
    )


def _goal_configurations(rationality: float, goals: GoalSolutions | None, available: torch.Tensor) -> Configurations:
    """Goal configurations [K, G, N] of the `available` grasps [K], with P(q | g) normalised within each grasp
    over every goal."""
    if goals is None:
        empty = torch.zeros(0, dtype=torch.long)
        return Configurations(empty, torch.zeros(0, 7), torch.zeros(0, dtype=DTYPE), torch.zeros(0, dtype=DTYPE))
    valid = goals.solutions.valid & available[:, None, None]
    cost = goals.solutions.cost.to(DTYPE)
    shift = finite_shift(torch.where(valid, cost, torch.inf).flatten(1).amin(-1))
    weight = torch.where(valid, torch.exp(-rationality * (cost - shift[:, None, None])), 0.0)
    weight = weight / weight.flatten(1).sum(-1).clamp_min(torch.finfo(DTYPE).tiny)[:, None, None]
    k, g, n = valid.nonzero(as_tuple=True)
    return Configurations(
        grasp_index=k, q=goals.solutions.q[k, g, n], cost=cost[k, g, n], probability=weight[k, g, n], goal_index=g
    )


def histogram(costs: torch.Tensor, thresholds: Thresholds) -> Histogram:
    """Histogram of configuration costs and the great / OK / bad counts."""
    top = max(float(costs.max()) if costs.numel() else 0.0, 1.5 * thresholds.bad, 1e-9)
    great = int((costs < thresholds.great).sum())
    bad = int((costs > thresholds.bad).sum())
    return Histogram(
        edges=torch.linspace(0.0, top, HISTOGRAM_BINS + 1, dtype=DTYPE),
        counts=torch.histc(costs.to(DTYPE), bins=HISTOGRAM_BINS, min=0.0, max=top).long(),
        great=great,
        ok=int(costs.numel()) - great - bad,
        bad=bad,
        thresholds=thresholds,
    )
