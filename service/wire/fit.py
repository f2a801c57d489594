"""Fitting a person's choice model to the handovers they took: the request (observed handovers, the prior), the
answer (lambda, w and q* with standard errors), and the model a plan request takes back (`personalised`)."""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Union

from pydantic import ConfigDict, Field
from typing_extensions import Annotated

from service.wire.geometry import Angle, Pose, Strict
from service.wire.objects import ObjectSpec
from service.wire.requests import HUMAN_RESOLUTION, MAX_COST, PersonSpec, PlanRequest, ProblemSpec, Resolution

MAX_OBSERVATIONS = 200
Spread = Annotated[float, Field(gt=0, le=10, allow_inf_nan=False)]
PositiveCost = Annotated[float, Field(ge=1e-3, le=MAX_COST, allow_inf_nan=False)]


class ObservedHandover(Strict):
    """One handover the person took: what the robot offered (the object at `world_T_object`, held at
    `object_T_tool`, the person placed as `person`) and what the person did (the grasp TSR they took and, where a
    tracker gave them, their arm's joint angles)."""

    object: Annotated[
        Union[Annotated[str, Field(min_length=1, max_length=64)], ObjectSpec],
        Field(description="A built-in object's name (GET /v1/objects), or a whole object."),
    ]
    world_T_object: Annotated[Pose, Field(description="The object at the handover, in `world`.")]
    object_T_tool: Annotated[Pose, Field(description="The PR2's r_gripper_tool_frame in the object frame.")]
    person: Annotated[PersonSpec, Field(description="The person's model and place at this handover.")] = PersonSpec()
    grasp: Annotated[
        str, Field(min_length=1, max_length=128, description="The name of the human grasp TSR the person took.")
    ]
    q: Annotated[
        Optional[Annotated[List[Angle], Field(min_length=7, max_length=7)]],
        Field(description="The person's arm joint angles at the handover, radians, where a tracker gave them."),
    ] = None


class FitPrior(Strict):
    """The prior: the nominal model (null weights or rest: the arm model's) and its spreads; log-normal on lambda
    and on each weight, normal on each rest angle."""

    rationality: Annotated[float, Field(ge=1e-2, le=1000, allow_inf_nan=False, description="The nominal lambda.")] = (
        ProblemSpec.model_fields["rationality"].default
    )
    rationality_sd: Annotated[Spread, Field(description="The prior's standard deviation of log lambda.")] = 1.0
    weights: Annotated[
        Optional[Annotated[List[PositiveCost], Field(min_length=7, max_length=7)]],
        Field(description="The nominal cost weights w, 7 numbers from 0.001 to 1000; null: the arm model's."),
    ] = None
    weights_sd: Annotated[Spread, Field(description="The prior's standard deviation of each log weight.")] = 0.5
    rest: Annotated[
        Optional[Annotated[List[Angle], Field(min_length=7, max_length=7)]],
        Field(description="The nominal rest configuration q*, radians; null: the arm model's."),
    ] = None
    rest_sd: Annotated[Spread, Field(description="The prior's standard deviation of each rest angle, radians.")] = 0.3


class FitRequest(Strict):
    """Fit the person's lambda, cost weights and rest configuration to observed handovers (maximum a posteriori
    under the planner's choice model, the prior the nominal model)."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "observations": [
                        {
                            "object": "mug",
                            "world_T_object": {
                                "position": {"x": 0.4025, "y": -0.42, "z": 1.085},
                                "orientation": {"x": 0.0805, "y": 0.201, "z": -0.1346, "w": 0.967},
                            },
                            "object_T_tool": {
                                "position": {"x": 0.063, "y": 0.0, "z": 0.065},
                                "orientation": {"x": -0.1494, "y": 0.9888, "z": 0.0, "w": 0.0},
                            },
                            "grasp": "side_thumb_up",
                        }
                    ]
                }
            ]
        }
    )

    observations: Annotated[
        List[ObservedHandover], Field(max_length=MAX_OBSERVATIONS, description="The handovers the person took.")
    ]
    prior: Annotated[FitPrior, Field(description="The prior, centred on the nominal model.")] = FitPrior()
    min_observations: Annotated[
        int,
        Field(
            ge=0,
            le=MAX_OBSERVATIONS,
            description="Fewer observations than this give the prior, with a warning.",
        ),
    ] = 1
    human_resolution: Annotated[Resolution, Field(description="Human grasp grid spacing.")] = HUMAN_RESOLUTION
    swivel_samples: Annotated[int, Field(ge=1, le=256, description="Swivel samples of the human IK.")] = 16
    clearance: Annotated[
        float,
        Field(ge=0, le=0.5, allow_inf_nan=False, description="Least gap between the hand and the gripper, metres."),
    ] = 0.01


class PersonModel(Strict):
    """A person's choice model: lambda, the cost weights w and the rest configuration q* (radians)."""

    rationality: Annotated[float, Field(description="The choice model's lambda.")]
    weights: Annotated[List[float], Field(description="The cost weights w, per radian squared, in joint order.")]
    rest: Annotated[List[float], Field(description="The rest configuration q*, radians, in joint order.")]


class FitResponse(Strict):
    """The fitted model (MAP), its standard errors (Laplace: the inverse Hessian of the negative log posterior),
    the log-likelihood and log posterior at the optimum, and the observations used."""

    model: Annotated[PersonModel, Field(description="The fitted model, to send back in plan requests.")]
    standard_errors: Annotated[PersonModel, Field(description="The standard error of each fitted number.")]
    log_likelihood: Annotated[float, Field(description="The observations' log-likelihood under the fitted model.")]
    log_posterior: Annotated[float, Field(description="The log posterior at the optimum, up to a constant.")]
    observations: Annotated[int, Field(description="Observations used.")]
    converged: Annotated[bool, Field(description="Whether the optimiser converged.")]
    warnings: Annotated[List[str], Field(description="What the caller should know about this fit.")]
    timings_s: Annotated[Dict[str, float], Field(description="Seconds per phase, and total.")]


def personalised(request: PlanRequest, model: PersonModel) -> PlanRequest:
    """`request` planned for `model`: its rationality and weighted-distance cost (ValueError for a model outside
    a plan request's bounds)."""
    values: Dict[str, Any] = request.model_dump()
    values["rationality"] = model.rationality
    values["cost"] = {"type": "weighted_distance", "weights": model.weights, "rest": model.rest}
    return PlanRequest.model_validate(values)
