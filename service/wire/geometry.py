"""Poses, rigid transforms and Task Space Regions on the wire (`geometry_msgs/Pose` shapes, the TSR library's
dict form). Every model refuses unknown fields, so a misspelt key is an error that names it."""

from __future__ import annotations

import math
from typing import List

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator
from typing_extensions import Annotated

RIGID_TOLERANCE = 1e-6
UNIT_QUATERNION_TOLERANCE = 1e-3
# The workspace: every position, translation and TSR bound on the wire lies within this many metres of its frame's
# origin (a room around the person and the robot; objects and grasps are centimetres in their own frames). Bounded
# so that no finite number overflows downstream (squares, grid counts, IK).
WORKSPACE_M = 10.0
FULL_TURN = 2 * math.pi

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Coordinate = Annotated[float, Field(ge=-WORKSPACE_M, le=WORKSPACE_M, allow_inf_nan=False)]
Metres = Annotated[FiniteFloat, Field(description="Metres.")]
Angle = Annotated[float, Field(ge=-FULL_TURN, le=FULL_TURN, allow_inf_nan=False)]
QuaternionPart = Annotated[
    float,
    Field(
        ge=-1 - UNIT_QUATERNION_TOLERANCE,
        le=1 + UNIT_QUATERNION_TOLERANCE,
        allow_inf_nan=False,
        description="A component of the unit quaternion.",
    ),
]
Row4 = Annotated[List[Coordinate], Field(min_length=4, max_length=4)]
Matrix4 = Annotated[List[Row4], Field(min_length=4, max_length=4)]
Bound = Annotated[List[Coordinate], Field(min_length=2, max_length=2)]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Vector3(Strict):
    """A position or size, metres (within 10 m of the frame's origin)."""

    model_config = ConfigDict(from_attributes=True)  # a `PlannedPosition` is read and checked, as in `Pose`

    x: Annotated[Coordinate, Field(description="Metres, within 10.")]
    y: Annotated[Coordinate, Field(description="Metres, within 10.")]
    z: Annotated[Coordinate, Field(description="Metres, within 10.")]


class Quaternion(Strict):
    """A unit quaternion {x, y, z, w}; a norm off by more than 1e-3 is refused, not normalised."""

    x: QuaternionPart
    y: QuaternionPart
    z: QuaternionPart
    w: QuaternionPart

    @model_validator(mode="after")
    def _unit(self) -> Quaternion:
        norm = math.sqrt(self.x**2 + self.y**2 + self.z**2 + self.w**2)
        if abs(norm - 1.0) > UNIT_QUATERNION_TOLERANCE:
            raise ValueError(f"quaternion norm is {norm:.6g}, expected 1 (within {UNIT_QUATERNION_TOLERANCE})")
        return self


class Pose(Strict):
    """`geometry_msgs/Pose`: the pose of a frame in a parent frame, within the workspace. A `PlannedPose` of an
    answer is taken too (its fields are read and checked), so that a plan's poses go back into a request."""

    model_config = ConfigDict(from_attributes=True)

    position: Annotated[Vector3, Field(description="The frame's origin in the parent frame, metres.")]
    orientation: Annotated[Quaternion, Field(description="The frame's orientation, a unit quaternion.")] = Quaternion(
        x=0.0, y=0.0, z=0.0, w=1.0
    )


class PlannedPosition(Strict):
    """A position the planner computed, metres: finite, not bounded to the workspace."""

    x: Metres
    y: Metres
    z: Metres


class PlannedPose(Strict):
    """`geometry_msgs/Pose` of an answer: the planner's poses are finite, not bounded to the workspace (a
    handover in front of a person at its edge, the PR2's gripper on an object there, lie beyond it)."""

    position: Annotated[PlannedPosition, Field(description="The frame's origin in the parent frame, metres.")]
    orientation: Annotated[Quaternion, Field(description="The frame's orientation, a unit quaternion.")]


def check_rigid(matrix: List[List[float]]) -> List[List[float]]:
    """Refuse a 4x4 matrix that is not a rigid transform (orthonormal rotation, det +1, last row 0 0 0 1)."""
    if any(abs(a - b) > RIGID_TOLERANCE for a, b in zip(matrix[3], (0.0, 0.0, 0.0, 1.0))):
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

    name: Annotated[str, Field(max_length=128, description="The grasp's name, unique within its list.")] = ""
    T0_w: Annotated[Matrix4, Field(description="The TSR frame in the object frame, a 4x4 rigid transform (m).")]
    Tw_e: Annotated[Matrix4, Field(description="The grasp frame in the TSR frame at zero offset (4x4, m).")]
    Bw: Annotated[
        List[Bound],
        Field(
            min_length=6,
            max_length=6,
            description="Bounds [min, max] of x, y, z (metres, within 10 m) and roll, pitch, yaw (radians, "
            "within [-2 pi, 2 pi], spanning at most a full turn).",
        ),
    ]
    manipindex: Annotated[int, Field(ge=-1, le=1024, description="The TSR library's manipulator index.")] = -1
    bodyandlink: Annotated[str, Field(max_length=256, description="The TSR library's body and link.")] = "NULL"

    @field_validator("T0_w", "Tw_e")
    @classmethod
    def _rigid(cls, value: List[List[float]]) -> List[List[float]]:
        return check_rigid(value)

    @field_validator("Bw")
    @classmethod
    def _bounds(cls, value: List[List[float]]) -> List[List[float]]:
        names = ("x", "y", "z", "roll", "pitch", "yaw")
        for row, (low, high) in zip(names, value):
            if low > high:
                raise ValueError(f"row {row}: min {low} is above max {high}")
        for row, (low, high) in zip(names[3:], value[3:]):
            if min(low, high) < -FULL_TURN or max(low, high) > FULL_TURN:
                raise ValueError(f"row {row}: [{low}, {high}] leaves [-2 pi, 2 pi] radians")
            if high - low > FULL_TURN + 1e-9:
                raise ValueError(f"row {row}: [{low}, {high}] spans more than a full turn")
        return value
