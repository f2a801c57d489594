"""The URDFs of the planner's models, as every adapter serves them: the person's arm and the PR2's right arm."""

from __future__ import annotations

from service.runtime.problems import person, robot
from service.wire import PersonSpec, RobotSpec


def human_urdf(spec: PersonSpec) -> str:
    """The URDF of the arm of the person `spec` describes."""
    return person(spec).arm.urdf


def pr2_urdf(spec: RobotSpec) -> str:
    """The URDF of the PR2's right arm at the torso lift `spec` describes."""
    return robot(spec).arm.urdf
