"""Objects to hand over: loaded from YAML or JSON files in the wire schema; the built-in ones are such files."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path

import torch
import yaml
from pydantic import ValidationError
from pytorch_kinematics.transforms import matrix_to_quaternion, quaternion_to_matrix

from kinematics.se3 import make_transform
from kinematics.tsr import TSR
from service.schema import Goal, ObjectSpec, Pose, Quaternion, TSRSpec, Vector3

BUILTIN_DIR = Path(__file__).parent / "objects"


def pose_to_matrix(pose: Pose, dtype: torch.dtype = torch.float64) -> torch.Tensor:
    """A wire `Pose` -> 4x4 transform."""
    q = pose.orientation
    rotation = quaternion_to_matrix(torch.tensor([q.w, q.x, q.y, q.z], dtype=torch.float64))
    position = torch.tensor([pose.position.x, pose.position.y, pose.position.z], dtype=torch.float64)
    return make_transform(rotation, position).to(dtype)


def matrix_to_pose(T: torch.Tensor) -> Pose:
    """A 4x4 transform -> wire `Pose` (quaternion with w >= 0)."""
    w, x, y, z = matrix_to_quaternion(T[:3, :3].double()).tolist()
    if w < 0:
        w, x, y, z = -w, -x, -y, -z
    p = T[:3, 3].tolist()
    return Pose(position=Vector3(x=p[0], y=p[1], z=p[2]), orientation=Quaternion(x=x, y=y, z=z, w=w))


def tsr_from_spec(spec: TSRSpec) -> TSR:
    return TSR(spec.T0_w, spec.Tw_e, spec.Bw, name=spec.name)


@dataclass(frozen=True)
class HandoverObject:
    """An object spec with its TSRs and goal poses as tensors."""

    spec: ObjectSpec
    human_tsrs: tuple[TSR, ...]
    robot_tsrs: tuple[TSR, ...]

    @classmethod
    def from_spec(cls, spec: ObjectSpec) -> HandoverObject:
        return cls(
            spec=spec,
            human_tsrs=tuple(tsr_from_spec(t) for t in spec.human_grasps),
            robot_tsrs=tuple(tsr_from_spec(t) for t in spec.robot_grasps),
        )

    @property
    def name(self) -> str:
        return self.spec.name

    def goal_names(self, user_study: bool = False) -> list[str]:
        return [goal.name for goal in (self.spec.user_study_goals if user_study else self.spec.goals)]

    def goal(self, name: str) -> torch.Tensor:
        """`world_T_object` of a named goal (of either list); KeyError naming the known goals if unknown."""
        goals: dict[str, Goal] = {g.name: g for g in [*self.spec.goals, *self.spec.user_study_goals]}
        if name not in goals:
            raise KeyError(f"object {self.name!r} has no goal {name!r}; known goals: {sorted(goals)}")
        return pose_to_matrix(goals[name].pose)


def parse_object(text: str, source: str = "<object>") -> ObjectSpec:
    """Validate the text of an object file (YAML, of which JSON is a subset) against the schema."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ValueError(f"{source}: not valid YAML or JSON: {error}") from error
    try:
        return ObjectSpec.model_validate(data)
    except ValidationError as error:
        raise ValueError(f"{source}: {error}") from error


def load_object(path: str | Path) -> HandoverObject:
    """Load an object file (`.yaml`, `.yml` or `.json`)."""
    path = Path(path)
    return HandoverObject.from_spec(parse_object(path.read_text(), str(path)))


def builtin_names() -> list[str]:
    return sorted(p.stem for p in BUILTIN_DIR.glob("*.yaml"))


@cache
def builtin_object(name: str) -> HandoverObject:
    """A built-in object by name; KeyError naming the built-in objects if unknown."""
    if name not in builtin_names():
        raise KeyError(f"unknown object {name!r}; built-in objects: {builtin_names()}")
    return load_object(BUILTIN_DIR / f"{name}.yaml")
