"""Admission: how big a request is, counted from its TSR bounds without building any grid or tensor, and the
server's limits on it. Plain arithmetic, so that a server refuses an oversized request before any work.

Besides the search's size (grasps, poses, candidates, human IK targets) the count covers what drives time and
memory: the human IK solutions of every phase (targets x solutions per target, which grows with the swivel
samples), the configurations an evaluation lists, and an estimate of the request's peak memory, calibrated by
measuring the peak RSS increase of real requests (see `estimate_memory_mb`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cache

from kinematics.human import HumanArm
from kinematics.srs_ik import solutions_per_target
from kinematics.tsr import grid_counts
from service.core.problem import per_chunk
from service.runtime.errors import LimitError
from service.runtime.problems import object_spec
from service.runtime.settings import LimitSettings, Settings
from service.wire import EvaluateRequest, ObjectSpec, ProblemSpec, RegionSpec, Resolution, TSRSpec, WeightedDistanceCost

ONE_POSE = RegionSpec(counts=(1, 1, 1), orientations=1)  # the region of an evaluation

# Peak RSS increase of a request, bytes per unit: upper bounds fitted to the peak RSS increase of real requests
# (one torch thread, one fresh process each, `benchmarks/memory.py`; the default plan, up to 256 swivel samples,
# up to 2,112 human grasps, up to 3,000 goals, up to 457,000 candidates, evaluations listing up to 58,000
# configurations). The peak is what the request keeps (the goal solutions) plus its largest phase.
BASE_BYTES = 24 * 2**20  # the problem, grids, the PR2's IK batches, the response's frame
IK_BATCH_BYTES = 200  # per human IK solution of one batch: the closed form, its cost, the float64 reductions
GOAL_SOLUTION_BYTES = 40  # per goal IK solution, kept for the whole request (q, valid, cost)
POSE_GRASP_BYTES = 48  # per (handover pose, human grasp): the reduced sums
SHIFT_BYTES = 16  # per (handover pose, human grasp) summed straight from the IK: moving the sums to one shift
# per (handover pose, human grasp) of a search summed straight from the IK, which may be bounded
# (`service.core.bounds`): the least-cost bounds and which are solved, the unscored poses' existence rounds (their
# order, masks), and the targets `tighten` solves (their indices and sums: at most every target, once)
BOUND_BYTES = 112
# per human IK solution of one batch of candidates re-scored under the body checks (the person's IK at their poses,
# copied per candidate, the arm's capsules, the float64 reductions): measured 240-300 (mug, top 50 by average cost)
MASK_BATCH_BYTES = 400
CANDIDATE_BYTES = 160  # per candidate: the metrics [P, R], their products and the ranking
GRASP_PAIR_BYTES = 320  # per (human grasp, robot grasp): the conflict test's sphere distances
DETAIL_ROW_BYTES = 64  # per configuration of a plan kept in full (q, cost, P(q), its grasp), K x N a plan
GOAL_ROW_BYTES = 48  # per goal configuration an evaluation weighs (P(q | g) in float64) before listing it
LISTED_ROW_BYTES = 3000  # per configuration turned into a wire model and JSON (measured 2,300, +the HTTP body)


def grid_points(tsr: TSRSpec, resolution: Resolution) -> int:
    """Points of a TSR's deterministic grid at `resolution`, without building it."""
    return math.prod(grid_counts(tsr.Bw, [resolution.metres] * 3 + [resolution.radians] * 3))


@cache
def ik_solutions_per_target(side: str, swivel_samples: int) -> int:
    """N of the person's closed-form IK: the swivel samples times the elbow branches the joint limits allow."""
    return solutions_per_target(HumanArm(side=side).geometry, swivel_samples)


@dataclass(frozen=True)
class SearchSize:
    """Grasps, handover poses, candidates (poses x robot grasps) and human IK targets of a search; its goals,
    plans described in full, human IK solutions per target and in all, the configurations an evaluation lists
    and the estimated peak memory (MB), with its terms (MB: the base, the goal solutions, the largest phase)."""

    human_grasps: int
    robot_grasps: int
    handover_poses: int
    candidates: int
    human_ik_targets: int
    goals: int = 0
    described: int = 0
    solutions_per_target: int = 0
    ik_solutions: int = 0
    listed_configurations: int = 0
    summed: bool = False  # the handover IK summed as it is solved (weighted distance, no transfer): no batches
    body_checks: bool = False  # a plan's reached candidates re-scored under the body checks (`body_clearance`)
    memory_mb: int = 0
    memory_terms: tuple[tuple[str, int], ...] = ()


def search_size(spec: ProblemSpec, obj: ObjectSpec, region: RegionSpec) -> SearchSize:
    """The size of a search over `region` (an evaluation, an `EvaluateRequest`, is a region of one pose that
    lists every configuration)."""
    human = sum(grid_points(t, spec.human_resolution) for t in obj.human_grasps)
    robot = sum(grid_points(t, spec.robot_resolution) for t in obj.robot_grasps)
    nx, ny, nz = region.counts
    poses = nx * ny * nz * region.orientations
    goals = len(spec.goals)
    evaluation = isinstance(spec, EvaluateRequest)
    described = 1 if evaluation else min(int(getattr(spec, "top_k", 1)), poses * robot)
    N = ik_solutions_per_target(spec.person.side, spec.swivel_samples)
    listed = human * N * (1 + goals) if evaluation else 0
    size = SearchSize(
        human_grasps=human,
        robot_grasps=robot,
        handover_poses=poses,
        candidates=poses * robot,
        human_ik_targets=poses * human + human * goals,
        goals=goals,
        described=described,
        solutions_per_target=N,
        ik_solutions=(poses + goals + described) * human * N,
        listed_configurations=listed,
        summed=isinstance(spec.cost, WeightedDistanceCost) and spec.transfer_weight == 0,
        body_checks=not evaluation and spec.body_clearance is not None,
    )
    terms = memory_terms(size)
    return replace(
        size,
        memory_mb=math.ceil(sum(value for _, value in terms) / 2**20),
        memory_terms=tuple((what, math.ceil(value / 2**20)) for what, value in terms),
    )


def memory_terms(size: SearchSize) -> list[tuple[str, int]]:
    """The estimated peak memory of a request, bytes, as what it keeps throughout (the goal IK solutions) and its
    largest phase: the grasp conflicts; human IK (goal IK and scoring in batches of at most
    `service.core.problem.IK_SOLUTIONS_PER_CHUNK` solutions, one pose or goal at least; the handover IK in none
    where it is summed as it is solved) beside the per-pose sums; the candidates' metrics and ranking, and beside
    them, under the body checks, one batch of the candidates re-scored (at most `IK_SOLUTIONS_PER_CHUNK`
    solutions, one candidate at least); the plans' detail (one pose's IK each, the configurations each plan keeps,
    one plan's configurations listed at a time; an evaluation lists every configuration)."""
    K, R, P, G, N = size.human_grasps, size.robot_grasps, size.handover_poses, size.goals, size.solutions_per_target
    one_pose = K * N
    chunk = per_chunk(one_pose)
    batch = max(0 if size.summed else min(P, chunk), min(G, chunk), 1) * one_pose
    sums = (POSE_GRASP_BYTES + (SHIFT_BYTES if size.summed else 0)) * P * K
    bounded = BOUND_BYTES if size.summed else 0
    if G:
        batch = max(batch, min(K, per_chunk(G * N)) * G * N)  # the goals' costs, in chunks of grasps
    rows = size.listed_configurations or one_pose
    detail = IK_BATCH_BYTES * one_pose + DETAIL_ROW_BYTES * size.described * one_pose + LISTED_ROW_BYTES * rows
    if size.listed_configurations:
        detail += GOAL_ROW_BYTES * G * one_pose
    phases = [
        ("grasp conflicts", GRASP_PAIR_BYTES * K * R),
        ("human IK batches", IK_BATCH_BYTES * batch + sums),
        ("candidates", CANDIDATE_BYTES * size.candidates + (POSE_GRASP_BYTES + bounded) * P * K),
        (
            "candidates re-scored under the body checks",
            CANDIDATE_BYTES * size.candidates
            + (POSE_GRASP_BYTES + bounded) * P * K
            + (MASK_BATCH_BYTES * max(min(size.candidates, chunk), 1) * one_pose if size.body_checks else 0),
        ),
        ("plan details" if not size.listed_configurations else "listed configurations", detail),
    ]
    return [
        ("base", BASE_BYTES),
        ("goal solutions", GOAL_SOLUTION_BYTES * G * one_pose),
        max(phases, key=lambda t: t[1]),
    ]


def check_limits(size: SearchSize, limits: LimitSettings) -> None:
    """LimitError for the first of the limits that `size` exceeds."""
    poses, robot, human, goals = size.handover_poses, size.robot_grasps, size.human_grasps, size.goals
    N = size.solutions_per_target
    swivel = f"{N:,} solutions each"
    terms = " + ".join(f"{what} {mb:,} MB" for what, mb in size.memory_terms)
    checks = (
        ("max_candidates", size.candidates, "candidates", f"{poses:,} handover poses x {robot:,} robot grasps"),
        ("max_human_ik_targets", size.human_ik_targets, "human IK targets", f"{human:,} human grasps"),
        (
            "max_ik_solutions",
            size.ik_solutions,
            "human IK solutions",
            f"({poses:,} handover poses + {goals:,} goals + {size.described:,} plans in detail) x {human:,} human"
            f" grasps x {swivel}",
        ),
        (
            "max_listed_configurations",
            size.listed_configurations,
            "configurations to list",
            f"{human:,} human grasps x {swivel} x (the handover + {goals:,} goals)",
        ),
        ("max_request_memory_mb", size.memory_mb, "MB of estimated peak memory", terms),
    )
    for name, value, what, why in checks:
        limit = getattr(limits, name)
        if value > limit:
            unit = " MB" if name.endswith("_mb") else ""
            raise LimitError(
                f"the search has {value:,} {what} ({why}), above this server's limit of {limit:,}{unit} "
                f"(limits.{name}, {Settings.env_name('limits', name)})"
            )


def admit(spec: ProblemSpec, region: RegionSpec, limits: LimitSettings) -> None:
    """RequestError for an unknown object, LimitError for a search over the limits (arithmetic only)."""
    check_limits(search_size(spec, object_spec(spec), region), limits)
