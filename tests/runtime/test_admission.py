"""Admission limits: the counted search size is the size of the search the planner builds, the limits name
themselves, the defaults admit what the docs and the studies ask for and refuse the measured pathological
requests, and the memory estimate bounds the peak memory of real requests."""

import pytest
import torch

from benchmarks.memory import peak_rss_kib, reset_peak_rss
from service.core.planner import discretise_grasps
from service.runtime.admission import ONE_POSE, admit, check_limits, search_size
from service.runtime.catalog import builtin_names, builtin_object
from service.runtime.errors import LimitError
from service.runtime.planning import run_evaluate, run_plan
from service.runtime.problems import build_problem, region
from service.runtime.settings import LimitSettings
from service.wire import EvaluateRequest, PlanRequest

POSE = {
    "position": {"x": 0.4025, "y": -0.42, "z": 1.085},
    "orientation": {"x": 0.0805, "y": 0.201, "z": -0.1346, "w": 0.967},
}
TOOL = {"position": {"x": 0.063, "y": 0.0, "z": 0.065}, "orientation": {"x": -0.1494, "y": 0.9888, "z": 0.0, "w": 0.0}}


@pytest.mark.parametrize("name", builtin_names())
@pytest.mark.parametrize("resolution", [(0.02, 0.3927), (0.05, 1.0), (0.013, 0.21), (1.0, 6.2)])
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
    N = problem.solutions_per_target
    assert counted.solutions_per_target == N
    assert counted.ik_solutions == (poses + G + min(request.top_k, poses * R)) * K * N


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


def size_of(request, region=None):
    return search_size(request, builtin_object(request.object), region or getattr(request, "region", ONE_POSE))


@pytest.mark.parametrize(
    ("name", "value", "what", "env"),
    [
        ("max_ik_solutions", 9_270_720, "human IK solutions", "HANDOVER_LIMITS_MAX_IK_SOLUTIONS"),
        ("max_request_memory_mb", None, "MB of estimated peak memory", "HANDOVER_LIMITS_MAX_REQUEST_MEMORY_MB"),
    ],
)
def test_each_new_plan_limit_refuses_naming_itself(name, value, what, env):
    request = PlanRequest(object="mug", goals=["shelf_right_upright"])
    size = size_of(request)
    counted = getattr(size, name.removeprefix("max_").replace("request_", ""))
    assert value is None or counted == value  # (864 poses + 1 goal + 5 plans) x 333 grasps x 32 solutions
    admit(request, request.region, LimitSettings(**{name: counted}))
    with pytest.raises(
        LimitError, match=rf"the search has {counted:,} {what} \(.*\), above .*limit of {counted - 1:,}"
    ):
        admit(request, request.region, LimitSettings(**{name: counted - 1}))
    with pytest.raises(LimitError, match=rf"\(limits\.{name}, {env}\)$"):
        admit(request, request.region, LimitSettings(**{name: counted - 1}))


def test_an_evaluation_is_refused_for_the_configurations_it_would_list():
    request = EvaluateRequest(object="mug", goals=["shelf_right_upright"] * 3, world_T_object=POSE, object_T_tool=TOOL)
    size = size_of(request)
    assert size.listed_configurations == 333 * 32 * (1 + 3) and size.handover_poses == 1 and size.described == 1
    admit(request, ONE_POSE, LimitSettings(max_listed_configurations=size.listed_configurations))
    with pytest.raises(
        LimitError,
        match=r"42,624 configurations to list \(333 human grasps x 32 solutions each x \(the handover \+ 3 goals\)\), "
        r"above this server's limit of 42,623 "
        r"\(limits.max_listed_configurations, HANDOVER_LIMITS_MAX_LISTED_CONFIGURATIONS\)",
    ):
        admit(request, ONE_POSE, LimitSettings(max_listed_configurations=size.listed_configurations - 1))
    with pytest.raises(LimitError, match="HANDOVER_LIMITS_MAX_REQUEST_MEMORY_MB"):
        admit(request, ONE_POSE, LimitSettings(max_request_memory_mb=size.memory_mb - 1))


def test_the_measured_pathological_requests_are_refused_before_any_work():
    # 5,000 goal names x 333 grasps: 2.0 M IK targets (inside max_human_ik_targets), as many as the 13,000 goals x 143
    # grasps of the mug's earlier TSRs, which ran 52-110 s and peaked at 6.2 GB.
    many_goals = PlanRequest(object="mug", goals=["shelf_right_upright"] * 5_000)
    size = size_of(many_goals)
    assert size.human_ik_targets <= LimitSettings().max_human_ik_targets
    with pytest.raises(
        LimitError, match=r"MB of estimated peak memory \(base .* goal solutions 2,0\d{2} MB .*limits.max_"
    ):
        admit(many_goals, many_goals.region, LimitSettings())
    # 256 swivel samples over 64 orientations: 1,733 targets x 333 grasps x 512 solutions each.
    request = PlanRequest(object="mug", swivel_samples=256, region={"counts": [3, 3, 3], "orientations": 64})
    with pytest.raises(LimitError, match=r"295,469,568 human IK solutions .*\(limits\.max_ik_solutions, "):
        admit(request, request.region, LimitSettings())


def test_the_defaults_admit_the_default_plans_the_studies_and_256_swivel_samples():
    limits = LimitSettings()
    for name in builtin_names():
        obj = builtin_object(name)
        goals = [g.name for g in [*obj.goals, *obj.user_study_goals]]
        for request in (PlanRequest(object=name), PlanRequest(object=name, goals=goals, top_k=100)):
            admit(request, request.region, limits)
        evaluation = EvaluateRequest(object=name, goals=goals, world_T_object=POSE, object_T_tool=TOOL)
        admit(evaluation, ONE_POSE, limits)
    # The performance page's largest plan (128 orientations), the studies' finest grids, 256 swivel samples
    # (admitted: scoring is chunked in solutions, so it peaks ~130 MB above the process, measured).
    for fields in (
        {"region": {"counts": [3, 3, 3], "orientations": 128}},
        {"human_resolution": {"metres": 0.01, "radians": 0.2}, "robot_resolution": {"metres": 0.01, "radians": 0.2}},
        {"swivel_samples": 256, "goals": ["shelf_right_upright"]},
    ):
        request = PlanRequest.model_validate({"object": "mug"} | fields)
        admit(request, request.region, limits)


@pytest.fixture
def one_torch_thread():
    """One intra-op thread, as each worker of a 2-core server has (two spin while other work holds a core)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def _peak_mb(job) -> float:
    base = reset_peak_rss()
    job()
    return (peak_rss_kib() - base) / 1024


@pytest.mark.parametrize(
    "request_",
    [
        PlanRequest(object="mug", swivel_samples=256, region={"counts": [2, 2, 1], "orientations": 4}, top_k=1),
        PlanRequest(
            object="mug", goals=["shelf_right_upright"] * 400, region={"counts": [2, 2, 1], "orientations": 4}, top_k=1
        ),
        EvaluateRequest(object="mug", goals=["shelf_right_upright"] * 10, world_T_object=POSE, object_T_tool=TOOL),
        PlanRequest(object="mug", region={"counts": [3, 3, 3], "orientations": 128}, top_k=1),
        PlanRequest(object="mug", metric="average", top_k=50),
    ],
    ids=["256 swivel samples", "400 goals", "evaluation", "1.5 M handover targets summed", "top 50 under body checks"],
)
def test_the_memory_estimate_bounds_the_peak_memory_of_real_requests(request_, one_torch_thread):
    try:
        reset_peak_rss()
    except OSError:
        pytest.skip("no resettable peak RSS here")
    size = size_of(request_)
    if isinstance(request_, EvaluateRequest):
        peak = _peak_mb(lambda: run_evaluate(request_).model_dump_json())
    else:
        peak = _peak_mb(lambda: run_plan(request_))
    assert peak <= size.memory_mb, (peak, size.memory_terms)
