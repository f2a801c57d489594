"""A planning problem (the object, goals, person, robot, cost, choice model and discretisation) and the
person's IK, which depends on the handover pose and the human grasp only, never on the robot's grasp.

Human IK runs in chunks of at most `IK_SOLUTIONS_PER_CHUNK` solutions (targets x solutions per target, so that
more swivel samples make smaller chunks of targets), which bounds the memory of every phase; the deadline is
checked between chunks.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from kinematics import srs_ik
from kinematics.se3 import compose, invert
from kinematics.srs_sums import TargetSums, target_sums
from service.core.costs import CostFunction, WeightedDistance
from service.core.errors import PlanningError, PlanningTimeoutError
from service.core.grasps import GraspSet
from service.core.metrics import DTYPE, GoalCosts, GraspStats, goal_costs, shared_shift
from service.core.objects import HandoverObject
from service.core.regrasp import regrasp_at_best
from service.core.scene import Person, RobotPlacement

# Human IK solutions per batch (16,384 targets at the default 16 swivel samples, 32 solutions per target): the
# working memory of a batch is ~110 bytes per solution (IK, cost and reduction in float64; measured), ~60 MB.
IK_SOLUTIONS_PER_CHUNK = 16384 * 32
IK_DTYPE = torch.float32  # the person's IK (its hand frames made in float64 and rounded once)


def check_deadline(deadline: float | None, stage: str) -> None:
    """PlanningTimeoutError once `deadline` (a `time.perf_counter()` value of this process) has passed."""
    if deadline is not None and time.perf_counter() > deadline:
        raise PlanningTimeoutError(f"the plan exceeded its time budget while {stage}")


def per_chunk(solutions_each: int) -> int:
    """How many items of `solutions_each` IK solutions each make one chunk (at least one item)."""
    return max(1, IK_SOLUTIONS_PER_CHUNK // max(solutions_each, 1))


def fill(whole: Any, part: Any, at: slice | tuple[slice, ...]) -> None:
    """Copy each tensor field of the dataclass `part` into `[at]` of the same field of `whole` (a chunk's results
    into tensors allocated up front: small tensors kept between chunks' large temporaries fragment the heap, and
    a process grew by ~10 MB a chunk, 1.2 GB at 256 swivel samples, when the chunks were concatenated at the end)."""
    for field in dataclasses.fields(whole):
        getattr(whole, field.name)[at] = getattr(part, field.name)


@dataclass(frozen=True)
class Thresholds:
    """Costs below `great` are great choices, from `great` to `bad` OK, above `bad` bad (the paper's Fig. 2)."""

    great: float
    bad: float


@dataclass(frozen=True)
class Problem:
    """Everything a plan depends on. `goals` [G, 4, 4] are `world_T_object` alternatives (G may be 0);
    resolutions are the largest grid spacing (metres, radians) over the TSRs' bounds."""

    obj: HandoverObject
    goals: torch.Tensor
    goal_names: tuple[str, ...]
    person: Person
    robot: RobotPlacement
    cost: CostFunction
    rationality: float
    regrasp_penalty: float
    human_resolution: tuple[float, float]
    robot_resolution: tuple[float, float]
    swivel_samples: int
    clearance: float
    thresholds: Thresholds
    body_clearance: float | None  # metres between the PR2 and the person (`service.core.collision`); None: unchecked
    transfer_weight: float = 0.0  # > 0: the motion to the goal is costed (service.core.transfer)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rationality) and self.rationality >= 0):
            raise PlanningError(f"rationality: expected a finite lambda >= 0, got {self.rationality}")
        if not (math.isfinite(self.regrasp_penalty) and self.regrasp_penalty >= 0):
            raise PlanningError(f"regrasp_penalty: expected a finite cost >= 0, got {self.regrasp_penalty}")
        if self.body_clearance is not None and not (math.isfinite(self.body_clearance) and self.body_clearance >= 0):
            raise PlanningError(f"body_clearance: expected finite metres >= 0 or None, got {self.body_clearance}")
        if not (math.isfinite(self.transfer_weight) and self.transfer_weight >= 0):
            raise PlanningError(f"transfer_weight: expected a finite weight >= 0, got {self.transfer_weight}")
        if self.goals.ndim != 3 or self.goals.shape[1:] != (4, 4) or len(self.goal_names) != self.goals.shape[0]:
            raise PlanningError("goals: expected [G, 4, 4] world_T_object poses with one name each")

    @property
    def solutions_per_target(self) -> int:
        """N: human IK solutions of one target (swivel samples x the elbow branches the joint limits allow)."""
        return srs_ik.solutions_per_target(self.person.arm.geometry, self.swivel_samples)


@dataclass
class Solutions:
    """Human IK solutions of poses x grasps: q [..., K, N, 7], valid and cost [..., K, N]."""

    q: torch.Tensor
    valid: torch.Tensor
    cost: torch.Tensor


def solve_person(problem: Problem, world_T_object: torch.Tensor, object_T_palm: torch.Tensor) -> Solutions:
    """IK of the person's arm for every object pose [P, 4, 4] with every grasp [K, 4, 4] (`IK_DTYPE`)."""
    shoulder_T_palm = compose(shoulder_T(problem, world_T_object)[:, None], object_T_palm[None])
    solution = problem.person.arm.inverse(shoulder_T_palm, problem.swivel_samples, IK_DTYPE)
    return Solutions(solution.q, solution.valid, problem.cost(solution.q))


def shoulder_T(problem: Problem, world_T_object: torch.Tensor) -> torch.Tensor:
    """`shoulder_T_object` [P, 4, 4] of object poses [P, 4, 4] (float64)."""
    return invert(problem.person.world_T_shoulder) @ world_T_object


@dataclass
class TargetSolutions:
    """Human IK solutions of the targets (object pose p, grasp k of K) that may have any, in a flat order:
    `target` [M] (p * K + k), q [M, N, 7], valid and cost [M, N]; every other target has no solution."""

    target: torch.Tensor
    q: torch.Tensor
    valid: torch.Tensor
    cost: torch.Tensor


def solve_person_targets(
    problem: Problem, world_T_object: torch.Tensor, object_T_palm: torch.Tensor
) -> TargetSolutions:
    """`solve_person` of every object pose [P, 4, 4] with every grasp [K, 4, 4], keeping only the targets that
    may have a solution (most of a plan's are out of the arm's reach or its joint limits)."""
    shoulder_T_palm = compose(shoulder_T(problem, world_T_object)[:, None], object_T_palm[None])
    target, solution = problem.person.arm.inverse_solvable(
        shoulder_T_palm.reshape(-1, 4, 4), problem.swivel_samples, IK_DTYPE
    )
    return TargetSolutions(target, solution.q, solution.valid, problem.cost(solution.q))


def sum_person(
    problem: Problem, world_T_object: torch.Tensor, object_T_palm: torch.Tensor, deadline: float | None = None
) -> GraspStats:
    """The handover stats [P, K] of every object pose [P, 4, 4] with every grasp [K, 4, 4], for a weighted-distance
    cost, straight from the IK (`kinematics.srs_sums`: no configuration kept, so no chunks); the deadline is
    checked before each part of the IK's threads (`kinematics.srs_ik.PART` targets). The same sums as
    `reduce_targets` of `solve_person_targets`."""
    cost = problem.cost
    assert isinstance(cost, WeightedDistance)
    P, K = world_T_object.shape[0], object_T_palm.shape[0]
    sums = TargetSums(*(np.empty(P * K) for _ in range(5)))
    finished = target_sums(
        problem.person.arm,
        shoulder_T(problem, world_T_object),
        object_T_palm,
        problem.swivel_samples,
        (cost.rest, cost.weights, cost.scale),
        problem.rationality,
        IK_DTYPE,
        range(P * K),
        sums,
        cancelled=lambda: deadline is not None and time.perf_counter() > deadline,
    )
    if not finished:
        check_deadline(deadline, "scoring candidates")
    count, Z, E, S, least = (torch.from_numpy(array).view(P, K) for array in sums)
    return shared_shift(count, Z, E, S, least, problem.rationality)


@dataclass
class GoalSolutions:
    """Goal IK of every human grasp at every goal ([K, G, N]) and the per-grasp goal costs."""

    solutions: Solutions
    costs: GoalCosts


def solve_goals(problem: Problem, human: GraspSet, deadline: float | None = None) -> GoalSolutions | None:
    """Goal IK and costs, in chunks of goals (IK) and of grasps (costs); PlanningError naming any goal that no
    human grasp reaches."""
    G, K = problem.goals.shape[0], len(human)
    if G == 0:
        return None
    solutions: Solutions | None = None
    step = per_chunk(K * problem.solutions_per_target)
    for start in range(0, G, step):
        check_deadline(deadline, "solving the goals' IK")
        rows = slice(start, start + step)
        part = solve_person(problem, problem.goals[rows], human.object_T_grasp)  # [g, K, N]
        if solutions is None:  # [K, G, N], filled chunk by chunk (its pages become resident as they are written)
            solutions = Solutions(*(t.new_empty(K, G, *t.shape[2:]) for t in (part.q, part.valid, part.cost)))
        fill(solutions, Solutions(*(t.transpose(0, 1) for t in (part.q, part.valid, part.cost))), (slice(None), rows))
        del part
    assert solutions is not None
    reached = solutions.valid.any(-1).any(0)
    unreachable = [name for name, ok in zip(problem.goal_names, reached.tolist(), strict=True) if not ok]
    if unreachable:
        raise PlanningError(f"goal(s) {unreachable} out of the person's reach with every human grasp")
    costs = GoalCosts(*(torch.zeros(K, dtype=DTYPE) for _ in range(3)))  # filled in place, as the IK
    step = per_chunk(G * problem.solutions_per_target)
    for start in range(0, K, step):
        check_deadline(deadline, "computing the goals' costs")
        rows = slice(start, start + step)
        fill(
            costs,
            goal_costs(solutions.cost[rows], solutions.valid[rows], problem.rationality, problem.regrasp_penalty),
            rows,
        )
    if problem.transfer_weight > 0:  # the transfer option's hook: a regrasp costed as a real action
        costs = regrasp_at_best(costs, problem.regrasp_penalty)
    return GoalSolutions(solutions, costs)
