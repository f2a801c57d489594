"""The scoring of the weighted-distance cost straight from the IK (`sum_person`): the same stats as the IK's
solutions reduced in torch (`reduce_targets` of `solve_person_targets`), the same ranked plans, no configuration
kept, and the deadline honoured."""

import itertools
from typing import Any

import pytest
import torch

from kinematics import srs_ik, srs_sums
from service.core import planner
from service.core import problem as problem_module
from service.core.errors import PlanningTimeoutError
from service.core.metrics import reduce_targets
from service.core.problem import solve_goals, solve_person_targets, sum_person
from service.runtime.problems import build_problem, region
from service.runtime.responses import plan_response
from service.wire import PlanRequest

COARSE: dict[str, Any] = {
    "human_resolution": {"metres": 0.04, "radians": 0.8},
    "robot_resolution": {"metres": 0.04, "radians": 0.8},
    "region": {"counts": [2, 2, 2], "orientations": 8},
}
REQUESTS: list[dict[str, Any]] = [
    {"object": "mug", "goals": ["shelf_right_upright"]},
    {"object": "glass", "swivel_samples": 5, "rationality": 0.0, "metric": "average"},
    {"object": "plate", "goals": ["table_front_flat"], "person": {"side": "left"}, "rationality": 200.0},
    {
        "object": "mug",
        "cost": {
            "type": "weighted_distance",
            "rest": [0.3, 0.2, 0.1, 1.0, 0.2, 0.1, 0.0],
            "weights": [2, 1, 1, 1, 0.5, 0.5, 0.1],
        },
    },
]


def reduced_in_torch(problem, poses, object_T_palm):
    targets = solve_person_targets(problem, poses, object_T_palm)
    shape = (poses.shape[0], object_T_palm.shape[0])
    return reduce_targets(targets.cost, targets.valid, targets.target, shape, problem.rationality)


def scene(body):
    request = PlanRequest.model_validate(COARSE | body)
    problem = build_problem(request)
    grasps = planner.discretise_grasps(problem)
    return request, problem, grasps, region(request.region).poses(problem.person)


@pytest.mark.parametrize("body", REQUESTS)
def test_sums_equal_the_solutions_reduced_in_torch(body):
    _, problem, grasps, poses = scene(body)
    got = sum_person(problem, poses, grasps.human.object_T_grasp)
    want = reduced_in_torch(problem, poses, grasps.human.object_T_grasp)
    assert 0 < int((want.count > 0).sum()) < want.count.numel()
    for name in ("count", "least", "shift"):  # the same configurations and costs, to the bit
        assert torch.equal(getattr(got, name), getattr(want, name)), name
    for name in ("Z", "E", "S"):  # sums in another order (and torch's exp)
        assert torch.allclose(getattr(got, name), getattr(want, name), rtol=1e-12, atol=1e-300), name


@pytest.mark.parametrize("body", REQUESTS[:3])
def test_plans_equal_those_of_the_solutions_reduced_in_torch(body, monkeypatch):
    request, problem, _, _ = scene(body)

    def plans():
        scored, selection = planner.plan(problem, region(request.region), request.metric, request.top_k)
        return plan_response(problem, scored, selection).model_dump(exclude={"timings_s"})

    summed = plans()
    monkeypatch.setattr(planner, "sum_person", lambda problem, poses, palms, deadline: reduced_in_torch(
        problem, poses, palms))  # fmt: skip
    reduced = plans()
    assert summed["plans"]
    assert _close(summed, reduced)  # the same ranked plans, grasps, poses, counts and costs


def _close(a, b, path=""):
    """Equal structure and values, floats to 1e-12 (relative)."""
    if isinstance(b, dict):
        assert a.keys() == b.keys(), path
        return all(_close(a[k], b[k], f"{path}.{k}") for k in b)
    if isinstance(b, list):
        assert len(a) == len(b), path
        return all(_close(x, y, f"{path}[{i}]") for i, (x, y) in enumerate(zip(a, b, strict=True)))
    if isinstance(b, float):
        assert a == pytest.approx(b, rel=1e-12, abs=1e-12, nan_ok=True), path
        return True
    assert a == b, path
    return True


def test_the_weighted_distance_is_scored_without_keeping_configurations(monkeypatch):
    _, problem, grasps, poses = scene(REQUESTS[0])
    goals = solve_goals(problem, grasps.human)

    def refused(*args):
        raise AssertionError("the scoring solved for configurations")

    for module in (planner, problem_module):
        monkeypatch.setattr(module, "solve_person_targets", refused)
        monkeypatch.setattr(module, "solve_person", refused)
    metrics, _ = planner.score_candidates(problem, grasps, poses, goals)
    assert bool(metrics.available.any())


def test_a_deadline_that_passes_midway_stops_the_sums_at_the_next_part(monkeypatch, one_torch_thread):
    _, problem, grasps, poses = scene(REQUESTS[0])
    monkeypatch.setattr(srs_ik, "PART", 50)
    parts = -(-poses.shape[0] * len(grasps.human) // 50)
    ran, reads, kernel = [], itertools.count(), srs_sums.hand_frames

    def counted(*args):
        ran.append(int(args[3][0]))  # the part's first target
        return kernel(*args)

    monkeypatch.setattr(srs_sums, "hand_frames", counted)
    monkeypatch.setattr(problem_module.time, "perf_counter", lambda: 0.0 if next(reads) < 3 else 2.0)
    with pytest.raises(PlanningTimeoutError, match="scoring candidates"):
        sum_person(problem, poses, grasps.human.object_T_grasp, deadline=1.0)
    assert parts > 10 and ran == [0, 50, 100]  # three parts before the deadline, none after
