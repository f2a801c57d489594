"""Admission limits: the counted search size is the planner's, and the limits name themselves."""

import pytest

from service.api import plan_size
from service.limits import LimitError, check_limits, search_size
from service.objects import builtin_names, builtin_object
from service.schema import PlanRequest
from service.settings import Settings


@pytest.mark.parametrize("name", builtin_names())
@pytest.mark.parametrize("resolution", [(0.02, 0.3927), (0.05, 1.0), (0.013, 0.21), (1.0, 7.0)])
def test_counted_size_is_plan_size(name, resolution):
    metres, radians = resolution
    request = PlanRequest.model_validate(
        {
            "object": name,
            "goals": builtin_object(name).goal_names()[:2],
            "human_resolution": {"metres": metres, "radians": radians},
            "robot_resolution": {"metres": metres * 1.5, "radians": radians / 2},
            "region": {"counts": [2, 3, 1], "orientations": 5},
        }
    )
    counted = search_size(request, builtin_object(name).spec, request.region)
    assert vars(counted) == plan_size(request)


def test_limits_name_the_limit_the_setting_and_the_numbers():
    request = PlanRequest(object="mug")
    size = search_size(request, builtin_object("mug").spec, request.region)
    check_limits(size, Settings(max_candidates=size.candidates, max_human_ik_targets=size.human_ik_targets))
    with pytest.raises(
        LimitError,
        match=r"52,704 candidates \(864 handover poses x 61 robot grasps\), above .* "
        r"limit of 52,703 \(max_candidates, HANDOVER_MAX_CANDIDATES\)",
    ):
        check_limits(size, Settings(max_candidates=size.candidates - 1))
    with pytest.raises(LimitError, match=r"human IK targets .*limit of 10 \(max_human_ik_targets, HANDOVER_MAX_HUMAN"):
        check_limits(size, Settings(max_human_ik_targets=10))
