"""The wire schema: one set of pydantic models for object files, HTTP, zenoh, the CLI and the Python clients.

Pure Python (pydantic only; no torch, no numpy), so that clients import it without the planner's dependencies.
Poses have the shape of `geometry_msgs/Pose`; transforms inside TSRs are 4x4 row-major matrices, as in the TSR
library. Every model refuses unknown fields. Every default and bound of a request is declared here, once.
"""

from service.wire.geometry import FiniteFloat, PlannedPose, PlannedPosition, Pose, Quaternion, Strict, TSRSpec, Vector3
from service.wire.objects import Box, Cylinder, Goal, ObjectSpec, ObjectSummary, Shape
from service.wire.requests import (
    CostSpec,
    CostThresholds,
    EvaluateRequest,
    Metric,
    PersonSpec,
    PlanRequest,
    ProblemSpec,
    RegionSpec,
    Resolution,
    RobotSpec,
    RulaCost,
    Side,
    WeightedDistanceCost,
)
from service.wire.responses import (
    Capsule,
    Configuration,
    CostHistogram,
    ErrorBody,
    ErrorDetail,
    EvaluateResponse,
    GraspChoice,
    HealthStatus,
    LinkPair,
    Plan,
    PlanResponse,
    Scores,
)

__all__ = [
    "Box",
    "Capsule",
    "Configuration",
    "CostHistogram",
    "CostSpec",
    "CostThresholds",
    "Cylinder",
    "ErrorBody",
    "ErrorDetail",
    "EvaluateRequest",
    "EvaluateResponse",
    "FiniteFloat",
    "Goal",
    "GraspChoice",
    "HealthStatus",
    "LinkPair",
    "Metric",
    "ObjectSpec",
    "ObjectSummary",
    "PersonSpec",
    "Plan",
    "PlanRequest",
    "PlanResponse",
    "PlannedPose",
    "PlannedPosition",
    "Pose",
    "ProblemSpec",
    "Quaternion",
    "RegionSpec",
    "Resolution",
    "RobotSpec",
    "RulaCost",
    "Scores",
    "Shape",
    "Side",
    "Strict",
    "TSRSpec",
    "Vector3",
    "WeightedDistanceCost",
]
