"""Planning results and service answers on the wire."""

from __future__ import annotations

from typing import Dict, List, Literal, Optional, Union

from pydantic import Field
from typing_extensions import Annotated

from service.wire.fit import PersonModel
from service.wire.geometry import PlannedPose, PlannedPosition, Strict
from service.wire.requests import CostThresholds


class Configuration(Strict):
    """One arm configuration of the person: with `grasp` (TSR name) and `grasp_index` (in the discretised set),
    joint values `q` (radians, the arm's joint order), cost, and probability (at the handover: P(q); at a goal:
    P(q | grasp), normalised within the grasp)."""

    grasp: Annotated[str, Field(description="The human grasp TSR's name.")]
    grasp_index: Annotated[int, Field(description="The grasp's index in the discretised set.")]
    q: Annotated[List[float], Field(description="The arm's joint values, radians, in the arm's joint order.")]
    cost: Annotated[float, Field(description="Its ergonomic cost C(q).")]
    probability: Annotated[float, Field(description="At the handover P(q); at a goal P(q | grasp).")]
    goal_index: Annotated[Optional[int], Field(description="The goal it reaches (goal configurations only).")] = None


class GraspChoice(Strict):
    """A human grasp the robot leaves available, and what the model expects of it."""

    grasp: Annotated[str, Field(description="The human grasp TSR's name.")]
    grasp_index: Annotated[int, Field(description="The grasp's index in the discretised set.")]
    probability: Annotated[float, Field(description="The probability that the person takes this grasp.")]
    configurations: Annotated[int, Field(description="Its arm configurations available at the handover.")]
    best_q: Annotated[List[float], Field(description="Its cheapest configuration, radians.")]
    best_cost: Annotated[float, Field(description="The cost of that configuration.")]
    expected_handover_cost: Annotated[float, Field(description="E[C] over its configurations at the handover.")]
    expected_goal_cost: Annotated[
        Optional[float], Field(description="E[C] at the goal with this grasp; null without goals.")
    ]
    goal_configurations: Annotated[
        Optional[int], Field(description="Its configurations at the goals; null without goals.")
    ]
    regrasp: Annotated[bool, Field(description="Whether the person would have to regrasp to reach a goal.")]


class CostHistogram(Strict):
    """Costs of every configuration available at the handover: bin edges and counts, and the great / OK / bad
    counts at the request's thresholds."""

    edges: Annotated[List[float], Field(description="Bin edges of the costs.")]
    counts: Annotated[List[int], Field(description="Configurations per bin.")]
    great: Annotated[int, Field(description="Configurations below the great threshold.")]
    ok: Annotated[int, Field(description="Configurations between the thresholds.")]
    bad: Annotated[int, Field(description="Configurations above the bad threshold.")]
    thresholds: Annotated[CostThresholds, Field(description="The thresholds counted at.")]


class Scores(Strict):
    """The three metrics of a candidate (feasibility counts goal configurations when there are goals)."""

    feasibility: Annotated[float, Field(description="Configurations available (at the goals, with goals).")]
    average_cost: Annotated[float, Field(description="The mean cost of the available configurations.")]
    expected_cost: Annotated[float, Field(description="The expected total cost under the choice model.")]


class LinkPair(Strict):
    """The closest link of the PR2 and link of the person, and the gap between their capsules."""

    robot_link: Annotated[str, Field(description="The PR2's link.")]
    person_link: Annotated[str, Field(description="The person's link.")]
    distance: Annotated[float, Field(description="The gap between their capsules, metres (negative: overlap).")]


class Capsule(Strict):
    """A capsule of the person's body model in `world`: the segment from `start` to `end`, and a radius."""

    link: Annotated[str, Field(description="The person's link it belongs to.")]
    start: Annotated[PlannedPosition, Field(description="One end of the segment, metres, in world.")]
    end: Annotated[PlannedPosition, Field(description="The other end of the segment, metres, in world.")]
    radius: Annotated[float, Field(description="The capsule's radius, metres.")]
    unchecked_with: Annotated[
        List[str], Field(description="The PR2 links not checked against it (the grasp conflicts decide them).")
    ] = Field(default_factory=list)


class Plan(Strict):
    """One candidate in detail: the robot's grasp and pose, a PR2 configuration, and the person's prospects."""

    rank: Annotated[int, Field(description="1 for the best plan by the request's metric.")]
    robot_grasp: Annotated[str, Field(description="The robot grasp TSR's name.")]
    robot_grasp_index: Annotated[Optional[int], Field(description="Its index in the discretised set.")]
    object_T_tool: Annotated[PlannedPose, Field(description="The PR2's r_gripper_tool_frame in the object frame.")]
    world_T_object: Annotated[PlannedPose, Field(description="The object at the handover, in world.")]
    world_T_tool: Annotated[PlannedPose, Field(description="The gripper at the handover, in world.")]
    robot_joint_names: Annotated[List[str], Field(description="The PR2 arm's joints, the order of robot_q.")]
    robot_q: Annotated[
        Optional[List[float]], Field(description="A PR2 configuration reaching it, radians; null if none.")
    ]
    scores: Annotated[Scores, Field(description="The metrics of this candidate.")]
    expected_handover_cost: Annotated[float, Field(description="E[C] at the handover.")]
    expected_goal_cost: Annotated[float, Field(description="E[C] at the goal (0 without goals).")]
    expected_total_cost: Annotated[float, Field(description="Their sum.")]
    grasp_distribution: Annotated[List[GraspChoice], Field(description="Every available human grasp.")]
    most_probable: Annotated[Configuration, Field(description="The likeliest configuration at the handover.")]
    riskiest: Annotated[Configuration, Field(description="The configuration adding most to the expected cost.")]
    histogram: Annotated[CostHistogram, Field(description="Costs of the available configurations.")]
    closest: Annotated[
        Optional[LinkPair],
        Field(description="The closest PR2-person pair at robot_q and the likeliest configuration; null if none."),
    ] = None
    body_clearance: Annotated[
        Optional[float], Field(description="The request's body clearance, metres; null if unchecked.")
    ] = None
    person_capsules: Annotated[
        List[Capsule],
        Field(description="The person's body, and the arm in the likeliest configuration, as capsules in world."),
    ] = Field(default_factory=list)


class PlanResponse(Strict):
    """The ranked plans and how the search went; `reason` says why when there are none."""

    object: Annotated[str, Field(description="The object's name.")]
    metric: Annotated[str, Field(description="The metric the plans are ranked by.")]
    person_model: Annotated[
        Optional[PersonModel],
        Field(description="The person's choice model planned for; null for a cost other than the weighted distance."),
    ] = None
    plans: Annotated[List[Plan], Field(description="The best plans the PR2 reaches, best first.")]
    human_grasps: Annotated[int, Field(description="Human grasps in the discretised set.")]
    robot_grasps: Annotated[int, Field(description="Robot grasps in the discretised set.")]
    handover_poses: Annotated[int, Field(description="Handover poses searched.")]
    candidates: Annotated[int, Field(description="Robot grasps x handover poses scored.")]
    available_candidates: Annotated[int, Field(description="Candidates leaving the person a configuration.")]
    checked_for_reach: Annotated[int, Field(description="Candidates whose PR2 reach was checked.")]
    skipped_unreachable: Annotated[
        int,
        Field(
            description="Candidates checked that are not plans: out of the PR2's reach, or, with body_clearance, "
            "reached only too close to the person or worse once re-scored."
        ),
    ]
    reason: Annotated[Optional[str], Field(description="Why there are no plans, if none.")] = None
    timings_s: Annotated[Dict[str, float], Field(description="Seconds per phase, and total.")]


class EvaluateResponse(Strict):
    """One candidate in full: its plan summary (`robot_q` null if the PR2 cannot reach it), every configuration
    available at the handover with P(q), and every goal configuration of each available grasp with P(q | g)."""

    object: Annotated[str, Field(description="The object's name.")]
    plan: Annotated[
        Optional[Plan], Field(description="The candidate as a plan; null if no configuration is available.")
    ]
    reason: Annotated[Optional[str], Field(description="Why there is no plan, if none.")] = None
    handover_configurations: Annotated[
        List[Configuration], Field(description="Every configuration available at the handover.")
    ]
    goal_configurations: Annotated[List[Configuration], Field(description="Every goal configuration of each grasp.")]
    regrasp_penalty: Annotated[float, Field(description="The penalty of a regrasp at the goal.")]


class ErrorDetail(Strict):
    """One problem with a request: `loc` is the JSON path of the offending field, first the part of the request
    (`body`, `query`, `path`); `type` a short machine-readable kind (pydantic's, or the service's own)."""

    loc: Annotated[List[Union[str, int]], Field(description="The JSON path of the offending field.")]
    msg: Annotated[str, Field(description="What is wrong.")]
    type: Annotated[str, Field(description="The kind of error, machine-readable.")]


class ErrorBody(Strict):
    """The body of every error response of the HTTP service."""

    detail: Annotated[List[ErrorDetail], Field(description="The problems, one or more.")]


class HealthStatus(Strict):
    """The service is up; `running` and `waiting` count computations on and queued for its `workers`."""

    status: Annotated[Literal["ok"], Field(description="Always ok: the service answers.")] = "ok"
    version: Annotated[str, Field(description="The service's version.")]
    workers: Annotated[int, Field(description="Worker processes.")]
    running: Annotated[int, Field(description="Computations running.")]
    waiting: Annotated[int, Field(description="Computations waiting for a worker.")]
