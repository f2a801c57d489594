"""From wire requests to planner problems: the object, goals, person, robot, cost and discretisation a request
describes, with the wire models' defaults (the core declares none of its own)."""

from __future__ import annotations

from functools import cache

import torch

from kinematics.tsr import TSR
from service.core.costs import CostFunction, RulaScore, WeightedDistance
from service.core.objects import HandoverObject
from service.core.problem import Problem, Thresholds
from service.core.scene import HandoverRegion, Person, RobotPlacement
from service.runtime.catalog import builtin_object
from service.runtime.errors import RequestError
from service.runtime.poses import pose_to_matrix
from service.wire import ObjectSpec, PersonSpec, ProblemSpec, RegionSpec, RobotSpec, RulaCost, TSRSpec


def object_spec(spec: ProblemSpec) -> ObjectSpec:
    """The request's object: a built-in one by name (RequestError at `object` if unknown) or its own spec."""
    return builtin_object(spec.object) if isinstance(spec.object, str) else spec.object


def tsr(spec: TSRSpec) -> TSR:
    return TSR(spec.T0_w, spec.Tw_e, spec.Bw, name=spec.name)


def handover_object(spec: ObjectSpec) -> HandoverObject:
    """The planner's view of an object spec."""
    return HandoverObject(
        name=spec.name,
        human_tsrs=tuple(tsr(t) for t in spec.human_grasps),
        robot_tsrs=tuple(tsr(t) for t in spec.robot_grasps),
    )


@cache
def builtin_handover_object(name: str) -> HandoverObject:
    return handover_object(builtin_object(name))


def goal_poses(spec: ProblemSpec, obj: ObjectSpec) -> tuple[torch.Tensor, tuple[str, ...]]:
    """`world_T_object` [G, 4, 4] of the request's goals and their names (`goal_<i>` for poses); RequestError
    at `goals[i]` for a name the object does not have."""
    named = {g.name: g.pose for g in [*obj.goals, *obj.user_study_goals]}
    poses, names = [], []
    for i, goal in enumerate(spec.goals):
        if isinstance(goal, str):
            if goal not in named:
                raise RequestError(
                    ("goals", i), f"object {obj.name!r} has no goal {goal!r}; known goals: {sorted(named)}"
                )
            poses.append(pose_to_matrix(named[goal]))
            names.append(goal)
        else:
            poses.append(pose_to_matrix(goal))
            names.append(f"goal_{i}")
    return (torch.stack(poses) if poses else torch.zeros(0, 4, 4, dtype=torch.float64)), tuple(names)


def person(spec: PersonSpec) -> Person:
    return Person(**spec.model_dump())


def robot(spec: RobotSpec) -> RobotPlacement:
    return RobotPlacement(**spec.model_dump())


def region(spec: RegionSpec) -> HandoverRegion:
    return HandoverRegion(counts=spec.counts, orientations=spec.orientations)


def cost_function(spec: ProblemSpec, who: Person) -> CostFunction:
    if isinstance(spec.cost, RulaCost):
        return RulaScore()
    arm = who.arm
    rest = torch.tensor(spec.cost.rest, dtype=torch.float64) if spec.cost.rest is not None else arm.rest
    weights = torch.tensor(spec.cost.weights, dtype=torch.float64) if spec.cost.weights is not None else arm.weights
    return WeightedDistance(rest, weights)


def build_problem(spec: ProblemSpec) -> Problem:
    """The planner problem a request describes; RequestError naming the field for unknown objects or goals."""
    obj = object_spec(spec)
    goals, names = goal_poses(spec, obj)
    who = person(spec.person)
    return Problem(
        obj=builtin_handover_object(obj.name) if isinstance(spec.object, str) else handover_object(obj),
        goals=goals,
        goal_names=names,
        person=who,
        robot=robot(spec.robot),
        cost=cost_function(spec, who),
        rationality=spec.rationality,
        regrasp_penalty=spec.regrasp_penalty,
        transfer_weight=spec.transfer_weight,
        human_resolution=(spec.human_resolution.metres, spec.human_resolution.radians),
        robot_resolution=(spec.robot_resolution.metres, spec.robot_resolution.radians),
        swivel_samples=spec.swivel_samples,
        clearance=spec.clearance,
        thresholds=Thresholds(great=spec.thresholds.great, bad=spec.thresholds.bad),
        body_clearance=spec.body_clearance,
    )
