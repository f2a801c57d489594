"""Planning requests: the problem every request carries, plan and evaluate requests. Every default and bound of
the service is declared here, once; the core, the CLI and the studies take theirs from these models."""

from __future__ import annotations

import math
from typing import List, Literal, Optional, Tuple, Union

from pydantic import ConfigDict, Field, model_validator
from typing_extensions import Annotated

from service.wire.geometry import Angle, Coordinate, Pose, Strict
from service.wire.objects import ObjectSpec

MAX_COST = 1000.0  # cost parameters (weights, penalties, thresholds) stay below this: no cost overflows
MAX_SEED = 2**64 - 1  # a seed is a 64-bit unsigned integer
Joints7 = Annotated[List[Angle], Field(min_length=7, max_length=7)]
CostValue = Annotated[float, Field(ge=0, le=MAX_COST, allow_inf_nan=False)]
Metric = Literal["expected", "average", "average_pooled", "feasibility"]
Side = Literal["right", "left"]
AxisCount = Annotated[int, Field(ge=1, le=50)]


class PersonSpec(Strict):
    """The person: stature (m), arm, and where they stand in `world` (heading in radians from +x)."""

    stature: Annotated[
        float, Field(ge=0.5, le=2.5, allow_inf_nan=False, description="The person's stature, metres.")
    ] = 1.75
    side: Annotated[Side, Field(description="The arm the person takes the object with.")] = "right"
    x: Annotated[Coordinate, Field(description="Where the person stands in `world`: x, metres.")] = 0.0
    y: Annotated[Coordinate, Field(description="Where the person stands in `world`: y, metres.")] = 0.0
    heading: Annotated[Angle, Field(description="The way the person faces, radians from +x of `world`.")] = 0.0


class RobotSpec(Strict):
    """The PR2's base in `world` (default across from the person, facing them) and its torso lift (m)."""

    x: Annotated[Coordinate, Field(description="The PR2's base in `world`: x, metres.")] = 1.0
    y: Annotated[Coordinate, Field(description="The PR2's base in `world`: y, metres.")] = 0.0
    heading: Annotated[Angle, Field(description="The way the PR2 faces, radians from +x of `world`.")] = math.pi
    torso: Annotated[float, Field(ge=0.0, le=0.33, allow_inf_nan=False, description="PR2 torso lift, metres.")] = 0.2


class RegionSpec(Strict):
    """Handover poses: points per axis (x forward, y left, z up) of the box in front of the person, times a
    super-Fibonacci grid of `orientations` object orientations."""

    counts: Annotated[
        Tuple[AxisCount, AxisCount, AxisCount], Field(description="Handover positions per axis (x, y, z).")
    ] = (3, 3, 3)
    orientations: Annotated[int, Field(ge=1, le=4096, description="Handover orientations per position.")] = 32


class Resolution(Strict):
    """Largest grid spacing over a TSR's bounds: metres for x y z, radians for roll pitch yaw (the defaults are the
    robot's grid; `HUMAN_RESOLUTION` is the person's)."""

    metres: Annotated[
        float, Field(ge=1e-3, le=10.0, allow_inf_nan=False, description="Grid spacing of x, y, z, metres.")
    ] = 0.02
    radians: Annotated[
        float,
        Field(ge=1e-3, le=2 * math.pi, allow_inf_nan=False, description="Grid spacing of roll, pitch, yaw, radians."),
    ] = math.pi / 8


# The person's grasp grid: 4 cm, pi/8. On the five requests of docs/planning.md's grid table it plans as well as
# 2 cm (each best plan the best any grid found, on a 1 cm / pi/16 reference grid; its expected cost's error within
# 0.3 points of 2 cm's) with 22-31 % fewer grasps; a translation range of up to 4 cm is sampled at its two ends.
HUMAN_RESOLUTION = Resolution(metres=0.04)


class WeightedDistanceCost(Strict):
    """`sqrt(sum w (q - q*)^2)`; `rest` (radians) and `weights` default to the person's arm model."""

    type: Annotated[Literal["weighted_distance"], Field(description="The kind of cost.")] = "weighted_distance"
    rest: Annotated[
        Optional[Joints7], Field(description="The rest configuration q*, 7 joint angles in radians (within 2 pi).")
    ] = None
    weights: Annotated[
        Optional[Annotated[List[CostValue], Field(min_length=7, max_length=7)]],
        Field(description="The joints' weights w, 7 numbers from 0 to 1000, per radian squared."),
    ] = None


class RulaCost(Strict):
    """A RULA-style joint-angle score (see `service.core.costs.RulaScore`)."""

    type: Annotated[Literal["rula"], Field(description="The kind of cost.")] = "rula"


CostSpec = Annotated[Union[WeightedDistanceCost, RulaCost], Field(discriminator="type")]


class CostThresholds(Strict):
    """Costs below `great` are great choices, from `great` to `bad` OK, above `bad` bad (the paper's Fig. 2)."""

    # 0.6 and 1.2 weighted radians, in the paper's cost units (service.core.costs)
    great: Annotated[CostValue, Field(description="Costs below this are great choices.")] = 4.1
    bad: Annotated[CostValue, Field(description="Costs above this are bad choices.")] = 8.2

    @model_validator(mode="after")
    def _ordered(self) -> CostThresholds:
        if self.great > self.bad:
            raise ValueError(f"great ({self.great}) must not exceed bad ({self.bad})")
        return self


class ProblemSpec(Strict):
    """What every request carries: the object (a built-in name or a full spec), goals (built-in goal names of
    that object or `world_T_object` poses; none, one or several alternatives), the person's model and the
    discretisation."""

    object: Annotated[
        Union[Annotated[str, Field(min_length=1, max_length=64)], ObjectSpec],
        Field(description="A built-in object's name (GET /v1/objects), or a whole object."),
    ]
    goals: Annotated[
        List[Union[Annotated[str, Field(min_length=1, max_length=128)], Pose]],
        Field(description="Goals of the object, alternatives: goal names of the object or `world_T_object` poses."),
    ] = Field(default_factory=list)
    rationality: Annotated[
        float, Field(ge=0, le=1000, allow_inf_nan=False, description="The choice model's lambda.")
    ] = 10.0
    regrasp_penalty: Annotated[  # 3 weighted radians, in the paper's cost units (service.core.costs)
        CostValue, Field(description="The cost of regrasping at the goal when no goal configuration is free.")
    ] = 20.6
    transfer_weight: Annotated[
        CostValue,
        Field(
            description="Weight of the cost of the arm's motion from the handover to the goal in the expected cost "
            "(0: off; above 0 a regrasp costs the best grasp's goal cost plus the penalty; docs/personalization.md)."
        ),
    ] = 0.0
    cost: Annotated[CostSpec, Field(description="The person's ergonomic cost of an arm configuration.")] = (
        WeightedDistanceCost()
    )
    person: Annotated[PersonSpec, Field(description="The person's model and place.")] = PersonSpec()
    robot: Annotated[RobotSpec, Field(description="The PR2's place and torso lift.")] = RobotSpec()
    human_resolution: Annotated[Resolution, Field(description="Human grasp grid spacing.")] = HUMAN_RESOLUTION
    robot_resolution: Annotated[Resolution, Field(description="Robot grasp grid spacing.")] = Resolution()
    swivel_samples: Annotated[int, Field(ge=1, le=256, description="Swivel samples of the human IK.")] = 16
    clearance: Annotated[
        float,
        Field(ge=0, le=0.5, allow_inf_nan=False, description="Least gap between the hand and the gripper, metres."),
    ] = 0.01
    body_clearance: Annotated[
        Optional[float],
        Field(
            ge=0,
            le=0.5,
            allow_inf_nan=False,
            description="Least gap between the PR2 and the person's body and arm (capsule models), metres; null "
            "checks neither.",
        ),
    ] = 0.03
    thresholds: Annotated[CostThresholds, Field(description="The great / OK / bad cost regions.")] = CostThresholds()
    seed: Annotated[
        int,
        Field(
            ge=0,
            le=MAX_SEED,
            description="Seed of random draws made for a request (the user study's people), 64-bit unsigned; a "
            "plan itself draws nothing.",
        ),
    ] = 0


class PlanRequest(ProblemSpec):
    """Rank every candidate (robot grasp x handover pose) by `metric` and return the `top_k` the PR2 reaches."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {"object": "mug", "goals": ["shelf_right_upright"]},
                {"object": "mug", "goals": ["shelf_right_upright"], "metric": "average", "top_k": 1},
            ]
        }
    )

    metric: Annotated[Metric, Field(description="What to rank the candidates by.")] = "expected"
    region: Annotated[RegionSpec, Field(description="The handover poses searched.")] = RegionSpec()
    top_k: Annotated[int, Field(ge=1, le=100, description="Plans to return.")] = 5


class EvaluateRequest(ProblemSpec):
    """Evaluate one candidate in full: the object at `world_T_object`, held by the PR2 at `object_T_tool`."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {  # a candidate of the first example plan request
                    "object": "mug",
                    "goals": ["shelf_right_upright"],
                    "world_T_object": {
                        "position": {"x": 0.4025, "y": -0.42, "z": 1.085},
                        "orientation": {"x": 0.0805, "y": 0.201, "z": -0.1346, "w": 0.967},
                    },
                    "object_T_tool": {
                        "position": {"x": 0.063, "y": 0.0, "z": 0.065},
                        "orientation": {"x": -0.1494, "y": 0.9888, "z": 0.0, "w": 0.0},
                    },
                }
            ]
        }
    )

    world_T_object: Annotated[Pose, Field(description="The object at the handover, in `world`.")]
    object_T_tool: Annotated[Pose, Field(description="The PR2's r_gripper_tool_frame in the object frame.")]
