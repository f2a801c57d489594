"""The expected-cost handover planner: score every candidate (robot grasp x handover pose) at once, rank them by
a metric, and check PR2 reachability lazily down the ranking; evaluate any one candidate in full detail.

Human IK runs once per (handover pose, human grasp), never per robot grasp (see `service.core.metrics`), in
chunks of at most `service.core.problem.IK_SOLUTIONS_PER_CHUNK` solutions. `deadline` (a `time.perf_counter()`
value of the computing process) is checked between chunks of every phase: goal IK, scoring, the PR2's reach
(between batches) and the detail of each plan.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import torch

from kinematics.pr2_ik import farthest_from_limits, solve_pr2
from kinematics.se3 import invert
from service.core import bounds as bounded
from service.core.collision import robot_clear
from service.core.conflicts import free_grasps
from service.core.costs import WeightedDistance
from service.core.detail import Detail, describe
from service.core.errors import PlanningError
from service.core.grasps import GraspSet, discretise
from service.core.masking import cost_bounds, masked_metrics
from service.core.metrics import (
    DTYPE,
    CandidateMetrics,
    GraspStats,
    candidate_metrics,
    ranking,
    reduce_solutions,
    reduce_targets,
)
from service.core.problem import (
    GoalSolutions,
    Problem,
    check_deadline,
    fill,
    per_chunk,
    solve_goals,
    solve_person,
    solve_person_targets,
    sum_person,
)
from service.core.scene import HandoverRegion
from service.core.transfer import handover_transfer, with_transfer

REACH_BATCH = 64  # candidates per PR2 IK batch down the ranking
# The most candidates per PR2 IK batch below a cost bound (`select`): there may be thousands to check, and the
# closed form's refinement costs per step, not per pose (4,096 poses: 2.5 s in batches of 64, 0.6 s of 1,024).
POOL_BATCH = 1024


def _check(deadline: float | None, stage: str) -> None:
    check_deadline(deadline, stage)


@dataclass
class Grasps:
    """The discretised grasps of a problem and which human grasps each robot grasp leaves free."""

    human: GraspSet
    robot: GraspSet
    free: torch.Tensor  # [K, R]


def discretise_grasps(problem: Problem) -> Grasps:
    human = discretise(problem.obj.human_tsrs, problem.human_resolution)
    robot = discretise(problem.obj.robot_tsrs, problem.robot_resolution)
    free = free_grasps(human.object_T_grasp, robot.object_T_grasp, problem.person.arm.hand, problem.clearance)
    return Grasps(human, robot, free)


def score_candidates(
    problem: Problem, grasps: Grasps, poses: torch.Tensor, goals: GoalSolutions | None, deadline: float | None = None
) -> tuple[CandidateMetrics, GraspStats]:
    """Metrics [P, R] of every handover pose with every robot grasp, and the handover stats [P, K] of each (pose,
    human grasp) they come from. For the weighted-distance cost, straight from the IK (`sum_person`); for any
    other cost, or with the transfer (which needs every configuration), human IK in chunks of poses, each of at
    most `IK_SOLUTIONS_PER_CHUNK` solutions (or one pose)."""
    transfer = goals is not None and problem.transfer_weight > 0
    if not transfer and isinstance(problem.cost, WeightedDistance):
        hand = sum_person(problem, poses, grasps.human.object_T_grasp, deadline)
        return candidate_metrics(hand, grasps.free, goals.costs if goals is not None else None), hand
    P, K = poses.shape[0], len(grasps.human)
    chunk = per_chunk(K * problem.solutions_per_target)
    count, Z, E, S = (torch.zeros(P, K, dtype=DTYPE) for _ in range(4))
    least = torch.full((P, K), torch.inf, dtype=DTYPE)
    hand = GraspStats(count, Z, E, S, least, shift=torch.zeros(P, dtype=DTYPE))
    transfers = torch.zeros(P, K, dtype=DTYPE) if transfer else None
    for start in range(0, P, chunk):  # each chunk's sums written into `hand` (see `fill`)
        _check(deadline, "scoring candidates")
        rows = slice(start, min(start + chunk, P))
        if transfers is not None and goals is not None:  # it needs every configuration (service.core.transfer)
            solutions = solve_person(problem, poses[rows], grasps.human.object_T_grasp)
            part = reduce_solutions(solutions.cost, solutions.valid, problem.rationality)
            transfers[rows] = handover_transfer(problem, solutions, goals, part.shift)
        else:
            targets = solve_person_targets(problem, poses[rows], grasps.human.object_T_grasp)
            shape = (rows.stop - start, K)
            part = reduce_targets(targets.cost, targets.valid, targets.target, shape, problem.rationality)
        fill(hand, part, rows)
    metrics = candidate_metrics(hand, grasps.free, goals.costs if goals is not None else None)
    if transfers is not None:
        metrics = with_transfer(metrics, hand, transfers, grasps.free, problem.transfer_weight)
    return metrics, hand


def reach(problem: Problem, world_T_tool: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Whether the PR2 reaches tool poses [B, 4, 4], a configuration [B, 7] for each that it does, and [B] which
    it reaches only closer than `body_clearance` to the person's body.

    A distance filter first (the tool within the arm's stretched length of the pan axis), then the closed form
    over sampled upper-arm roll angles (`kinematics.pr2_ik`; each pose's answer is its own, whatever its batch),
    keeping, of the solutions clear of the person's body (`service.core.collision`; all of them when
    `body_clearance` is None), the one farthest from the joint limits.
    """
    arm = problem.robot.arm
    base_T_tool = invert(problem.robot.world_T_base) @ world_T_tool
    near = (base_T_tool[:, :3, 3] - arm.pan_position).norm(dim=-1) <= arm.reach
    ok = torch.zeros(world_T_tool.shape[0], dtype=torch.bool)
    blocked = torch.zeros_like(ok)
    q = torch.zeros(world_T_tool.shape[0], arm.dof, dtype=torch.float64)
    if near.any():
        solution = solve_pr2(arm, base_T_tool[near])
        if problem.body_clearance is not None:
            reached = solution.valid.any(-1)
            solution = replace(solution, valid=robot_clear(problem, solution.q, solution.valid))
            blocked[near] = reached & ~solution.valid.any(-1)
        ok[near], q[near] = farthest_from_limits(arm, solution)
    return ok, q, blocked


@dataclass
class Search:
    """The candidates of a problem scored: what `select` ranks, once per metric, and the handover stats `hand`
    [P, K] of each (handover pose, human grasp) (counts, sums and least costs: what bounds the search under the
    body checks). Every candidate, unless `bounds` is set: then only the poses it marks scored, and `select`
    scores more as it needs them (`service.core.bounds`)."""

    grasps: Grasps
    poses: torch.Tensor
    goals: GoalSolutions | None
    metrics: CandidateMetrics
    hand: GraspStats
    timings: dict[str, float]
    bounds: bounded.PoseBounds | None = None

    @property
    def candidates(self) -> int:
        return self.poses.shape[0] * len(self.grasps.robot)

    def score_below(self, problem: Problem, value: float, deadline: float | None) -> bool:
        """Score every pose not yet scored that may hold a candidate scoring at most `value` (its time added to
        `timings["score"]`); whether any was."""
        if self.bounds is None:
            return False
        start = time.perf_counter()
        goals = self.goals.costs if self.goals is not None else None
        more = bounded.score_below(problem, self.poses, self.grasps.human.object_T_grasp, self.grasps.free, goals,
                                   value, self.metrics, self.hand, self.bounds, deadline)  # fmt: skip
        self.timings["score"] += time.perf_counter() - start
        return more

    def available(self, problem: Problem, deadline: float | None) -> int:
        """How many candidates leave the person a configuration at the handover."""
        count = int(self.metrics.available.sum())
        if self.bounds is None:
            return count
        free = self.grasps.free
        return count + bounded.available(problem, self.poses, self.grasps.human.object_T_grasp, free, self.bounds,
                                         deadline)  # fmt: skip


def _prepare(
    problem: Problem, region: HandoverRegion, deadline: float | None
) -> tuple[Grasps, torch.Tensor, GoalSolutions | None, dict[str, float]]:
    """The grasps, handover poses and goal solutions of a search, and their timings."""
    start = time.perf_counter()
    grasps = discretise_grasps(problem)
    poses = region.poses(problem.person)
    timings = {"discretise": time.perf_counter() - start}
    mark = time.perf_counter()
    goals = solve_goals(problem, grasps.human, deadline)
    timings["goal_ik"] = time.perf_counter() - mark
    return grasps, poses, goals, timings


def search(problem: Problem, region: HandoverRegion, deadline: float | None = None) -> Search:
    """Discretise, solve the goals, and score every candidate (robot grasp x handover pose)."""
    grasps, poses, goals, timings = _prepare(problem, region, deadline)
    mark = time.perf_counter()
    metrics, hand = score_candidates(problem, grasps, poses, goals, deadline)
    timings["score"] = time.perf_counter() - mark
    return Search(grasps, poses, goals, metrics, hand, timings)


def bounded_search(problem: Problem, region: HandoverRegion, metric: str, deadline: float | None = None) -> Search:
    """`search` for `select` by one cost metric (where `bounds.applies`): the poses of least bound scored, the
    rest left for `select` to score as it needs them."""
    grasps, poses, goals, timings = _prepare(problem, region, deadline)
    goal_costs = goals.costs if goals is not None else None
    mark = time.perf_counter()
    metrics, hand, pose_bounds = bounded.bounded_search(
        problem, poses, grasps.human.object_T_grasp, grasps.free, goal_costs, metric, deadline
    )
    timings["score"] = time.perf_counter() - mark
    return Search(grasps, poses, goals, metrics, hand, timings, pose_bounds)


@dataclass
class Ranked:
    """A candidate the PR2 reaches: handover pose `pose_index`, robot grasp `robot_grasp_index`, a PR2
    configuration `robot_q` [7], and the candidate in full."""

    pose_index: int
    robot_grasp_index: int
    robot_q: torch.Tensor
    detail: Detail


@dataclass
class Selection:
    """The best candidates by `metric` that the PR2 reaches, and how the search went (`reason` says why when
    there are none)."""

    metric: str
    ranked: list[Ranked]
    available: int
    checked: int
    reason: str | None
    timings: dict[str, float]


@dataclass
class _Found:
    """The candidates re-scored so far: flat indices, PR2 configurations and scores (lower is better), under the
    body checks each one's person configurations clear of the PR2 ([K, N], what its detail needs), and how many
    candidates were checked and how many the PR2 reaches only too close to the person's body."""

    indices: list[torch.Tensor] = field(default_factory=list)
    q: list[torch.Tensor] = field(default_factory=list)
    score: list[torch.Tensor] = field(default_factory=list)
    clear: list[torch.Tensor] = field(default_factory=list)
    checked: int = 0
    blocked: int = 0

    @property
    def count(self) -> int:
        return sum(score.shape[0] for score in self.score)

    def kth(self, top_k: int) -> float:
        """The `top_k`-th best score found (inf while fewer are)."""
        return float(torch.cat(self.score).sort().values[top_k - 1]) if self.count >= top_k else torch.inf

    def settled(self, top_k: int, bound: float) -> bool:
        """Whether `top_k` were found and the `top_k`-th ranks at least as well as `bound`."""
        return self.count >= top_k and self.kth(top_k) <= bound

    def prune(self, top_k: int) -> None:
        """Keep the best `top_k` found so far only, in the order they were found (no later one can rank between
        them and the rest): the clear configurations of every candidate re-scored would otherwise pile up."""
        if self.count <= top_k:
            return
        keep = torch.cat(self.score).sort(stable=True).indices[:top_k].sort().values
        self.indices, self.q, self.score = ([torch.cat(part)[keep]] for part in (self.indices, self.q, self.score))
        if self.clear:
            self.clear = [torch.cat(self.clear)[keep]]

    def best(self, top_k: int) -> tuple[torch.Tensor, torch.Tensor, list[torch.Tensor | None]]:
        """The best `top_k`'s flat indices, PR2 configurations and clear configurations (None without the body
        checks; ties in the order they were found)."""
        if not self.count:
            return torch.zeros(0, dtype=torch.long), torch.zeros(0, 7, dtype=torch.float64), []
        order = torch.cat(self.score).sort(stable=True).indices[:top_k]
        clear = list(torch.cat(self.clear)[order]) if self.clear else [None] * order.shape[0]
        return torch.cat(self.indices)[order], torch.cat(self.q)[order], clear


Remake = Callable[[], tuple[torch.Tensor, torch.Tensor | None]]


def _walk(
    problem: Problem,
    scored: Search,
    metric: str,
    top_k: int,
    order: torch.Tensor,
    bound: torch.Tensor | None,
    found: _Found,
    deadline: float | None,
    batch_size: int,
    group_size: int,
    remake: Remake | None = None,
    cap: float = torch.inf,
) -> torch.Tensor:
    """Check candidates `order` (flat indices p * R + r) in batches down it (`REACH_BATCH`, then four times as
    many each time, up to `batch_size`), until `top_k` found rank at least as well as the next one's `bound` (lower
    is better; None: until `top_k` are found): the PR2's reach, and with `body_clearance` set, each reached
    candidate re-scored without the person's configurations near the PR2 (`group_size` at a time, best first; a
    candidate left with none drops out). Returns the order walked.

    In a bounded search `remake` makes (order, bound) anew: a ranking by score (bound None) or a pool by bound,
    which take in every candidate valued below `cap`. Before each batch, every pose that may hold a candidate
    valued at most the one after the batch (`cap` where there is none) is scored, and the order made anew if any
    was: a new candidate is valued above that one, so what was walked stays as it was, and so does the batch and
    the one after it."""
    grasps, poses = scored.grasps, scored.poses
    R = len(grasps.robot)
    sign = -1.0 if metric == "feasibility" else 1.0
    score = getattr(scored.metrics, metric).flatten()
    start, size = 0, REACH_BATCH
    while True:
        if remake is not None:
            after = start + size
            value = (bound[after] if bound is not None else score[order[after]]) if after < order.shape[0] else cap
            if scored.score_below(problem, min(float(value), cap), deadline):
                order, bound = remake()
                continue
        if start >= order.shape[0]:
            break
        _check(deadline, "checking the PR2's reach")
        batch = order[start : start + size]
        p, r = batch // R, batch % R
        ok, q, hit_body = reach(problem, poses[p] @ grasps.robot.object_T_grasp[r])
        found.blocked += int(hit_body.sum())
        hits = ok.nonzero().squeeze(-1)
        unmasked = problem.body_clearance is None
        for group in [hits[: top_k - found.count]] if unmasked else hits.split(group_size):
            if not group.numel():
                continue
            if unmasked:
                keep, value = torch.ones_like(group, dtype=torch.bool), sign * score[batch[group]]
            else:
                free = grasps.free[:, r[group]].T
                masked = masked_metrics(
                    problem, grasps.human.object_T_grasp, free, scored.goals, poses[p[group]], q[group]
                )
                keep, value = masked.metrics.available[:, 0], sign * getattr(masked.metrics, metric)[:, 0]
                found.clear.append(masked.clear[keep])
            found.indices.append(batch[group][keep])
            found.q.append(q[group][keep])
            found.score.append(value[keep])
            found.prune(top_k)
            following = start + int(group[-1]) + 1
            upcoming = float(bound[following]) if bound is not None and following < order.shape[0] else torch.inf
            if found.settled(top_k, upcoming):
                found.checked += following - start
                return order
        found.checked += batch.shape[0]
        start, size = start + batch.shape[0], min(4 * size, batch_size)
    return order


def select(problem: Problem, scored: Search, metric: str, top_k: int, deadline: float | None = None) -> Selection:
    """Rank the scored candidates by `metric`; the best `top_k` that the PR2 reaches, in full detail.

    Without `body_clearance`, the first `top_k` down the ranking that the PR2 reaches. With it, a candidate's
    metrics depend on the PR2's configuration there (`reach` keeps those clear of the person's body, and the
    person's configurations closer than the clearance to the PR2 leave Q), and the search is exact by bounds
    (`service.core.masking`): the candidates are re-scored down the unmasked ranking, for feasibility until the
    `top_k`-th found is at least the next one's unmasked feasibility (its bound). For the cost metrics, once
    `top_k` are found, every candidate whose cost bound is below the `top_k`-th found cost is checked too, in the
    order of the bounds, until the `top_k`-th found is at most the next bound.
    """
    grasps, poses = scored.grasps, scored.poses
    if scored.bounds is not None and scored.bounds.metric != metric:
        raise ValueError(f"metric: this search is bounded for {scored.bounds.metric!r}, not {metric!r}")
    timings = dict(scored.timings)
    mark = time.perf_counter()
    R = len(grasps.robot)
    order = ranking(scored.metrics, metric)
    found = _Found()
    bounded_search = scored.bounds is not None
    remake: Remake | None
    if metric == "feasibility" and problem.body_clearance is not None:
        bound = -scored.metrics.feasibility.flatten()[order]
        _walk(problem, scored, metric, top_k, order, bound, found, deadline, REACH_BATCH, top_k)
    else:

        def by_score() -> tuple[torch.Tensor, torch.Tensor | None]:
            return ranking(scored.metrics, metric), None

        remake = by_score if bounded_search else None
        order = _walk(problem, scored, metric, top_k, order, None, found, deadline, REACH_BATCH, top_k, remake)
    if metric != "feasibility" and problem.body_clearance is not None and found.count >= top_k:
        kth = found.kth(top_k)
        goals = scored.goals.costs if scored.goals is not None else None
        seen = torch.zeros(poses.shape[0] * R, dtype=torch.bool)
        seen[order[: found.checked]] = True

        def by_bound() -> tuple[torch.Tensor, torch.Tensor | None]:
            pool, pool_bound = cost_bounds(scored.hand, grasps.free, goals, metric, kth)
            unseen = ~seen[pool]
            pool, pool_bound = pool[unseen], pool_bound[unseen]
            rising = pool_bound.sort(stable=True).indices
            return pool[rising], pool_bound[rising]

        pool, pool_bound = by_bound()
        remake = by_bound if bounded_search else None
        _walk(problem, scored, metric, top_k, pool, pool_bound, found, deadline, POOL_BATCH, REACH_BATCH, remake, kth)
    blocked, checked = found.blocked, found.checked
    timings["reach"] = time.perf_counter() - mark
    if scored.bounds is not None:  # the poses scored on the way are the scoring's
        lazily = scored.timings["score"] - timings["score"]
        timings["score"] += lazily
        timings["reach"] -= lazily

    mark = time.perf_counter()
    indices, configurations, clear = found.best(top_k)
    pose_of = [index // R for index in indices.tolist()]
    described: dict[int, Ranked] = {}
    person, person_at = None, -1
    for rank in sorted(range(len(pose_of)), key=pose_of.__getitem__):  # a pose's plans together: its IK once
        _check(deadline, "describing the plans")
        p, r = divmod(int(indices[rank]), R)
        if p != person_at:
            person, person_at = solve_person(problem, poses[p][None], grasps.human.object_T_grasp), p
        tool, robot_q = grasps.robot.object_T_grasp[r], configurations[rank]
        free = grasps.free[:, r]
        detail = describe(problem, grasps.human, scored.goals, poses[p], tool, free, robot_q, clear[rank], person)
        described[rank] = Ranked(p, r, robot_q, detail)
    ranked = [described[rank] for rank in range(len(pose_of))]
    timings["detail"] = time.perf_counter() - mark
    mark = time.perf_counter()
    available = scored.available(problem, deadline)
    if scored.bounds is not None:
        timings["available"] = time.perf_counter() - mark
    timings["total"] = sum(timings.values())

    reason = None
    if not ranked:
        if available == 0:
            reason = "no candidate leaves the person a configuration at the handover"
        else:
            reason = f"the PR2 reaches none of the {available} candidates that leave the person a configuration"
            if blocked:
                reason += (
                    f" ({blocked} of them only closer than the body clearance of {problem.body_clearance} m to the "
                    "person's body)"
                )
            elif problem.body_clearance is not None and checked:
                reason = (
                    f"of the {available} candidates that leave the person a configuration, none that the PR2 "
                    f"reaches leaves one clear of the PR2's arm by the body clearance of {problem.body_clearance} m"
                )
    return Selection(metric, ranked, available, checked, reason, timings)


def plan(
    problem: Problem, region: HandoverRegion, metric: str, top_k: int, deadline: float | None = None
) -> tuple[Search, Selection]:
    """Score the candidates and select the best `top_k` by `metric` that the PR2 reaches, in full detail: by the
    bounded search where it applies (`service.core.bounds`: the same plans, fewer poses scored), else every one.

    `deadline` (a `time.perf_counter()` value) raises PlanningTimeoutError once passed, between batches of work.
    """
    if bounded.applies(problem, metric, problem.goals.shape[0] > 0):
        scored = bounded_search(problem, region, metric, deadline)
    else:
        scored = search(problem, region, deadline)
    return scored, select(problem, scored, metric, top_k, deadline)


@dataclass
class Evaluation:
    """One candidate in full (`detail` None, and `reason` why, if it leaves the person no configuration), and a
    PR2 configuration `robot_q` where the PR2 reaches it."""

    detail: Detail | None
    robot_q: torch.Tensor | None
    reason: str | None


def evaluate(
    problem: Problem, world_T_object: torch.Tensor, object_T_tool: torch.Tensor, deadline: float | None = None
) -> Evaluation:
    """One candidate in full detail (any object and tool pose, not only grid ones); `deadline` as in `plan`. Where
    the PR2 reaches it, the person's configurations closer than `body_clearance` to the PR2 have left Q."""
    grasps = discretise_grasps(problem)
    free = free_grasps(grasps.human.object_T_grasp, object_T_tool[None], problem.person.arm.hand, problem.clearance)
    goals = solve_goals(problem, grasps.human, deadline)
    _check(deadline, "checking the PR2's reach")
    ok, q, blocked = reach(problem, (world_T_object @ object_T_tool)[None])
    robot_q = q[0] if ok[0] else None
    _check(deadline, "describing the candidate")
    try:
        detail = describe(problem, grasps.human, goals, world_T_object, object_T_tool, free[:, 0], robot_q)
    except PlanningError as error:
        return Evaluation(None, robot_q, str(error))
    if ok[0]:
        return Evaluation(detail, robot_q, None)
    if blocked[0]:
        reason = f"the PR2 reaches this tool pose only closer than {problem.body_clearance} m to the person's body"
        return Evaluation(detail, None, reason)
    return Evaluation(detail, None, "the PR2 cannot reach this tool pose")
