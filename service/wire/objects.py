"""Objects to hand over on the wire: geometry, human and robot grasp TSRs, named goals (the object files' schema)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from service.wire.geometry import Pose, Strict, TSRSpec, Vector3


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
    goals: list[Goal] = Field(default_factory=list)
    user_study_goals: list[Goal] = Field(default_factory=list)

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

    name: str
    description: str
    goals: list[str]
