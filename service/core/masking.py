"""Candidates re-scored with the person's configurations that come closer than `body_clearance` to the PR2
removed (`service.core.collision.person_clear`), and bounds on what that removal can do to a candidate's metrics.

Removing configurations can only lower a candidate's feasibility, so its unmasked feasibility bounds the masked
one from above. The cost metrics are means, so the removal may move them either way, but a mean over groups of
items is at least its least group mean (`metrics.least_contributions`): a candidate's masked cost is at least the
least, over the human grasps it leaves free, of the bound on that grasp's group at the pose (`cost_bounds`). The
planner's search for the best masked candidates (`service.core.planner.select`) stops on these bounds.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import torch

from service.core.collision import arm_clear, person_arm, robot_links
from service.core.metrics import (
    DTYPE,
    CandidateMetrics,
    GoalCosts,
    GraspStats,
    candidate_metrics,
    least_contributions,
    reduce_solutions,
)
from service.core.problem import GoalSolutions, Problem, Solutions, per_chunk, solve_person
from service.core.transfer import handover_transfer, with_transfer


def solution_metrics(
    problem: Problem, solutions: Solutions, valid: torch.Tensor, goals: GoalSolutions | None
) -> tuple[GraspStats, CandidateMetrics]:
    """The stats [b, K] and metrics [b, 1] of b candidates from the person's solutions [b, K, N] that are `valid`
    [b, K, N] (the grasps' and the body checks' masks applied), the transfer cost included where it is on."""
    stats = reduce_solutions(solutions.cost, valid, problem.rationality)
    ones = torch.ones(solutions.valid.shape[1], 1, dtype=torch.bool)
    metrics = candidate_metrics(stats, ones, goals.costs if goals is not None else None)
    if goals is not None and problem.transfer_weight > 0:  # the transfer option's hook (service.core.transfer)
        transfer = handover_transfer(problem, Solutions(solutions.q, valid, solutions.cost), goals, stats.shift)
        metrics = with_transfer(metrics, stats, transfer, ones, problem.transfer_weight)
    return stats, metrics


@dataclass
class Masked:
    """Candidates re-scored under the body checks: their metrics [b, 1], and which of each one's person
    configurations [b, K, N] (`solve_person` at its pose) are available and clear of the PR2."""

    metrics: CandidateMetrics
    clear: torch.Tensor


def masked_metrics(
    problem: Problem,
    object_T_palm: torch.Tensor,
    free: torch.Tensor,
    goals: GoalSolutions | None,
    world_T_object: torch.Tensor,
    robot_q: torch.Tensor,
) -> Masked:
    """Metrics [b, 1] of b candidates (handover poses world_T_object [b, 4, 4], the human grasps [K, 4, 4] that
    each one's robot grasp leaves `free` [b, K], the PR2 at robot_q [b, 7]) over the person's configurations
    that are clear of the PR2: the candidates' metrics once the ones through the robot's arm have left Q."""
    K = object_T_palm.shape[0]
    poses, pose_of = torch.unique(world_T_object.flatten(1), dim=0, return_inverse=True)
    _, robot_segments = robot_links(problem.robot, robot_q.to(torch.float64))  # [b, C, 3]
    parts, masks = [], []
    by_pose = pose_of.argsort(stable=True)  # candidates of one pose together: its IK and arm capsules once
    for rows in by_pose.split(per_chunk(K * problem.solutions_per_target)):
        at, inverse = torch.unique(pose_of[rows], return_inverse=True)
        solved = solve_person(problem, poses[at].view(-1, 4, 4), object_T_palm)  # [u, K, N]
        u, _, N = solved.valid.shape
        solved_valid = solved.valid.reshape(u, K * N)
        _, arm_segments = person_arm(problem.person, solved.q.reshape(u, K * N, 7)[solved_valid].to(torch.float64))
        arm_at = torch.full((u, K * N), -1, dtype=torch.long)
        arm_at[solved_valid] = torch.arange(arm_segments[0].shape[0])
        valid = solved_valid[inverse] & free[rows].repeat_interleave(N, dim=1)  # [b, K * N]
        row, column = valid.nonzero(as_tuple=True)
        clear = torch.zeros_like(valid)
        clear[row, column] = arm_clear(problem, arm_segments, arm_at[inverse[row], column], robot_segments, rows[row])
        solutions = Solutions(solved.q[inverse], solved.valid[inverse], solved.cost[inverse])  # [b, K, N]
        parts.append(solution_metrics(problem, solutions, clear.view(-1, K, N), goals)[1])
        masks.append(clear.view(-1, K, N))
        del solved, solutions, arm_segments
    back = by_pose.argsort()  # the candidates' own order
    metrics = CandidateMetrics(
        *(torch.cat([getattr(part, f.name) for part in parts])[back] for f in fields(CandidateMetrics))
    )
    return Masked(metrics, torch.cat(masks)[back])


def cost_bounds(
    hand: GraspStats, free: torch.Tensor, goals: GoalCosts | None, metric: str, below: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """The candidates (flat indices p * R + r) whose masked cost `metric` may be below `below`, and for each the
    bound that its masked cost is at least: the least over its free grasps (`free` [K, R]) of the grasps' bounds,
    from their handover stats `hand` [P, K]. Sparse: only the (pose, grasp) pairs whose
    contribution is below `below` are expanded to the robot grasps that leave them free."""
    P, R = hand.least.shape[0], free.shape[1]
    contribution = least_contributions(hand, goals, metric)
    pose, grasp = (contribution < below).nonzero(as_tuple=True)
    pair, robot_grasp = free[grasp].nonzero(as_tuple=True)
    candidate = pose[pair] * R + robot_grasp
    bound = torch.full((P * R,), torch.inf, dtype=DTYPE)
    bound = bound.scatter_reduce(0, candidate, contribution[pose[pair], grasp[pair]], "amin")
    indices = (bound < below).nonzero().squeeze(-1)
    return indices, bound[indices]
