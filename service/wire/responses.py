"""Planning results and service answers on the wire."""

from __future__ import annotations

from typing import Literal

from service.wire.geometry import PlannedPose, Strict
from service.wire.requests import CostThresholds


class Configuration(Strict):
    """One arm configuration of the person: with `grasp` (TSR name) and `grasp_index` (in the discretised set),
    joint values `q` (radians, the arm's joint order), cost, and probability (at the handover: P(q); at a goal:
    P(q | grasp), normalised within the grasp)."""

    grasp: str
    grasp_index: int
    q: list[float]
    cost: float
    probability: float
    goal_index: int | None = None


class GraspChoice(Strict):
    """A human grasp the robot leaves available, and what the model expects of it."""

    grasp: str
    grasp_index: int
    probability: float
    configurations: int
    best_q: list[float]
    best_cost: float
    expected_handover_cost: float
    expected_goal_cost: float | None
    goal_configurations: int | None
    regrasp: bool


class CostHistogram(Strict):
    """Costs of every configuration available at the handover: bin edges and counts, and the great / OK / bad
    counts at the request's thresholds."""

    edges: list[float]
    counts: list[int]
    great: int
    ok: int
    bad: int
    thresholds: CostThresholds


class Scores(Strict):
    """The three metrics of a candidate (feasibility counts goal configurations when there are goals)."""

    feasibility: float
    average_cost: float
    expected_cost: float


class Plan(Strict):
    """One candidate in detail: the robot's grasp and pose, a PR2 configuration, and the person's prospects."""

    rank: int
    robot_grasp: str
    robot_grasp_index: int | None
    object_T_tool: PlannedPose
    world_T_object: PlannedPose
    world_T_tool: PlannedPose
    robot_joint_names: list[str]
    robot_q: list[float] | None
    scores: Scores
    expected_handover_cost: float
    expected_goal_cost: float
    expected_total_cost: float
    grasp_distribution: list[GraspChoice]
    most_probable: Configuration
    riskiest: Configuration
    histogram: CostHistogram


class PlanResponse(Strict):
    """The ranked plans and how the search went; `reason` says why when there are none."""

    object: str
    metric: str
    plans: list[Plan]
    human_grasps: int
    robot_grasps: int
    handover_poses: int
    candidates: int
    available_candidates: int
    checked_for_reach: int
    skipped_unreachable: int
    reason: str | None = None
    timings_s: dict[str, float]


class EvaluateResponse(Strict):
    """One candidate in full: its plan summary (`robot_q` null if the PR2 cannot reach it), every configuration
    available at the handover with P(q), and every goal configuration of each available grasp with P(q | g)."""

    object: str
    plan: Plan | None
    reason: str | None = None
    handover_configurations: list[Configuration]
    goal_configurations: list[Configuration]
    regrasp_penalty: float


class ErrorDetail(Strict):
    """One problem with a request: `loc` is the JSON path of the offending field, first the part of the request
    (`body`, `query`, `path`); `type` a short machine-readable kind (pydantic's, or the service's own)."""

    loc: list[str | int]
    msg: str
    type: str


class ErrorBody(Strict):
    """The body of every error response of the HTTP service."""

    detail: list[ErrorDetail]


class HealthStatus(Strict):
    """The service is up; `running` and `waiting` count computations on and queued for its `workers`."""

    status: Literal["ok"] = "ok"
    version: str
    workers: int
    running: int
    waiting: int
