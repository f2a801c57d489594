"""The built-in objects' goals are within the default person's reach with some human grasp."""

import math

import pytest

from kinematics.se3 import invert
from service.core.grasps import discretise
from service.runtime.catalog import builtin_names, builtin_object
from service.runtime.poses import pose_to_matrix
from service.runtime.problems import builtin_handover_object, person
from service.wire import PersonSpec

RESOLUTION = (0.02, math.pi / 8)


@pytest.mark.parametrize("name", builtin_names())
def test_every_goal_is_reachable_by_the_default_person_with_some_human_grasp(name):
    spec, who = builtin_object(name), person(PersonSpec())
    grasps = discretise(builtin_handover_object(name).human_tsrs, RESOLUTION)
    shoulder_T_world = invert(who.world_T_shoulder)
    for goal in [*spec.goals, *spec.user_study_goals]:
        shoulder_T_palm = shoulder_T_world @ pose_to_matrix(goal.pose) @ grasps.object_T_grasp
        assert who.arm.inverse(shoulder_T_palm).valid.any(), f"{name}: goal {goal.name} is out of reach"
