"""A planning problem (the object, goals, person, robot, cost, choice model and discretisation) and the
person's IK, which depends on the handover pose and the human grasp only, never on the robot's grasp."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from kinematics.se3 import invert
from service.core.costs import CostFunction
from service.core.errors import PlanningError
from service.core.grasps import GraspSet
from service.core.metrics import GoalCosts, goal_costs
from service.core.objects import HandoverObject
from service.core.scene import Person, RobotPlacement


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
    seed: int

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rationality) and self.rationality >= 0):
            raise PlanningError(f"rationality: expected a finite lambda >= 0, got {self.rationality}")
        if not (math.isfinite(self.regrasp_penalty) and self.regrasp_penalty >= 0):
            raise PlanningError(f"regrasp_penalty: expected a finite cost >= 0, got {self.regrasp_penalty}")
        if self.goals.ndim != 3 or self.goals.shape[1:] != (4, 4) or len(self.goal_names) != self.goals.shape[0]:
            raise PlanningError("goals: expected [G, 4, 4] world_T_object poses with one name each")


@dataclass
class Solutions:
    """Human IK solutions of poses x grasps: q [..., K, N, 7], valid and cost [..., K, N]."""

    q: torch.Tensor
    valid: torch.Tensor
    cost: torch.Tensor


def solve_person(problem: Problem, world_T_object: torch.Tensor, object_T_palm: torch.Tensor) -> Solutions:
    """IK of the person's arm for every object pose [P, 4, 4] with every grasp [K, 4, 4] (float32 IK)."""
    shoulder_T_world = invert(problem.person.world_T_shoulder)
    shoulder_T_palm = (shoulder_T_world @ world_T_object)[:, None] @ object_T_palm[None]
    solution = problem.person.arm.inverse(shoulder_T_palm.float(), problem.swivel_samples)
    return Solutions(solution.q, solution.valid, problem.cost(solution.q))


@dataclass
class GoalSolutions:
    """Goal IK of every human grasp at every goal ([K, G, N]) and the per-grasp goal costs."""

    solutions: Solutions
    costs: GoalCosts


def solve_goals(problem: Problem, human: GraspSet) -> GoalSolutions | None:
    """Goal IK and costs; PlanningError naming any goal that no human grasp reaches."""
    if problem.goals.shape[0] == 0:
        return None
    per_goal = solve_person(problem, problem.goals, human.object_T_grasp)  # [G, K, N]
    unreachable = [name for name, ok in zip(problem.goal_names, per_goal.valid.any(-1).any(-1), strict=True) if not ok]
    if unreachable:
        raise PlanningError(f"goal(s) {unreachable} out of the person's reach with every human grasp")
    solutions = Solutions(*(t.transpose(0, 1) for t in (per_goal.q, per_goal.valid, per_goal.cost)))
    costs = goal_costs(solutions.cost, solutions.valid, problem.rationality, problem.regrasp_penalty)
    return GoalSolutions(solutions, costs)
