"""From the planner's results to wire responses."""

from __future__ import annotations

import torch

from service.core.costs import WeightedDistance
from service.core.detail import Configurations, Detail
from service.core.planner import Evaluation, Search, Selection
from service.core.problem import Problem
from service.runtime.poses import matrix_to_pose
from service.wire import (
    Capsule,
    Configuration,
    CostHistogram,
    CostThresholds,
    EvaluateResponse,
    GraspChoice,
    LinkPair,
    Plan,
    PlannedPosition,
    PlanResponse,
    Scores,
)
from service.wire.fit import PersonModel


def configurations(detail: Detail, rows: Configurations) -> list[Configuration]:
    goal_index = rows.goal_index.tolist() if rows.goal_index is not None else [None] * rows.q.shape[0]
    return [
        Configuration(
            grasp=detail.human.name(k), grasp_index=k, q=q, cost=cost, probability=probability, goal_index=goal
        )
        for k, q, cost, probability, goal in zip(
            rows.grasp_index.tolist(),
            rows.q.tolist(),
            rows.cost.tolist(),
            rows.probability.tolist(),
            goal_index,
            strict=True,
        )
    ]


def configuration(detail: Detail, rows: Configurations, i: int) -> Configuration:
    """Row `i` of `rows` alone (a plan names two of its configurations without listing them all)."""
    k = int(rows.grasp_index[i])
    return Configuration(
        grasp=detail.human.name(k),
        grasp_index=k,
        q=rows.q[i].tolist(),
        cost=float(rows.cost[i]),
        probability=float(rows.probability[i]),
        goal_index=int(rows.goal_index[i]) if rows.goal_index is not None else None,
    )


def grasp_choices(detail: Detail) -> list[GraspChoice]:
    outlook = detail.grasps
    count = len(outlook.grasp_index)
    expected_goal = outlook.expected_goal.tolist() if outlook.expected_goal is not None else [None] * count
    goal_counts = outlook.goal_configurations.tolist() if outlook.goal_configurations is not None else [None] * count
    return [
        GraspChoice(
            grasp=detail.human.name(k),
            grasp_index=k,
            probability=probability,
            configurations=configurations,
            best_q=best_q,
            best_cost=best_cost,
            expected_handover_cost=handover,
            expected_goal_cost=goal,
            goal_configurations=goal_count,
            regrasp=goal_count == 0,
        )
        for k, probability, configurations, best_q, best_cost, handover, goal, goal_count in zip(
            outlook.grasp_index.tolist(),
            outlook.probability.tolist(),
            outlook.configurations.tolist(),
            outlook.best_q.tolist(),
            outlook.best_cost.tolist(),
            outlook.expected_handover.tolist(),
            expected_goal,
            goal_counts,
            strict=True,
        )
    ]


def plan(
    problem: Problem,
    detail: Detail,
    rank: int,
    robot_grasp: str,
    robot_grasp_index: int | None,
    robot_q: torch.Tensor | None,
) -> Plan:
    metrics = detail.metrics
    handover_cost, goal_cost = float(metrics.expected_handover[0, 0]), float(metrics.expected_goal[0, 0])
    histogram = detail.histogram
    return Plan(
        rank=rank,
        robot_grasp=robot_grasp,
        robot_grasp_index=robot_grasp_index,
        object_T_tool=matrix_to_pose(detail.object_T_tool),
        world_T_object=matrix_to_pose(detail.world_T_object),
        world_T_tool=matrix_to_pose(detail.world_T_tool),
        robot_joint_names=problem.robot.arm.joint_names,
        robot_q=robot_q.tolist() if robot_q is not None else None,
        scores=Scores(
            feasibility=float(metrics.feasibility[0, 0]),
            average_cost=float(metrics.average[0, 0]),
            expected_cost=float(metrics.expected[0, 0]),
        ),
        expected_handover_cost=handover_cost,
        expected_goal_cost=goal_cost,
        expected_total_cost=handover_cost + goal_cost,
        grasp_distribution=grasp_choices(detail),
        most_probable=configuration(detail, detail.handover, detail.most_probable),
        riskiest=configuration(detail, detail.handover, detail.riskiest),
        histogram=CostHistogram(
            edges=histogram.edges.tolist(),
            counts=histogram.counts.tolist(),
            great=histogram.great,
            ok=histogram.ok,
            bad=histogram.bad,
            thresholds=CostThresholds(great=histogram.thresholds.great, bad=histogram.thresholds.bad),
        ),
        closest=(
            LinkPair(
                robot_link=detail.closest.robot_link,
                person_link=detail.closest.person_link,
                distance=detail.closest.distance,
            )
            if detail.closest is not None
            else None
        ),
        body_clearance=problem.body_clearance,
        person_capsules=capsules(detail),
    )


def capsules(detail: Detail) -> list[Capsule]:
    """The person's capsules in `world`, the arm in the likeliest configuration."""
    return [
        Capsule(
            link=c.link,
            start=PlannedPosition(**dict(zip("xyz", c.start.tolist(), strict=True))),
            end=PlannedPosition(**dict(zip("xyz", c.end.tolist(), strict=True))),
            radius=c.radius,
            unchecked_with=list(c.unchecked_with),
        )
        for c in detail.person
    ]


def person_model(problem: Problem) -> PersonModel | None:
    """The choice model a problem plans for (lambda and, for the weighted distance, its w and q*)."""
    cost = problem.cost
    if not isinstance(cost, WeightedDistance):
        return None
    return PersonModel(rationality=problem.rationality, weights=cost.weights.tolist(), rest=cost.rest.tolist())


def plan_response(problem: Problem, scored: Search, selection: Selection) -> PlanResponse:
    grasps = scored.grasps
    plans = [
        plan(problem, r.detail, rank, grasps.robot.name(r.robot_grasp_index), r.robot_grasp_index, r.robot_q)
        for rank, r in enumerate(selection.ranked, start=1)
    ]
    return PlanResponse(
        object=problem.obj.name,
        metric=selection.metric,
        person_model=person_model(problem),
        plans=plans,
        human_grasps=len(grasps.human),
        robot_grasps=len(grasps.robot),
        handover_poses=scored.poses.shape[0],
        candidates=scored.candidates,
        available_candidates=selection.available,
        checked_for_reach=selection.checked,
        skipped_unreachable=selection.checked - len(plans),
        reason=selection.reason,
        timings_s=selection.timings,
    )


def evaluate_response(problem: Problem, evaluation: Evaluation) -> EvaluateResponse:
    detail = evaluation.detail
    if detail is None:
        return EvaluateResponse(
            object=problem.obj.name,
            plan=None,
            reason=evaluation.reason,
            handover_configurations=[],
            goal_configurations=[],
            regrasp_penalty=problem.regrasp_penalty,
        )
    summary = plan(problem, detail, 1, "given", None, evaluation.robot_q)
    return EvaluateResponse(
        object=problem.obj.name,
        plan=summary,
        reason=evaluation.reason,
        handover_configurations=configurations(detail, detail.handover),
        goal_configurations=configurations(detail, detail.goal),
        regrasp_penalty=problem.regrasp_penalty,
    )
