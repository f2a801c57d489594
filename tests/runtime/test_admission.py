"""Admission limits: the counted search size is the size of the search the planner builds, and the limits name
themselves."""

import pytest

from service.core.planner import discretise_grasps
from service.runtime.admission import check_limits, search_size
from service.runtime.catalog import builtin_names, builtin_object
from service.runtime.errors import LimitError
from service.runtime.problems import build_problem, region
from service.runtime.settings import LimitSettings
from service.wire import PlanRequest


@pytest.mark.parametrize("name", builtin_names())
@pytest.mark.parametrize("resolution", [(0.02, 0.3927), (0.05, 1.0), (0.013, 0.21), (1.0, 7.0)])
def test_counted_size_is_the_size_of_the_grids_the_planner_builds(name, resolution):
    metres, radians = resolution
    request = PlanRequest.model_validate(
        {
            "object": name,
            "goals": [g.name for g in builtin_object(name).goals[:2]],
            "human_resolution": {"metres": metres, "radians": radians},
            "robot_resolution": {"metres": metres * 1.5, "radians": radians / 2},
            "region": {"counts": [2, 3, 1], "orientations": 5},
        }
    )
    counted = search_size(request, builtin_object(name), request.region)
    problem = build_problem(request)
    grasps = discretise_grasps(problem)
    poses = region(request.region).poses(problem.person).shape[0]
    K, R, G = len(grasps.human), len(grasps.robot), problem.goals.shape[0]
    assert (counted.human_grasps, counted.robot_grasps, counted.handover_poses) == (K, R, poses)
    assert (counted.candidates, counted.human_ik_targets) == (poses * R, poses * K + K * G)


def test_limits_name_the_limit_the_setting_and_the_numbers():
    request = PlanRequest(object="mug")
    size = search_size(request, builtin_object("mug"), request.region)
    check_limits(size, LimitSettings(max_candidates=size.candidates, max_human_ik_targets=size.human_ik_targets))
    with pytest.raises(
        LimitError,
        match=r"52,704 candidates \(864 handover poses x 61 robot grasps\), above .* "
        r"limit of 52,703 \(limits.max_candidates, HANDOVER_LIMITS_MAX_CANDIDATES\)",
    ):
        check_limits(size, LimitSettings(max_candidates=size.candidates - 1))
    with pytest.raises(LimitError, match=r"human IK targets .*limit of 10 \(limits.max_human_ik_targets, HANDOVER_"):
        check_limits(size, LimitSettings(max_human_ik_targets=10))
