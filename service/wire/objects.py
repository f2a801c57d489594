"""Objects to hand over on the wire: geometry, human and robot grasp TSRs, named goals (the object files' schema)."""

from __future__ import annotations

from typing import List, Literal, Union

from pydantic import Field, field_validator, model_validator
from typing_extensions import Annotated

from service.wire.geometry import Pose, Strict, TSRSpec, Vector3

OBJECT_EXTENT_M = 2.0  # the largest dimension of a shape of an object one hands over, metres
Extent = Annotated[float, Field(gt=0, le=OBJECT_EXTENT_M, allow_inf_nan=False)]
Name = Annotated[str, Field(min_length=1, max_length=128)]
Description = Annotated[str, Field(max_length=2000)]


class Cylinder(Strict):
    """A cylinder of the object's geometry, its axis along z of `pose` (in the object frame), centred there."""

    type: Annotated[Literal["cylinder"], Field(description="The kind of shape.")] = "cylinder"
    name: Annotated[str, Field(max_length=128, description="The shape's name, if any.")] = ""
    radius: Annotated[Extent, Field(description="Radius, metres (at most 2).")]
    height: Annotated[Extent, Field(description="Height along the axis, metres (at most 2).")]
    pose: Annotated[Pose, Field(description="The cylinder's centre and axis (z) in the object frame.")]


class Box(Strict):
    """A box of the object's geometry, centred at `pose` (in the object frame)."""

    type: Annotated[Literal["box"], Field(description="The kind of shape.")] = "box"
    name: Annotated[str, Field(max_length=128, description="The shape's name, if any.")] = ""
    size: Annotated[Vector3, Field(description="Side lengths along x, y, z of `pose`, metres (0 to 2).")]
    pose: Annotated[Pose, Field(description="The box's centre and axes in the object frame.")]

    @field_validator("size")
    @classmethod
    def _positive(cls, value: Vector3) -> Vector3:
        if min(value.x, value.y, value.z) <= 0:
            raise ValueError("box sides must be positive")
        if max(value.x, value.y, value.z) > OBJECT_EXTENT_M:
            raise ValueError(f"box sides must be at most {OBJECT_EXTENT_M} m")
        return value


Shape = Annotated[Union[Cylinder, Box], Field(discriminator="type")]


class Goal(Strict):
    """A named goal: the pose `world_T_object` where the person puts the object."""

    name: Annotated[Name, Field(description="The goal's name, unique within the object.")]
    description: Annotated[Description, Field(description="What the goal is, for people.")] = ""
    pose: Annotated[Pose, Field(description="`world_T_object` at the goal.")]


class ObjectSpec(Strict):
    """An object to hand over: geometry, the grasps a person and the PR2 can take, and named goals.

    `human_grasps` are TSRs of the palm frame (origin at the centre of the grip, z out of the palm, x along the
    fingers) in the object frame; `robot_grasps` of `r_gripper_tool_frame` (x approach, y closing direction).
    The object frame is at the centre of the base, z along the axis of symmetry.
    """

    name: Annotated[
        str, Field(min_length=1, max_length=64, pattern=r"^[a-z0-9_\-]+$", description="The object's name.")
    ]
    description: Annotated[Description, Field(description="What the object is, for people.")] = ""
    shapes: Annotated[List[Shape], Field(min_length=1, max_length=64, description="The object's geometry.")]
    human_grasps: Annotated[
        List[TSRSpec], Field(min_length=1, max_length=256, description="TSRs of the person's palm frame.")
    ]
    robot_grasps: Annotated[
        List[TSRSpec], Field(min_length=1, max_length=256, description="TSRs of the PR2's r_gripper_tool_frame.")
    ]
    goals: Annotated[List[Goal], Field(max_length=1000, description="Named goals.")] = Field(default_factory=list)
    user_study_goals: Annotated[List[Goal], Field(max_length=1000, description="The user study's goals.")] = Field(
        default_factory=list
    )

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


class ObjectSummary(Strict):
    """A built-in object: its name, description and the names of its goals (both lists)."""

    name: Annotated[str, Field(description="The object's name.")]
    description: Annotated[str, Field(description="What the object is.")]
    goals: Annotated[List[str], Field(description="Its goals' names.")]
