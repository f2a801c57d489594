"""The wire schema: one set of pydantic models for object files, HTTP, zenoh and the Python client.

Pure Python (no torch, no numpy), so that clients import it without the planner's dependencies. Poses have
the shape of `geometry_msgs/Pose`; transforms inside TSRs are 4x4 row-major matrices, as in the TSR library.
Every model refuses unknown fields, so a misspelt key is an error that names it, never silently ignored.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

RIGID_TOLERANCE = 1e-6
UNIT_QUATERNION_TOLERANCE = 1e-3

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Row4 = Annotated[list[FiniteFloat], Field(min_length=4, max_length=4)]
Matrix4 = Annotated[list[Row4], Field(min_length=4, max_length=4)]
Bound = Annotated[list[FiniteFloat], Field(min_length=2, max_length=2)]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Vector3(Strict):
    x: FiniteFloat
    y: FiniteFloat
    z: FiniteFloat


class Quaternion(Strict):
    """A unit quaternion {x, y, z, w}; a norm off by more than 1e-3 is refused, not normalised."""

    x: FiniteFloat
    y: FiniteFloat
    z: FiniteFloat
    w: FiniteFloat

    @model_validator(mode="after")
    def _unit(self) -> Quaternion:
        norm = math.sqrt(self.x**2 + self.y**2 + self.z**2 + self.w**2)
        if abs(norm - 1.0) > UNIT_QUATERNION_TOLERANCE:
            raise ValueError(f"quaternion norm is {norm:.6g}, expected 1 (within {UNIT_QUATERNION_TOLERANCE})")
        return self


class Pose(Strict):
    """`geometry_msgs/Pose`: the pose of a frame in a parent frame."""

    position: Vector3
    orientation: Quaternion = Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)


def check_rigid(matrix: list[list[float]]) -> list[list[float]]:
    """Refuse a 4x4 matrix that is not a rigid transform (orthonormal rotation, det +1, last row 0 0 0 1)."""
    if any(abs(a - b) > RIGID_TOLERANCE for a, b in zip(matrix[3], (0.0, 0.0, 0.0, 1.0), strict=True)):
        raise ValueError(f"last row must be [0, 0, 0, 1], got {matrix[3]}")
    rotation = [row[:3] for row in matrix[:3]]
    for i in range(3):
        for j in range(3):
            dot = sum(rotation[k][i] * rotation[k][j] for k in range(3))
            if abs(dot - (1.0 if i == j else 0.0)) > RIGID_TOLERANCE:
                raise ValueError("rotation part is not orthonormal (columns must be unit and perpendicular)")
    (a, b, c), (d, e, f), (g, h, k) = rotation
    if a * (e * k - f * h) - b * (d * k - f * g) + c * (d * h - e * g) < 0:
        raise ValueError("rotation part is a reflection (determinant -1)")
    return matrix


class TSRSpec(Strict):
    """A Task Space Region in the dict form of the TSR library (`manipindex`, `bodyandlink` accepted as there).

    Bw rows: x, y, z (metres), roll, pitch, yaw (radians); columns: min, max.
    """

    name: str = ""
    T0_w: Matrix4
    Tw_e: Matrix4
    Bw: Annotated[list[Bound], Field(min_length=6, max_length=6)]
    manipindex: int = -1
    bodyandlink: str = "NULL"

    @field_validator("T0_w", "Tw_e")
    @classmethod
    def _rigid(cls, value: list[list[float]]) -> list[list[float]]:
        return check_rigid(value)

    @field_validator("Bw")
    @classmethod
    def _bounds(cls, value: list[list[float]]) -> list[list[float]]:
        names = ("x", "y", "z", "roll", "pitch", "yaw")
        for row, (low, high) in zip(names, value, strict=True):
            if low > high:
                raise ValueError(f"row {row}: min {low} is above max {high}")
        for row, (low, high) in zip(names[3:], value[3:], strict=True):
            if high - low > 2 * math.pi + 1e-9:
                raise ValueError(f"row {row}: [{low}, {high}] spans more than a full turn")
        return value


class Cylinder(Strict):
    """A cylinder of the object's geometry, its axis along z of `pose` (in the object frame), centred there."""

    type: Literal["cylinder"] = "cylinder"
    name: str = ""
    radius: Annotated[float, Field(gt=0, allow_inf_nan=False)]
    height: Annotated[float, Field(gt=0, allow_inf_nan=False)]
    pose: Pose


class Box(Strict):
    """A box of the object's geometry, centred at `pose` (in the object frame)."""

    type: Literal["box"] = "box"
    name: str = ""
    size: Vector3
    pose: Pose

    @field_validator("size")
    @classmethod
    def _positive(cls, value: Vector3) -> Vector3:
        if min(value.x, value.y, value.z) <= 0:
            raise ValueError("box sides must be positive")
        return value


Shape = Annotated[Cylinder | Box, Field(discriminator="type")]


class Goal(Strict):
    """A named goal: the pose `world_T_object` where the person puts the object."""

    name: Annotated[str, Field(min_length=1)]
    description: str = ""
    pose: Pose


class ObjectSpec(Strict):
    """An object to hand over: geometry, the grasps a person and the PR2 can take, and named goals.

    `human_grasps` are TSRs of the palm frame (origin at the centre of the grip, z out of the palm, x along the
    fingers) in the object frame; `robot_grasps` of `r_gripper_tool_frame` (x approach, y closing direction).
    The object frame is at the centre of the base, z along the axis of symmetry.
    """

    name: Annotated[str, Field(min_length=1, pattern=r"^[a-z0-9_\-]+$")]
    description: str = ""
    shapes: Annotated[list[Shape], Field(min_length=1)]
    human_grasps: Annotated[list[TSRSpec], Field(min_length=1)]
    robot_grasps: Annotated[list[TSRSpec], Field(min_length=1)]
    goals: list[Goal] = []
    user_study_goals: list[Goal] = []

    @model_validator(mode="after")
    def _unique_names(self) -> ObjectSpec:
        for field in ("human_grasps", "robot_grasps"):
            names = [tsr.name for tsr in getattr(self, field)]
            if "" in names:
                raise ValueError(f"{field}: every TSR needs a name")
            if len(set(names)) != len(names):
                raise ValueError(f"{field}: TSR names must be unique, got {names}")
        goals = [goal.name for goal in [*self.goals, *self.user_study_goals]]
        if len(set(goals)) != len(goals):
            raise ValueError(f"goal names must be unique, got {goals}")
        return self


# ---------------------------------------------------------------------------------------------------------------
# Planning requests

Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Joints7 = Annotated[list[FiniteFloat], Field(min_length=7, max_length=7)]


class PersonSpec(Strict):
    """The person: stature (m), arm, and where they stand in `world` (heading in radians from +x)."""

    stature: Annotated[float, Field(ge=0.5, le=2.5, allow_inf_nan=False)] = 1.75
    side: Literal["right", "left"] = "right"
    x: FiniteFloat = 0.0
    y: FiniteFloat = 0.0
    heading: FiniteFloat = 0.0


class RobotSpec(Strict):
    """The PR2's base in `world` (default across from the person, facing them) and its torso lift (m)."""

    x: FiniteFloat = 1.0
    y: FiniteFloat = 0.0
    heading: FiniteFloat = math.pi
    torso: Annotated[float, Field(ge=0.0, le=0.33, allow_inf_nan=False)] = 0.2


class RegionSpec(Strict):
    """Handover poses: points per axis (x forward, y left, z up) of the box in front of the person, times a
    super-Fibonacci grid of `orientations` object orientations."""

    counts: tuple[
        Annotated[int, Field(ge=1, le=50)], Annotated[int, Field(ge=1, le=50)], Annotated[int, Field(ge=1, le=50)]
    ] = (3, 3, 3)
    orientations: Annotated[int, Field(ge=1, le=4096)] = 32


class Resolution(Strict):
    """Largest grid spacing over a TSR's bounds: metres for x y z, radians for roll pitch yaw."""

    metres: Positive = 0.02
    radians: Positive = math.pi / 8


class WeightedDistanceCost(Strict):
    """`sqrt(sum w (q - q*)^2)`; `rest` (radians) and `weights` default to the person's arm model."""

    type: Literal["weighted_distance"] = "weighted_distance"
    rest: Joints7 | None = None
    weights: Annotated[list[NonNegative], Field(min_length=7, max_length=7)] | None = None


class RulaCost(Strict):
    """A RULA-style joint-angle score (see `service.costs.RulaScore`)."""

    type: Literal["rula"] = "rula"


CostSpec = Annotated[WeightedDistanceCost | RulaCost, Field(discriminator="type")]


class CostThresholds(Strict):
    """Costs below `great` are great choices, from `great` to `bad` OK, above `bad` bad (the paper's Fig. 2)."""

    great: NonNegative = 0.6
    bad: NonNegative = 1.2

    @model_validator(mode="after")
    def _ordered(self) -> CostThresholds:
        if self.great > self.bad:
            raise ValueError(f"great ({self.great}) must not exceed bad ({self.bad})")
        return self


class ProblemSpec(Strict):
    """What every request carries: the object (a built-in name or a full spec), goals (built-in goal names of
    that object or `world_T_object` poses; none, one or several alternatives), the person's model and the
    discretisation."""

    object: Annotated[str, Field(min_length=1)] | ObjectSpec
    goals: list[Annotated[str, Field(min_length=1)] | Pose] = []
    rationality: Annotated[float, Field(ge=0, le=1000, allow_inf_nan=False)] = 10.0
    regrasp_penalty: NonNegative = 3.0
    cost: CostSpec = WeightedDistanceCost()
    person: PersonSpec = PersonSpec()
    robot: RobotSpec = RobotSpec()
    human_resolution: Resolution = Resolution()
    robot_resolution: Resolution = Resolution()
    swivel_samples: Annotated[int, Field(ge=1, le=256)] = 16
    clearance: NonNegative = 0.01
    thresholds: CostThresholds = CostThresholds()
    seed: int = 0


class PlanRequest(ProblemSpec):
    """Rank every candidate (robot grasp x handover pose) by `metric` and return the `top_k` the PR2 reaches."""

    metric: Literal["expected", "average", "feasibility"] = "expected"
    region: RegionSpec = RegionSpec()
    top_k: Annotated[int, Field(ge=1, le=100)] = 5


class EvaluateRequest(ProblemSpec):
    """Evaluate one candidate in full: the object at `world_T_object`, held by the PR2 at `object_T_tool`."""

    world_T_object: Pose
    object_T_tool: Pose


# ---------------------------------------------------------------------------------------------------------------
# Planning results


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
    object_T_tool: Pose
    world_T_object: Pose
    world_T_tool: Pose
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


# ---------------------------------------------------------------------------------------------------------------
# Service


class ErrorDetail(Strict):
    """One problem with a request: `loc` is the JSON path of the offending field, first the part of the request
    (`body`, `query`, `path`); `type` a short machine-readable kind (pydantic's, or the service's own)."""

    loc: list[str | int]
    msg: str
    type: str


class ErrorBody(Strict):
    """The body of every error response of the HTTP service."""

    detail: list[ErrorDetail]


class ObjectSummary(Strict):
    """A built-in object: its name, description and the names of its goals (both lists)."""

    name: str
    description: str
    goals: list[str]


class HealthStatus(Strict):
    """The service is up; `running` and `waiting` count computations on and queued for its `workers`."""

    status: Literal["ok"] = "ok"
    version: str
    workers: int
    running: int
    waiting: int
