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
