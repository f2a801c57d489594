"""Human IK in chunks of solutions: every phase that keeps solutions (goal IK, the detail, and the scoring of a
cost other than the weighted distance) stays within `IK_SOLUTIONS_PER_CHUNK` solutions a batch (one pose or goal
at least), more swivel samples make smaller batches of targets, and the answers do not depend on the chunk size.

The planner's IK is float32 of hand frames composed element by element (`kinematics.se3.compose`) and solved one
target at a time, so a target's solutions do not depend on its batch: chunking is shown exact (to 1e-12) with the
planner's float32 IK and with the IK in float64; at 16 swivel samples the default chunks are the batches of before
(16,384 targets).
"""

import dataclasses
import math
from typing import Any

import pytest
import torch

from service.core import planner
from service.core import problem as problem_module
from service.runtime.planning import run_evaluate, run_plan
from service.runtime.problems import build_problem, region
from service.runtime.responses import plan_response
from service.wire import EvaluateRequest, PlanRequest

COARSE: dict[str, Any] = {
    "human_resolution": {"metres": 0.04, "radians": 0.8},
    "robot_resolution": {"metres": 0.04, "radians": 0.8},
    "region": {"counts": [1, 2, 2], "orientations": 4},
}
REQUESTS: list[dict[str, Any]] = [
    {"object": "mug", "goals": ["shelf_right_upright", "rack_front_upside_down", "table_front_upright"], "top_k": 3},
    {"object": "glass", "swivel_samples": 5, "metric": "average", "top_k": 2},
    {"object": "plate", "goals": ["table_front_flat"], "person": {"side": "left"}, "metric": "feasibility"},
    {"object": "mug", "goals": ["shelf_right_upright"], "cost": {"type": "rula"}, "top_k": 2},  # scored in batches
]
CHUNKS = (1, 1000)  # one pose, goal or grasp a batch; a few


pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture
def float64_ik(monkeypatch):
    """Every phase's human IK in float64, whose batch-dependent rounding is ~1e-16."""
    monkeypatch.setattr(problem_module, "IK_DTYPE", torch.float64)


def tensors(value, prefix=""):
    """Every tensor and number of a planner result, by path (timings left out)."""
    if isinstance(value, torch.Tensor):
        return {prefix: value}
    if dataclasses.is_dataclass(value):
        fields = [f.name for f in dataclasses.fields(value)] + (["goal"] if hasattr(type(value), "goal") else [])
        return {k: v for name in fields for k, v in tensors(getattr(value, name), f"{prefix}.{name}").items()}
    if isinstance(value, list | tuple):
        return {k: v for i, item in enumerate(value) for k, v in tensors(item, f"{prefix}[{i}]").items()}
    return {} if isinstance(value, dict) else {prefix: value}


def planned(body: dict):
    request = PlanRequest.model_validate(COARSE | body)
    problem = build_problem(request)
    scored, selection = planner.plan(problem, region(request.region), request.metric, request.top_k)
    response = plan_response(problem, scored, selection).model_dump(exclude={"timings_s"})
    return tensors(scored) | tensors(selection), response


def assert_close(chunked, whole, tolerance: float, path: str = "") -> None:
    """Equal structure, equal integers, booleans and strings; floats within `tolerance` (absolute and relative)."""
    if isinstance(whole, torch.Tensor):
        assert chunked.shape == whole.shape and chunked.dtype == whole.dtype, path
        if whole.is_floating_point():
            assert torch.allclose(chunked, whole, rtol=tolerance, atol=tolerance, equal_nan=True), path
        else:
            assert torch.equal(chunked, whole), path
    elif isinstance(whole, dict):
        assert chunked.keys() == whole.keys(), path
        for key in whole:
            assert_close(chunked[key], whole[key], tolerance, f"{path}.{key}")
    elif isinstance(whole, list | tuple):
        assert len(chunked) == len(whole), path
        for i, (a, b) in enumerate(zip(chunked, whole, strict=True)):
            assert_close(a, b, tolerance, f"{path}[{i}]")
    elif isinstance(whole, float):
        assert math.isclose(chunked, whole, rel_tol=tolerance, abs_tol=tolerance) or (
            math.isnan(chunked) and math.isnan(whole)
        ), path
    else:
        assert chunked == whole, path


@pytest.mark.parametrize("body", REQUESTS)
def test_chunked_answers_equal_unchunked_ones_exactly_with_float64_ik(body, monkeypatch, float64_ik):
    whole = planned(body)
    for chunk in CHUNKS:
        monkeypatch.setattr(problem_module, "IK_SOLUTIONS_PER_CHUNK", chunk)
        assert_close(planned(body), whole, 1e-12)


@pytest.mark.parametrize("body", [REQUESTS[0], REQUESTS[1], REQUESTS[3]])
def test_chunked_answers_equal_unchunked_ones_with_the_planners_float32_ik(body, monkeypatch):
    whole_tensors, whole_response = planned(body)
    monkeypatch.setattr(problem_module, "IK_SOLUTIONS_PER_CHUNK", 1)
    chunked_tensors, chunked_response = planned(body)
    assert_close(chunked_response, whole_response, 1e-12)  # same plans, ranks, grasps and counts
    assert_close(chunked_tensors, whole_tensors, 1e-12)


def test_chunked_evaluation_equals_unchunked(monkeypatch, float64_ik):
    plan = run_plan(PlanRequest.model_validate(COARSE | REQUESTS[0] | {"top_k": 1})).plans[0]
    request = EvaluateRequest.model_validate(
        {k: v for k, v in COARSE.items() if k != "region"}
        | {"object": "mug", "goals": REQUESTS[0]["goals"]}
        | {"world_T_object": plan.world_T_object.model_dump(), "object_T_tool": plan.object_T_tool.model_dump()}
    )
    whole = run_evaluate(request).model_dump()
    monkeypatch.setattr(problem_module, "IK_SOLUTIONS_PER_CHUNK", 1)
    assert_close(run_evaluate(request).model_dump(), whole, 1e-12)


def test_at_16_swivel_samples_the_chunks_are_the_batches_of_before():
    for K in (1, 52, 143, 627, 2112, 16384, 20000):
        assert problem_module.per_chunk(K * 32) == max(1, 16384 // K)


@pytest.mark.parametrize("swivel_samples", [1, 16, 256])
def test_batches_are_bounded_in_solutions_whatever_the_swivel_samples(swivel_samples, monkeypatch):
    """With a cost other than the weighted distance, the scoring keeps its batches' solutions (the weighted
    distance's sums keep none: tests/core/test_sums.py)."""
    request = PlanRequest.model_validate(
        COARSE
        | {"object": "mug", "goals": ["shelf_right_upright"] * 9, "swivel_samples": swivel_samples}
        | {"cost": {"type": "rula"}}
    )
    problem = build_problem(request)
    grasps = planner.discretise_grasps(problem)
    K, N = len(grasps.human), problem.solutions_per_target
    assert 2 * swivel_samples == N  # both shoulder branches, one wrist branch (the limits allow no other)
    limit = 4 * K * N + 7  # four poses or goals a batch
    monkeypatch.setattr(problem_module, "IK_SOLUTIONS_PER_CHUNK", limit)
    batches: list[int] = []
    solve, solve_targets = problem_module.solve_person, problem_module.solve_person_targets

    def counted(problem, world_T_object, object_T_palm):
        solutions = solve(problem, world_T_object, object_T_palm)
        batches.append(solutions.valid.numel())
        return solutions

    def counted_targets(problem, world_T_object, object_T_palm):  # the solutions its targets may have
        batches.append(world_T_object.shape[0] * object_T_palm.shape[0] * problem.solutions_per_target)
        return solve_targets(problem, world_T_object, object_T_palm)

    monkeypatch.setattr(problem_module, "solve_person", counted)
    monkeypatch.setattr(planner, "solve_person_targets", counted_targets)
    goals = problem_module.solve_goals(problem, grasps.human)
    assert batches == [4 * K * N, 4 * K * N, K * N]  # 9 goals: 4 + 4 + 1
    batches.clear()
    poses = region(request.region).poses(problem.person)
    planner.score_candidates(problem, grasps, poses, goals)
    assert max(batches) <= limit and sum(batches) == poses.shape[0] * K * N
    assert len(batches) == -(-poses.shape[0] // 4)
