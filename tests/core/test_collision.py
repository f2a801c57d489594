"""Body and arm collision in the search, on constructed cases, against coal's capsule distances and brute-force
recomputations of the metrics."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import torch

from service.core.collision import (
    HAND_GRIPPER_LINKS,
    person_arm,
    person_body,
    person_clear,
    robot_links,
)
from service.core.masking import cost_bounds, masked_metrics
from service.core.metrics import METRICS
from service.core.planner import plan, reach, search, select
from service.core.problem import solve_person
from service.runtime.problems import build_problem, region
from service.wire import PlanRequest
from tests.reference_capsules import least_gap

SMALL = {
    "human_resolution": {"metres": 0.05, "radians": 0.8},
    "robot_resolution": {"metres": 0.05, "radians": math.pi / 2},
    "region": {"counts": [2, 2, 2], "orientations": 8},
}
# The person turned away from the PR2, close behind them: handovers in front of the person are behind their back
# for the PR2, which reaches them only through the person's torso.
BEHIND = {"object": "mug", "person": {"heading": math.pi}, "robot": {"x": 0.75}}
BEHIND |= {"region": {"counts": [3, 3, 3], "orientations": 16}}


def as_numpy(capsules, segments) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    start, end = segments
    return start.numpy(), end.numpy(), capsules.radius.numpy()


def body_gap(problem, robot_q: torch.Tensor) -> float:
    """coal's least gap between the PR2 at robot_q and the person's body."""
    robot = as_numpy(*robot_links(problem.robot, robot_q))
    body = as_numpy(*person_body(problem.person))
    return least_gap(robot, body)[0]


def test_a_handover_that_forces_the_pr2_arm_through_the_torso_is_never_returned():
    request = PlanRequest.model_validate(SMALL | BEHIND | {"body_clearance": None})
    unchecked = build_problem(request)
    _, selection = plan(unchecked, region(request.region), "expected", 3)
    assert selection.ranked and all(body_gap(unchecked, r.robot_q) < 0 for r in selection.ranked)  # through it
    request = PlanRequest.model_validate(SMALL | BEHIND)
    checked = build_problem(request)
    _, selection = plan(checked, region(request.region), "expected", 3)
    assert not selection.ranked
    assert selection.reason is not None and "closer than the body clearance of 0.03 m" in selection.reason
    # A step further away, the PR2 reaches some around the person: each one is clear of the body by coal.
    request = PlanRequest.model_validate(SMALL | BEHIND | {"robot": {"x": 0.7}})
    problem = build_problem(request)
    _, selection = plan(problem, region(request.region), "expected", 3)
    assert selection.ranked and all(body_gap(problem, r.robot_q) >= 0.03 for r in selection.ranked)


def brute_force_metrics(problem, scored, p: int, r: int, robot_q: torch.Tensor) -> tuple[float, float, int]:
    """Feasibility, expected cost (eq. 4) and the count of configurations left out, by a loop over the person's
    configurations, each one's gap to the PR2 by coal."""
    solutions = solve_person(problem, scored.poses[p][None], scored.grasps.human.object_T_grasp)
    robot = as_numpy(*robot_links(problem.robot, robot_q))
    gripper = [i for i, link in enumerate(robot_links(problem.robot, robot_q)[0].links) if "gripper" in link]
    gripper += [i for i, link in enumerate(robot_links(problem.robot, robot_q)[0].links) if "wrist_roll" in link]
    free = scored.grasps.free[:, r]
    lam, goal = problem.rationality, scored.goals.costs
    weights, costs, grasps, excluded = [], [], set(), 0
    for k in range(solutions.valid.shape[1]):
        for n in range(solutions.valid.shape[2]):
            if not (solutions.valid[0, k, n] and free[k]):
                continue
            arm_capsules, segments = person_arm(problem.person, solutions.q[0, k, n].double())
            arm = as_numpy(arm_capsules, segments)
            hand = arm_capsules.links.index("right_hand")
            others = [j for j in range(len(robot[2])) if j not in gripper]
            gaps = [least_gap(tuple(a[[i]] for a in arm), robot)[0] for i in range(len(arm[2])) if i != hand]
            gaps.append(least_gap(tuple(a[[hand]] for a in arm), tuple(b[others] for b in robot))[0])
            if min(gaps) < problem.body_clearance:
                excluded += 1
                continue
            cost = float(solutions.cost[0, k, n])
            weights.append(math.exp(-lam * cost))
            costs.append(cost + float(goal.expected[k]))
            grasps.add(k)
    # Feasibility with goals: the handover configurations, and the goal configurations of each grasp left one.
    feasible = len(weights) + sum(float(goal.count[k]) for k in grasps)
    expected = sum(w * c for w, c in zip(weights, costs, strict=True)) / sum(weights)
    return feasible, expected, excluded


def test_person_configurations_through_the_pr2_forearm_leave_q_and_the_metrics_follow():
    request = PlanRequest.model_validate(SMALL | {"object": "mug", "goals": ["shelf_right_upright"]})
    problem = build_problem(request)
    scored = search(problem, region(request.region))
    best = select(problem, scored, "expected", 1).ranked[0]
    p, r = best.pose_index, best.robot_grasp_index
    solutions = solve_person(problem, scored.poses[p][None], scored.grasps.human.object_T_grasp)
    person_q = solutions.q[0][solutions.valid[0] & scored.grasps.free[:, r, None]].double()
    M = person_q.shape[0]
    arm, (arm_start, arm_end) = person_arm(problem.person, person_q)
    forearm = arm.links.index("right_forearm")
    robot, (start, end) = robot_links(problem.robot, best.robot_q)
    pr2_forearm = robot.links.index("r_forearm_roll_link")
    # The PR2 at the plan's configuration, its base and torso moved so that the middle of its forearm is the middle
    # of the person's forearm in configuration j: j goes through the PR2's forearm. The j that leaves the most.
    cases = []
    for j in range(M):
        shift = (arm_start[j, forearm] + arm_end[j, forearm] - start[pr2_forearm] - end[pr2_forearm]) / 2
        torso = problem.robot.torso + float(shift[2])
        if not 0 <= torso <= 0.33:
            continue
        moved = replace(problem.robot, x=problem.robot.x + float(shift[0]), y=problem.robot.y + float(shift[1]))
        there = replace(problem, robot=replace(moved, torso=torso))
        left = int(person_clear(there, person_q[None], torch.ones(1, M, dtype=torch.bool), best.robot_q[None]).sum())
        cases.append((left, j, there))
    left, j, there = max(cases, key=lambda case: case[0])
    assert 0 < left < M
    masked = masked_metrics(
        there,
        scored.grasps.human.object_T_grasp,
        scored.grasps.free[:, r][None],
        scored.goals,
        scored.poses[p][None],
        best.robot_q[None],
    ).metrics
    feasible, expected, excluded = brute_force_metrics(there, scored, p, r, best.robot_q)
    assert excluded == M - left
    assert float(masked.feasibility[0, 0]) == feasible < float(scored.metrics.feasibility[p, r])
    assert float(masked.expected[0, 0]) == pytest.approx(expected, rel=1e-9)
    assert float(masked.expected[0, 0]) != pytest.approx(float(scored.metrics.expected[p, r]), rel=1e-6)


def test_the_closest_pair_of_a_plan_is_coals():
    request = PlanRequest.model_validate(SMALL | {"object": "mug", "goals": ["shelf_right_upright"]})
    problem = build_problem(request)
    _, selection = plan(problem, region(request.region), "expected", 2)
    for ranked in selection.ranked:
        person_q = ranked.detail.handover.q[ranked.detail.most_probable].double()
        closest = ranked.detail.closest
        robot_capsules, robot_segments = robot_links(problem.robot, ranked.robot_q)
        robot = as_numpy(robot_capsules, robot_segments)
        body_capsules, body_segments = person_body(problem.person)
        arm_capsules, arm_segments = person_arm(problem.person, person_q)
        hand = arm_capsules.links.index("right_hand")
        others = [j for j, link in enumerate(robot_capsules.links) if link not in HAND_GRIPPER_LINKS]
        arm = as_numpy(arm_capsules, arm_segments)
        candidates = [
            least_gap(as_numpy(body_capsules, body_segments), robot),
            least_gap(tuple(a[[i for i in range(3) if i != hand]] for a in arm), robot),
            least_gap(tuple(a[[hand]] for a in arm), tuple(b[others] for b in robot)),
        ]
        assert closest is not None
        assert closest.distance == pytest.approx(min(gap for gap, _ in candidates), abs=1e-6)
        assert closest.distance >= problem.body_clearance


@pytest.mark.parametrize(
    ("name", "goal", "transfer_weight"),
    [("mug", None, 0.0), ("glass", "rack_front_upside_down", 0.0), ("mug", "shelf_right_upright", 1.0)],
)
def test_the_search_under_the_body_checks_returns_the_best_masked_candidates_under_every_metric(
    name, goal, transfer_weight
):
    """Every candidate re-scored (the PR2's configuration clear of the body, the person's clear of the PR2): the
    plans are the best masked candidates, and no masked cost is below its candidate's bound. The glass at
    rack_front_upside_down is where a search stopping on the unmasked costs returned a worse plan."""
    goals = [goal] if goal else []
    fields = {"object": name, "goals": goals, "transfer_weight": transfer_weight}
    request = PlanRequest.model_validate(SMALL | fields)
    problem = build_problem(request)
    scored = search(problem, region(request.region))
    R = len(scored.grasps.robot)
    everything = torch.arange(scored.poses.shape[0] * R)
    p, r = everything // R, everything % R
    ok, q, _ = reach(problem, scored.poses[p] @ scored.grasps.robot.object_T_grasp[r])
    free = scored.grasps.free[:, r[ok]].T
    masked = masked_metrics(
        problem, scored.grasps.human.object_T_grasp, free, scored.goals, scored.poses[p[ok]], q[ok]
    ).metrics
    kept = masked.available[:, 0]
    for metric in METRICS:
        top = select(problem, scored, metric, 3).ranked
        values = getattr(masked, metric)[:, 0][kept]
        best = values.sort(descending=metric == "feasibility").values[:3]
        got = [float(getattr(t.detail.metrics, metric)[0, 0]) for t in top]
        # The IK runs in float32: a candidate's solutions differ in the last bits with the batch it is solved in.
        assert got == pytest.approx(best.tolist(), rel=1e-6, abs=0.0), metric
        if metric != "feasibility":
            goal_costs = scored.goals.costs if scored.goals is not None else None
            candidates, bound = cost_bounds(scored.hand, scored.grasps.free, goal_costs, metric, torch.inf)
            at = torch.full((len(everything),), torch.inf, dtype=torch.float64)
            at[candidates] = bound
            assert bool((values >= at[ok][kept] - 1e-12).all()), metric
