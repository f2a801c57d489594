"""The bounded search of the cost metrics: the handover poses that cannot hold a plan are never scored.

A candidate's `expected` or `average` cost is a mean, over its configurations, of C(q) plus its grasp's goal
term, so it is at least the least, over its grasps, of each one's least cost plus goal term
(`metrics.least_contributions`). `kinematics.srs_bounds` bounds each (pose, grasp)'s least cost from below
before any IK, and with it every candidate at a pose (`PoseBounds.pose`). The search scores the poses of least
bound first (`bounded_search`); the selection (`service.core.planner.select`) asks for every pose whose bound
is at most a score (`score_below`) before it ranks down to that score or bounds its pool by it, so the
candidates it ranks, checks and bounds are those of the full search, in the same order: the same plans and
counts, and the poses left unscored could have held none of them. Of those, only which candidates leave the
person a configuration is reported (`available`): it is decided pose by pose without their costs, solving only
the targets whose grasps could still make one of the pose's undecided candidates available.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import torch

from kinematics.compiled import kernel
from kinematics.srs_bounds import least_cost_bounds, solvable
from kinematics.srs_sums import TargetSums, listed_target_sums
from service.core.costs import WeightedDistance
from service.core.metrics import DTYPE, CandidateMetrics, GoalCosts, GraspStats, candidate_metrics, least_contributions
from service.core.problem import IK_DTYPE, Problem, check_deadline, shoulder_T, sum_person

BOUNDED_METRICS = ("expected", "average")
FIRST_SHARE = 1 / 16  # of the poses, those of least bound, whose bounds are tightened before any is scored
FIRST_SCORED = 32  # of those, the poses of least tightened bound, scored before the selection asks for more
COVERING_ROUNDS = 5  # of `available`'s rounds, those that pick the fewest targets that could decide the rest
BOUND_BUCKETS = 32  # of each pose's range of bounds, the order in which `available` tries its targets
# Cost units taken off a solved least cost where it bounds a mean of costs at least as large: the mean's rounding
# (a few ulps of costs of 4-20) must not lift the bound above it.
EXACT_MARGIN = 1e-9


def applies(problem: Problem, metric: str, has_goals: bool) -> bool:
    """Whether a plan by `metric` may use the bounded search: a cost metric (not feasibility, which counts every
    configuration, nor the pooled average, whose bound needs the counts) of the weighted distance, without the
    transfer (which needs every configuration)."""
    transfer = has_goals and problem.transfer_weight > 0
    return metric in BOUNDED_METRICS and isinstance(problem.cost, WeightedDistance) and not transfer


@dataclass
class PoseBounds:
    """The bounded search's state: each pose's bound on the `metric` of any candidate there (`pose` [P], inf
    where no target is within reach), each target's bound on its least cost (`least` [P, K], inf where it is
    not within reach or has no solution), which of those are the target's least cost itself, solved (`exact` [P,
    K]; less `EXACT_MARGIN`), and which poses are `scored` [P]."""

    metric: str
    pose: torch.Tensor
    least: torch.Tensor
    exact: torch.Tensor
    scored: torch.Tensor


def _score(
    problem: Problem,
    poses: torch.Tensor,
    object_T_palm: torch.Tensor,
    free: torch.Tensor,
    goals: GoalCosts | None,
    rows: torch.Tensor,
    metrics: CandidateMetrics,
    hand: GraspStats,
    deadline: float | None,
) -> None:
    """Score poses `rows` into their rows of `metrics` and `hand` (each pose's sums are its own)."""
    part = sum_person(problem, poses[rows], object_T_palm, deadline)
    for name in ("count", "Z", "E", "S", "least", "shift"):
        getattr(hand, name)[rows] = getattr(part, name)
    scored = candidate_metrics(part, free, goals)
    for name in CandidateMetrics.__dataclass_fields__:
        getattr(metrics, name)[rows] = getattr(scored, name)


def bounded_search(
    problem: Problem,
    poses: torch.Tensor,
    object_T_palm: torch.Tensor,
    free: torch.Tensor,
    goals: GoalCosts | None,
    metric: str,
    deadline: float | None = None,
) -> tuple[CandidateMetrics, GraspStats, PoseBounds]:
    """Metrics [P, R] and handover stats [P, K] of the poses most likely to hold the plans, the other rows empty
    (no configuration available, NaN costs, inf least costs), and the bounds to score more by. The likeliest:
    of the `FIRST_SHARE` of poses of least bound, their bounds tightened (`tighten`, up to the largest of
    theirs), the `FIRST_SCORED` of least tightened bound (a least cost orders the poses far better than a bound
    before any IK)."""
    P, K, R = poses.shape[0], object_T_palm.shape[0], free.shape[1]
    cost = problem.cost
    assert isinstance(cost, WeightedDistance)
    arm = problem.person.arm
    terms = (cost.rest, cost.weights, cost.scale)
    least = torch.from_numpy(least_cost_bounds(arm, shoulder_T(problem, poses), object_T_palm, terms, IK_DTYPE))
    least = least.view(P, K)
    pose_bound = _contributions(least, goals, metric).amin(-1)
    hand = GraspStats(
        count=torch.zeros(P, K, dtype=DTYPE),
        Z=torch.zeros(P, K, dtype=DTYPE),
        E=torch.zeros(P, K, dtype=DTYPE),
        S=torch.zeros(P, K, dtype=DTYPE),
        least=torch.full((P, K), torch.inf, dtype=DTYPE),
        shift=torch.zeros(P, dtype=DTYPE),
    )
    nan = torch.full((P, R), torch.nan, dtype=DTYPE)
    metrics = CandidateMetrics(
        feasibility=torch.zeros(P, R, dtype=DTYPE),
        average=nan.clone(),
        average_pooled=nan.clone(),
        expected=nan.clone(),
        expected_handover=nan.clone(),
        expected_goal=nan,
        available=torch.zeros(P, R, dtype=torch.bool),
    )
    bounds = PoseBounds(
        metric, pose_bound, least, torch.zeros(P, K, dtype=torch.bool), torch.zeros(P, dtype=torch.bool)
    )
    first = pose_bound.sort(stable=True).indices[: max(math.ceil(P * FIRST_SHARE), 1)]
    first = first[torch.isfinite(pose_bound[first])]
    if first.numel():
        tighten(problem, poses, object_T_palm, goals, float(pose_bound[first[-1]]), bounds, first, deadline)
        first = first[bounds.pose[first].sort(stable=True).indices[:FIRST_SCORED]]
        first = first[torch.isfinite(bounds.pose[first])]
    if first.numel():
        _score(problem, poses, object_T_palm, free, goals, first, metrics, hand, deadline)
        bounds.scored[first] = True
    return metrics, hand, bounds


def score_below(
    problem: Problem,
    poses: torch.Tensor,
    object_T_palm: torch.Tensor,
    free: torch.Tensor,
    goals: GoalCosts | None,
    value: float,
    metrics: CandidateMetrics,
    hand: GraspStats,
    bounds: PoseBounds,
    deadline: float | None = None,
) -> bool:
    """Score every unscored pose whose bound is at most `value` (inf: every pose within reach); whether any
    was. Below a finite value the bounds are first made tighter (`tighten`), and only the poses still at most
    `value` are scored."""

    def below() -> torch.Tensor:
        return (~bounds.scored & torch.isfinite(bounds.pose) & (bounds.pose <= value)).nonzero().squeeze(-1)

    rows = below()
    if rows.numel() and math.isfinite(value):
        tighten(problem, poses, object_T_palm, goals, value, bounds, rows, deadline)
        rows = below()
    if not rows.numel():
        return False
    _score(problem, poses, object_T_palm, free, goals, rows, metrics, hand, deadline)
    bounds.scored[rows] = True
    return True


def _contributions(least: torch.Tensor, goals: GoalCosts | None, metric: str) -> torch.Tensor:
    """`metrics.least_contributions` of least costs (or bounds on them) [n, K]."""
    zeros = torch.zeros_like(least)
    return least_contributions(GraspStats(zeros, zeros, zeros, zeros, least, zeros[:, 0]), goals, metric)


def tighten(
    problem: Problem,
    poses: torch.Tensor,
    object_T_palm: torch.Tensor,
    goals: GoalCosts | None,
    value: float,
    bounds: PoseBounds,
    rows: torch.Tensor,
    deadline: float | None = None,
) -> None:
    """Solve the least cost of every target of poses `rows` whose contribution to the pose's bound is at most
    `value` (`kinematics.srs_sums.listed_target_sums`, the scoring's own sums), and bound those poses by them: a
    pose's bound rests on its few targets of least bound, which the IK of those alone settles, most often above
    `value` (and then the pose is left unscored)."""
    K = object_T_palm.shape[0]
    pick = (_contributions(bounds.least[rows], goals, bounds.metric) <= value) & ~bounds.exact[rows]
    pose, grasp = pick.nonzero(as_tuple=True)
    if not pose.numel():
        return
    cost = problem.cost
    assert isinstance(cost, WeightedDistance)
    targets = (rows[pose] * K + grasp).numpy()
    sums = TargetSums(*(np.empty(targets.shape[0]) for _ in range(5)))
    finished = listed_target_sums(problem.person.arm, shoulder_T(problem, poses), object_T_palm,
                                  problem.swivel_samples, (cost.rest, cost.weights, cost.scale), problem.rationality,
                                  IK_DTYPE, targets, sums,
                                  lambda: deadline is not None and time.perf_counter() > deadline)  # fmt: skip
    if not finished:
        check_deadline(deadline, "bounding the handover poses")
    bounds.least[rows[pose], grasp] = torch.from_numpy(sums.least) - EXACT_MARGIN
    bounds.exact[rows[pose], grasp] = True
    bounds.pose[rows] = _contributions(bounds.least[rows], goals, bounds.metric).amin(-1)


def _words(mask: np.ndarray) -> np.ndarray:
    """Rows of a bool matrix [n, R] as bit sets [n, W] of uint64 words (bit r of word r // 64)."""
    packed = np.packbits(mask, axis=1, bitorder="little")
    padded = np.zeros((mask.shape[0], -(-packed.shape[1] // 8) * 8), dtype=np.uint8)
    padded[:, : packed.shape[1]] = packed
    return padded.view(np.uint64)


@kernel()
def _by_bound(least, exact, order):  # fmt: skip
    """Per pose u: its targets still to try (bound `least` [U, K] finite, not `exact`) into order[u, :n[u]],
    least bound first to a `BOUND_BUCKETS`-th of the pose's range of bounds, then in grasp order (a counting
    sort: the order only says which targets are tried first, not what is counted); returns n [U]."""
    U, K = least.shape
    count = np.zeros(U, dtype=np.int64)
    bucket = np.empty(K, dtype=np.int64)
    starts = np.empty(BOUND_BUCKETS + 1, dtype=np.int64)
    for u in range(U):
        low, high, n = math.inf, -math.inf, 0
        for k in range(K):
            if math.isfinite(least[u, k]) and not exact[u, k]:
                low, high, n = min(low, least[u, k]), max(high, least[u, k]), n + 1
        count[u] = n
        if n == 0:
            continue
        scale = BOUND_BUCKETS / (high - low) if high > low else 0.0
        starts[:] = 0
        for k in range(K):
            bucket[k] = -1
            if math.isfinite(least[u, k]) and not exact[u, k]:
                bucket[k] = min(int((least[u, k] - low) * scale), BOUND_BUCKETS - 1)
                starts[bucket[k] + 1] += 1
        for b in range(BOUND_BUCKETS):
            starts[b + 1] += starts[b]
        for k in range(K):
            if bucket[k] >= 0:
                order[u, starts[bucket[k]]] = k
                starts[bucket[k]] += 1
    return count


@kernel()
def _pick(order, count, untried, grasp_words, undecided, covering, pose, grasp):  # fmt: skip
    """The targets of this round into pose and grasp [.] (their number returned), each then tried: per pose u,
    down `order` [U, K] (`count` [U] of them), the `untried` [U, K] targets whose grasp (`grasp_words` [K, W])
    frees some robot grasp still `undecided` [U, W]; `covering`: only one that frees some robot grasp that no
    target picked before it frees (the fewest, least bound first, that could decide them all)."""
    W = undecided.shape[1]
    open_ = np.empty(W, dtype=np.uint64)
    picked = 0
    for u in range(order.shape[0]):
        left = np.uint64(0)
        for w in range(W):
            open_[w] = undecided[u, w]
            left |= open_[w]
        for rank in range(count[u]):
            if left == 0:  # nothing left to decide at this pose
                break
            if not untried[u, rank]:
                continue
            k = order[u, rank]
            frees = False
            for w in range(W):
                frees = frees or (grasp_words[k, w] & open_[w]) != 0
            if frees:
                untried[u, rank] = False
                pose[picked], grasp[picked] = u, k
                picked += 1
                if covering:
                    left = np.uint64(0)
                    for w in range(W):
                        open_[w] &= ~grasp_words[k, w]
                        left |= open_[w]
    return picked


@kernel()
def _mark(pose, grasp, has, grasp_words, undecided):  # fmt: skip
    """The robot grasps that the targets (pose, grasp [n]) that `has` [n] a solution free are no longer undecided."""
    for i in range(pose.shape[0]):
        if has[i]:
            for w in range(undecided.shape[1]):
                undecided[pose[i], w] &= ~grasp_words[grasp[i], w]


def available(
    problem: Problem,
    poses: torch.Tensor,
    object_T_palm: torch.Tensor,
    free: torch.Tensor,
    bounds: PoseBounds,
    deadline: float | None = None,
) -> int:
    """How many candidates of the unscored poses leave the person a configuration (a grasp that their robot grasp
    leaves free, `free` [K, R], with a solution), as the full search counts them. In rounds over all the poses at
    once, each solving whether the targets it picks have a solution and marking the robot grasps that those make
    available. The first picks per pose the fewest targets within reach that could decide every robot grasp
    (`_pick`, least bound first: the likeliest to have a solution); each after it, every target within reach
    whose grasp would make some robot grasp still undecided available (a robot grasp with none has to be shown
    so target by target)."""
    rows = (~bounds.scored & torch.isfinite(bounds.pose)).nonzero().squeeze(-1)
    if not rows.numel():
        return 0
    K, R = free.shape
    grasp_words = _words(free.numpy())  # [K, W]
    undecided = _words(np.ones((rows.shape[0], R), dtype=np.bool_))  # [U, W]
    least, exact = bounds.least[rows].numpy(), bounds.exact[rows].numpy()
    solved, grasp = (exact & np.isfinite(least)).nonzero()  # `tighten` found these targets' solutions
    _mark(solved, grasp, np.ones(solved.shape[0], dtype=np.bool_), grasp_words, undecided)
    order = np.empty(least.shape, dtype=np.int64)
    count = _by_bound(least, exact, order)
    untried = np.ones(least.shape, dtype=np.bool_)  # by rank in `order`
    pose, grasp = np.empty(int(count.sum()), dtype=np.int64), np.empty(int(count.sum()), dtype=np.int64)
    base_T_object = shoulder_T(problem, poses[rows])
    rounds = 0
    while True:
        check_deadline(deadline, "counting the available candidates")
        picked = _pick(order, count, untried, grasp_words, undecided, rounds < COVERING_ROUNDS, pose, grasp)
        if not picked:
            break
        has = solvable(problem.person.arm, base_T_object, object_T_palm, problem.swivel_samples, IK_DTYPE,
                       pose[:picked] * K + grasp[:picked],
                       lambda: deadline is not None and time.perf_counter() > deadline)  # fmt: skip
        if has is None:  # stopped: the deadline has passed
            check_deadline(deadline, "counting the available candidates")
        assert has is not None
        _mark(pose[:picked], grasp[:picked], has, grasp_words, undecided)
        rounds += 1
    decided = np.unpackbits(undecided.view(np.uint8), axis=1, bitorder="little")[:, :R]
    return int(rows.shape[0] * R - decided.sum())
