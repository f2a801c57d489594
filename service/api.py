"""From wire requests to planner problems and back: the one entry point every adapter (HTTP, zenoh, CLI) calls."""

from __future__ import annotations

import torch

from service.costs import CostFunction, RulaScore, WeightedDistance
from service.grasps import discretise
from service.objects import HandoverObject, builtin_object, pose_to_matrix
from service.planner import PlanningError, PlanningTimeoutError, Problem, evaluate, plan
from service.scene import HandoverRegion, Person, RobotPlacement
from service.schema import EvaluateRequest, EvaluateResponse, PlanRequest, PlanResponse, ProblemSpec, RulaCost


class RequestError(ValueError):
    """A request that names something that does not exist; `location` is the JSON path of the offending field."""

    def __init__(self, location: tuple[str | int, ...], message: str):
        super().__init__(message)
        self.location = location
        self.message = message


def resolve_object(spec: ProblemSpec) -> HandoverObject:
    if isinstance(spec.object, str):
        try:
            return builtin_object(spec.object)
        except KeyError as error:
            raise RequestError(("object",), str(error.args[0])) from error
    return HandoverObject.from_spec(spec.object)


def build_problem(spec: ProblemSpec) -> Problem:
    """The planner problem a request describes; RequestError naming the field for unknown objects or goals."""
    obj = resolve_object(spec)
    poses, names = [], []
    for i, goal in enumerate(spec.goals):
        if isinstance(goal, str):
            try:
                poses.append(obj.goal(goal))
            except KeyError as error:
                raise RequestError(("goals", i), str(error.args[0])) from error
            names.append(goal)
        else:
            poses.append(pose_to_matrix(goal))
            names.append(f"goal_{i}")
    person = Person(**spec.person.model_dump())
    cost: CostFunction
    if isinstance(spec.cost, RulaCost):
        cost = RulaScore()
    else:
        arm = person.arm
        rest = torch.tensor(spec.cost.rest, dtype=torch.float64) if spec.cost.rest is not None else arm.rest
        weights = torch.tensor(spec.cost.weights, dtype=torch.float64) if spec.cost.weights is not None else arm.weights
        cost = WeightedDistance(rest, weights)
    return Problem(
        obj=obj,
        goals=torch.stack(poses) if poses else torch.zeros(0, 4, 4, dtype=torch.float64),
        goal_names=tuple(names),
        person=person,
        robot=RobotPlacement(**spec.robot.model_dump()),
        cost=cost,
        rationality=spec.rationality,
        regrasp_penalty=spec.regrasp_penalty,
        human_resolution=(spec.human_resolution.metres, spec.human_resolution.radians),
        robot_resolution=(spec.robot_resolution.metres, spec.robot_resolution.radians),
        swivel_samples=spec.swivel_samples,
        clearance=spec.clearance,
        thresholds=spec.thresholds,
        seed=spec.seed,
    )


def plan_size(request: PlanRequest) -> dict[str, int]:
    """How big a plan request's search is (cheap: discretises the TSRs, solves nothing), for admission limits."""
    obj = resolve_object(request)
    human = len(discretise(obj.human_tsrs, (request.human_resolution.metres, request.human_resolution.radians)))
    robot = len(discretise(obj.robot_tsrs, (request.robot_resolution.metres, request.robot_resolution.radians)))
    nx, ny, nz = request.region.counts
    poses = nx * ny * nz * request.region.orientations
    return {
        "human_grasps": human,
        "robot_grasps": robot,
        "handover_poses": poses,
        "candidates": poses * robot,
        "human_ik_targets": poses * human + human * len(request.goals),
    }


def run_plan(request: PlanRequest, deadline: float | None = None) -> PlanResponse:
    """Plan a request; `deadline` is a `time.perf_counter()` value past which PlanningTimeoutError is raised."""
    problem = build_problem(request)
    region = HandoverRegion(counts=request.region.counts, orientations=request.region.orientations)
    return plan(problem, metric=request.metric, region=region, top_k=request.top_k, deadline=deadline)


def run_evaluate(request: EvaluateRequest) -> EvaluateResponse:
    problem = build_problem(request)
    return evaluate(problem, pose_to_matrix(request.world_T_object), pose_to_matrix(request.object_T_tool))


__all__ = [
    "PlanningError",
    "PlanningTimeoutError",
    "RequestError",
    "build_problem",
    "plan_size",
    "run_evaluate",
    "run_plan",
]
