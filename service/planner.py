"""The expected-cost handover planner: score every candidate (robot grasp x handover pose) at once, rank them by
a metric, and check PR2 reachability lazily down the ranking; evaluate any one candidate in full detail.

Human IK runs once per (handover pose, human grasp), never per robot grasp (see `service.metrics`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import torch

from kinematics.numeric_ik import solve_numeric
from kinematics.se3 import invert
from service.conflicts import free_grasps
from service.costs import CostFunction
from service.grasps import GraspSet, discretise
from service.metrics import (
    DTYPE,
    CandidateMetrics,
    GoalCosts,
    candidate_metrics,
    goal_costs,
    ranking,
    reduce_solutions,
)
from service.objects import HandoverObject, matrix_to_pose
from service.scene import HandoverRegion, Person, RobotPlacement
from service.schema import (
    Configuration,
    CostHistogram,
    CostThresholds,
    EvaluateResponse,
    GraspChoice,
    Plan,
    PlanResponse,
    Scores,
)

IK_TARGETS_PER_CHUNK = 16384  # human IK targets per batch while scoring: bounds memory
REACH_BATCH = 64  # candidates per PR2 IK batch down the ranking
# PR2 IK iterations per start: 20 solves 98 % of random reachable poses with 10 starts, 50 solves 99 % at 2.7x the
# time (measured on this machine, 640 poses).
REACH_IK_ITERATIONS = 20
HISTOGRAM_BINS = 20


class PlanningError(ValueError):
    """A request the planner cannot answer (the message says why)."""


class PlanningTimeoutError(RuntimeError):
    """The plan ran past its deadline (checked between batches of work)."""


def _check(deadline: float | None, stage: str) -> None:
    if deadline is not None and time.perf_counter() > deadline:
        raise PlanningTimeoutError(f"the plan exceeded its time budget while {stage}")


@dataclass(frozen=True)
class Problem:
    """Everything a plan depends on. `goals` [G, 4, 4] are `world_T_object` alternatives (G may be 0)."""

    obj: HandoverObject
    goals: torch.Tensor
    goal_names: tuple[str, ...]
    person: Person
    robot: RobotPlacement
    cost: CostFunction
    rationality: float = 10.0
    regrasp_penalty: float = 3.0
    human_resolution: tuple[float, float] = (0.02, math.pi / 8)
    robot_resolution: tuple[float, float] = (0.02, math.pi / 8)
    swivel_samples: int = 16
    clearance: float = 0.01
    thresholds: CostThresholds = field(default_factory=CostThresholds)
    seed: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rationality) and self.rationality >= 0):
            raise PlanningError(f"rationality: expected a finite lambda >= 0, got {self.rationality}")
        if not (math.isfinite(self.regrasp_penalty) and self.regrasp_penalty >= 0):
            raise PlanningError(f"regrasp_penalty: expected a finite cost >= 0, got {self.regrasp_penalty}")
        if self.goals.ndim != 3 or self.goals.shape[1:] != (4, 4) or len(self.goal_names) != self.goals.shape[0]:
            raise PlanningError("goals: expected [G, 4, 4] world_T_object poses with one name each")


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


@dataclass
class Solutions:
    """Human IK solutions of poses x grasps: q [..., K, N, 7], valid and cost [..., K, N]."""

    q: torch.Tensor
    valid: torch.Tensor
    cost: torch.Tensor


def solve_person(problem: Problem, world_T_object: torch.Tensor, object_T_palm: torch.Tensor) -> Solutions:
    """IK of the person's arm for every object pose [P, 4, 4] with every grasp [K, 4, 4] (float32 IK)."""
    shoulder_T_world = invert(problem.person.world_T_shoulder)
    shoulder_T_palm = (shoulder_T_world @ world_T_object)[:, None] @ object_T_palm[None]
    solution = problem.person.arm.inverse(shoulder_T_palm.float(), problem.swivel_samples)
    return Solutions(solution.q, solution.valid, problem.cost(solution.q))


@dataclass
class GoalSolutions:
    """Goal IK of every human grasp at every goal ([K, G, N]) and the per-grasp goal costs."""

    solutions: Solutions
    costs: GoalCosts


def solve_goals(problem: Problem, grasps: Grasps) -> GoalSolutions | None:
    """Goal IK and costs; PlanningError naming any goal that no human grasp reaches."""
    if problem.goals.shape[0] == 0:
        return None
    per_goal = solve_person(problem, problem.goals, grasps.human.object_T_grasp)  # [G, K, N]
    unreachable = [name for name, ok in zip(problem.goal_names, per_goal.valid.any(-1).any(-1), strict=True) if not ok]
    if unreachable:
        raise PlanningError(f"goal(s) {unreachable} out of the person's reach with every human grasp")
    solutions = Solutions(*(t.transpose(0, 1) for t in (per_goal.q, per_goal.valid, per_goal.cost)))
    costs = goal_costs(solutions.cost, solutions.valid, problem.rationality, problem.regrasp_penalty)
    return GoalSolutions(solutions, costs)


def score_candidates(
    problem: Problem, grasps: Grasps, poses: torch.Tensor, goals: GoalSolutions | None, deadline: float | None = None
) -> CandidateMetrics:
    """Metrics [P, R] of every handover pose with every robot grasp: human IK in chunks of poses."""
    K = len(grasps.human)
    chunk = max(1, IK_TARGETS_PER_CHUNK // max(K, 1))
    parts = []
    for pose_chunk in poses.split(chunk):
        _check(deadline, "scoring candidates")
        solutions = solve_person(problem, pose_chunk, grasps.human.object_T_grasp)
        parts.append(reduce_solutions(solutions.cost, solutions.valid, problem.rationality))
    hand = type(parts[0])(*(torch.cat([getattr(p, f) for p in parts]) for f in ("count", "Z", "E", "S", "shift")))
    return candidate_metrics(hand, grasps.free, goals.costs if goals is not None else None)


def reach(problem: Problem, world_T_tool: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Whether the PR2 reaches tool poses [B, 4, 4], and a configuration [B, 7] for each that it does.

    A distance filter first (the tool within the arm's stretched length of the pan axis), then numeric IK
    with fixed iterations, so that a pose's answer does not depend on the rest of its batch.
    """
    arm = problem.robot.arm
    base_T_tool = invert(problem.robot.world_T_base) @ world_T_tool
    near = (base_T_tool[:, :3, 3] - arm.pan_position).norm(dim=-1) <= arm.reach
    ok = torch.zeros(world_T_tool.shape[0], dtype=torch.bool)
    q = torch.zeros(world_T_tool.shape[0], arm.dof, dtype=torch.float64)
    if near.any():
        solution = solve_numeric(
            arm, base_T_tool[near], seed=problem.seed, max_iterations=REACH_IK_ITERATIONS, early_stop=False
        )
        first = solution.valid.to(torch.int8).argmax(-1)
        ok[near] = solution.valid.any(-1)
        q[near] = solution.q[torch.arange(first.shape[0]), first]
    return ok, q


@dataclass
class Search:
    """Every candidate of a problem scored: what `select` ranks, once per metric."""

    grasps: Grasps
    poses: torch.Tensor
    goals: GoalSolutions | None
    metrics: CandidateMetrics
    timings: dict[str, float]


def search(problem: Problem, region: HandoverRegion | None = None, deadline: float | None = None) -> Search:
    """Discretise, solve the goals, and score every candidate (robot grasp x handover pose)."""
    region = region if region is not None else HandoverRegion()
    start = time.perf_counter()
    grasps = discretise_grasps(problem)
    poses = region.poses(problem.person)
    timings = {"discretise": time.perf_counter() - start}
    mark = time.perf_counter()
    goals = solve_goals(problem, grasps)
    timings["goal_ik"] = time.perf_counter() - mark
    mark = time.perf_counter()
    metrics = score_candidates(problem, grasps, poses, goals, deadline)
    timings["score"] = time.perf_counter() - mark
    return Search(grasps, poses, goals, metrics, timings)


def select(
    problem: Problem, scored: Search, metric: str = "expected", top_k: int = 5, deadline: float | None = None
) -> PlanResponse:
    """Rank the scored candidates by `metric`; return the best `top_k` that the PR2 reaches, in full detail."""
    grasps, poses, metrics = scored.grasps, scored.poses, scored.metrics
    timings = dict(scored.timings)
    mark = time.perf_counter()
    order = ranking(metrics, metric)
    R = len(grasps.robot)
    chosen: list[tuple[int, torch.Tensor]] = []
    checked = 0
    for batch in order.split(REACH_BATCH):
        _check(deadline, "checking the PR2's reach")
        p, r = batch // R, batch % R
        ok, q = reach(problem, poses[p] @ grasps.robot.object_T_grasp[r])
        for index, reachable, config in zip(batch.tolist(), ok.tolist(), q, strict=True):
            if len(chosen) == top_k:
                break
            checked += 1
            if reachable:
                chosen.append((index, config))
        if len(chosen) == top_k:
            break
    timings["reach"] = time.perf_counter() - mark

    mark = time.perf_counter()
    plans = []
    for rank, (index, robot_q) in enumerate(chosen, start=1):
        p, r = divmod(index, R)
        scores = Scores(
            feasibility=float(metrics.feasibility[p, r]),
            average_cost=float(metrics.average[p, r]),
            expected_cost=float(metrics.expected[p, r]),
        )
        detail = describe(problem, grasps, scored.goals, poses[p], grasps.robot.object_T_grasp[r], grasps.free[:, r])
        plans.append(
            detail.plan(
                rank=rank,
                robot_grasp=grasps.robot.name(r),
                robot_grasp_index=r,
                robot_q=robot_q.tolist(),
                scores=scores,
            )
        )
    timings["detail"] = time.perf_counter() - mark
    timings["total"] = sum(timings.values())

    available = int(metrics.available.sum())
    reason = None
    if not plans:
        reason = (
            "no candidate leaves the person a configuration at the handover"
            if available == 0
            else f"the PR2 reaches none of the {available} candidates that leave the person a configuration"
        )
    return PlanResponse(
        object=problem.obj.name,
        metric=metric,
        plans=plans,
        human_grasps=len(grasps.human),
        robot_grasps=R,
        handover_poses=poses.shape[0],
        candidates=poses.shape[0] * R,
        available_candidates=available,
        checked_for_reach=checked,
        skipped_unreachable=checked - len(plans),
        reason=reason,
        timings_s=timings,
    )


def plan(
    problem: Problem,
    metric: str = "expected",
    region: HandoverRegion | None = None,
    top_k: int = 5,
    deadline: float | None = None,
) -> PlanResponse:
    """Score every candidate and select the best `top_k` by `metric` that the PR2 reaches, in full detail.

    `deadline` (a `time.perf_counter()` value) raises PlanningTimeoutError once passed, between batches of work.
    """
    return select(problem, search(problem, region, deadline), metric, top_k, deadline)


@dataclass
class Detail:
    """Every configuration of one candidate, with the model's probabilities and expectations."""

    world_T_object: torch.Tensor
    object_T_tool: torch.Tensor
    world_T_tool: torch.Tensor
    handover: list[Configuration]
    goal: list[Configuration]
    choices: list[GraspChoice]
    expected_handover: float
    expected_goal: float
    scores: Scores
    histogram: CostHistogram
    joint_names: list[str]

    def plan(
        self, rank: int, robot_grasp: str, robot_grasp_index: int | None, robot_q: list[float] | None, scores: Scores
    ) -> Plan:
        most_probable = max(self.handover, key=lambda c: c.probability)
        riskiest = max(self.handover, key=lambda c: c.probability * c.cost)
        return Plan(
            rank=rank,
            robot_grasp=robot_grasp,
            robot_grasp_index=robot_grasp_index,
            object_T_tool=matrix_to_pose(self.object_T_tool),
            world_T_object=matrix_to_pose(self.world_T_object),
            world_T_tool=matrix_to_pose(self.world_T_tool),
            robot_joint_names=self.joint_names,
            robot_q=robot_q,
            scores=scores,
            expected_handover_cost=self.expected_handover,
            expected_goal_cost=self.expected_goal,
            expected_total_cost=self.expected_handover + self.expected_goal,
            grasp_distribution=self.choices,
            most_probable=most_probable,
            riskiest=riskiest,
            histogram=self.histogram,
        )


def describe(
    problem: Problem,
    grasps: Grasps,
    goals: GoalSolutions | None,
    world_T_object: torch.Tensor,
    object_T_tool: torch.Tensor,
    free: torch.Tensor,
) -> Detail:
    """Every available configuration of one candidate (the human grasps `free` [K] leaves), with P(q) at the
    handover, P(q | g) at the goals, and the metrics recomputed from them."""
    lam = problem.rationality
    hand = solve_person(problem, world_T_object[None], grasps.human.object_T_grasp)  # [1, K, N]
    valid = hand.valid[0] & free[:, None]
    cost = hand.cost[0].to(DTYPE)
    stats = reduce_solutions(cost[None], valid[None], lam)
    ones = torch.ones(len(grasps.human), 1, dtype=torch.bool)
    metrics = candidate_metrics(stats, ones, goals.costs if goals is not None else None)
    total_Z = float(stats.Z.sum())
    if total_Z == 0:
        raise PlanningError("the candidate leaves the person no configuration at the handover")
    weight = torch.where(valid, torch.exp(-lam * (cost - stats.shift[0])), torch.zeros_like(cost)) / total_Z
    grasp_probability = weight.sum(-1)

    handover = [
        Configuration(
            grasp=grasps.human.name(k),
            grasp_index=k,
            q=hand.q[0, k, n].tolist(),
            cost=float(cost[k, n]),
            probability=float(weight[k, n]),
        )
        for k, n in valid.nonzero().tolist()
    ]
    goal_configurations: list[Configuration] = []
    choices = []
    for k in valid.any(-1).nonzero().squeeze(-1).tolist():
        grasp_cost = torch.where(valid[k], cost[k], torch.inf)
        best = int(grasp_cost.argmin())
        expected_goal = goal_count = None
        if goals is not None:
            expected_goal = float(goals.costs.expected[k])
            goal_count = int(goals.costs.count[k])
            goal_configurations += _goal_configurations(problem, grasps, goals, k)
        choices.append(
            GraspChoice(
                grasp=grasps.human.name(k),
                grasp_index=k,
                probability=float(grasp_probability[k]),
                configurations=int(valid[k].sum()),
                best_q=hand.q[0, k, best].tolist(),
                best_cost=float(cost[k, best]),
                expected_handover_cost=float(stats.E[0, k] / stats.Z[0, k])
                if stats.Z[0, k] > 0
                else float(cost[k, best]),
                expected_goal_cost=expected_goal,
                goal_configurations=goal_count,
                regrasp=goal_count == 0,
            )
        )
    choices.sort(key=lambda c: -c.probability)
    return Detail(
        world_T_object=world_T_object,
        object_T_tool=object_T_tool,
        world_T_tool=world_T_object @ object_T_tool,
        handover=handover,
        goal=goal_configurations,
        choices=choices,
        expected_handover=float(metrics.expected_handover[0, 0]),
        expected_goal=float(metrics.expected_goal[0, 0]),
        scores=Scores(
            feasibility=float(metrics.feasibility[0, 0]),
            average_cost=float(metrics.average[0, 0]),
            expected_cost=float(metrics.expected[0, 0]),
        ),
        histogram=histogram(cost[valid], problem.thresholds),
        joint_names=problem.robot.arm.joint_names,
    )


def _goal_configurations(problem: Problem, grasps: Grasps, goals: GoalSolutions, k: int) -> list[Configuration]:
    """Goal configurations of grasp k at every goal, with P(q | g) normalised over all of them."""
    valid = goals.solutions.valid[k]  # [G, N]
    cost = goals.solutions.cost[k].to(DTYPE)
    if not valid.any():
        return []
    shift = cost[valid].min()
    weight = torch.where(valid, torch.exp(-problem.rationality * (cost - shift)), torch.zeros_like(cost))
    weight = weight / weight.sum()
    return [
        Configuration(
            grasp=grasps.human.name(k),
            grasp_index=k,
            q=goals.solutions.q[k, g, n].tolist(),
            cost=float(cost[g, n]),
            probability=float(weight[g, n]),
            goal_index=g,
        )
        for g, n in valid.nonzero().tolist()
    ]


def histogram(costs: torch.Tensor, thresholds: CostThresholds) -> CostHistogram:
    """Histogram of configuration costs and the great / OK / bad counts."""
    top = max(float(costs.max()) if costs.numel() else 0.0, 1.5 * thresholds.bad, 1e-9)
    counts = torch.histc(costs.to(DTYPE), bins=HISTOGRAM_BINS, min=0.0, max=top)
    great = int((costs < thresholds.great).sum())
    bad = int((costs > thresholds.bad).sum())
    return CostHistogram(
        edges=torch.linspace(0.0, top, HISTOGRAM_BINS + 1, dtype=DTYPE).tolist(),
        counts=[int(c) for c in counts.tolist()],
        great=great,
        ok=int(costs.numel()) - great - bad,
        bad=bad,
        thresholds=thresholds,
    )


def evaluate(problem: Problem, world_T_object: torch.Tensor, object_T_tool: torch.Tensor) -> EvaluateResponse:
    """One candidate in full detail (any object and tool pose, not only grid ones)."""
    grasps = discretise_grasps(problem)
    free = free_grasps(grasps.human.object_T_grasp, object_T_tool[None], problem.person.arm.hand, problem.clearance)
    goals = solve_goals(problem, grasps)
    try:
        detail = describe(problem, grasps, goals, world_T_object, object_T_tool, free[:, 0])
    except PlanningError as error:
        return EvaluateResponse(
            object=problem.obj.name,
            plan=None,
            reason=str(error),
            handover_configurations=[],
            goal_configurations=[],
            regrasp_penalty=problem.regrasp_penalty,
        )
    ok, q = reach(problem, (world_T_object @ object_T_tool)[None])
    plan_summary = detail.plan(
        rank=1,
        robot_grasp="given",
        robot_grasp_index=None,
        robot_q=q[0].tolist() if ok[0] else None,
        scores=detail.scores,
    )
    return EvaluateResponse(
        object=problem.obj.name,
        plan=plan_summary,
        reason=None if ok[0] else "the PR2 cannot reach this tool pose",
        handover_configurations=detail.handover,
        goal_configurations=detail.goal,
        regrasp_penalty=problem.regrasp_penalty,
    )
