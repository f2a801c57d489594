"""Planning requests: the problem every request carries, plan and evaluate requests. Every default and bound of
the service is declared here, once; the core, the CLI and the studies take theirs from these models."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field, model_validator

from service.wire.geometry import FiniteFloat, Pose, Strict
from service.wire.objects import ObjectSpec

Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Joints7 = Annotated[list[FiniteFloat], Field(min_length=7, max_length=7)]
Metric = Literal["expected", "average", "average_pooled", "feasibility"]
Side = Literal["right", "left"]
AxisCount = Annotated[int, Field(ge=1, le=50)]


class PersonSpec(Strict):
    """The person: stature (m), arm, and where they stand in `world` (heading in radians from +x)."""

    stature: Annotated[
        float, Field(ge=0.5, le=2.5, allow_inf_nan=False, description="The person's stature, metres.")
    ] = 1.75
    side: Annotated[Side, Field(description="The arm the person takes the object with.")] = "right"
    x: FiniteFloat = 0.0
    y: FiniteFloat = 0.0
    heading: FiniteFloat = 0.0


class RobotSpec(Strict):
    """The PR2's base in `world` (default across from the person, facing them) and its torso lift (m)."""

    x: FiniteFloat = 1.0
    y: FiniteFloat = 0.0
    heading: FiniteFloat = math.pi
    torso: Annotated[float, Field(ge=0.0, le=0.33, allow_inf_nan=False, description="PR2 torso lift, metres.")] = 0.2


class RegionSpec(Strict):
    """Handover poses: points per axis (x forward, y left, z up) of the box in front of the person, times a
    super-Fibonacci grid of `orientations` object orientations."""

    counts: Annotated[
        tuple[AxisCount, AxisCount, AxisCount], Field(description="Handover positions per axis (x, y, z).")
    ] = (3, 3, 3)
    orientations: Annotated[int, Field(ge=1, le=4096, description="Handover orientations per position.")] = 32


class Resolution(Strict):
    """Largest grid spacing over a TSR's bounds: metres for x y z, radians for roll pitch yaw."""

    metres: Annotated[Positive, Field(description="Grid spacing of x, y, z, metres.")] = 0.02
    radians: Annotated[Positive, Field(description="Grid spacing of roll, pitch, yaw, radians.")] = math.pi / 8


class WeightedDistanceCost(Strict):
    """`sqrt(sum w (q - q*)^2)`; `rest` (radians) and `weights` default to the person's arm model."""

    type: Literal["weighted_distance"] = "weighted_distance"
    rest: Joints7 | None = None
    weights: Annotated[list[NonNegative], Field(min_length=7, max_length=7)] | None = None


class RulaCost(Strict):
    """A RULA-style joint-angle score (see `service.core.costs.RulaScore`)."""

    type: Literal["rula"] = "rula"


CostSpec = Annotated[WeightedDistanceCost | RulaCost, Field(discriminator="type")]


class CostThresholds(Strict):
    """Costs below `great` are great choices, from `great` to `bad` OK, above `bad` bad (the paper's Fig. 2)."""

    great: NonNegative = 4.1  # 0.6 and 1.2 weighted radians, in the paper's cost units (service.core.costs)
    bad: NonNegative = 8.2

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
    goals: list[Annotated[str, Field(min_length=1)] | Pose] = Field(
        default_factory=list, description="Goals of the object, alternatives."
    )
    rationality: Annotated[
        float, Field(ge=0, le=1000, allow_inf_nan=False, description="The choice model's lambda.")
    ] = 10.0
    regrasp_penalty: NonNegative = 20.6  # 3 weighted radians, in the paper's cost units (service.core.costs)
    cost: CostSpec = WeightedDistanceCost()
    person: PersonSpec = PersonSpec()
    robot: RobotSpec = RobotSpec()
    human_resolution: Annotated[Resolution, Field(description="Human grasp grid spacing.")] = Resolution()
    robot_resolution: Annotated[Resolution, Field(description="Robot grasp grid spacing.")] = Resolution()
    swivel_samples: Annotated[int, Field(ge=1, le=256, description="Swivel samples of the human IK.")] = 16
    clearance: NonNegative = 0.01
    thresholds: CostThresholds = CostThresholds()
    seed: Annotated[int, Field(description="Seed of the PR2 IK starts.")] = 0


class PlanRequest(ProblemSpec):
    """Rank every candidate (robot grasp x handover pose) by `metric` and return the `top_k` the PR2 reaches."""

    metric: Annotated[Metric, Field(description="What to rank the candidates by.")] = "expected"
    region: RegionSpec = RegionSpec()
    top_k: Annotated[int, Field(ge=1, le=100, description="Plans to return.")] = 5


class EvaluateRequest(ProblemSpec):
    """Evaluate one candidate in full: the object at `world_T_object`, held by the PR2 at `object_T_tool`."""

    world_T_object: Pose
    object_T_tool: Pose
