"""The person's choice model and the three metrics of a candidate, computed in factorised form.

Per (handover pose p, human grasp k) the IK solutions s reduce to `count`, `Z = sum_s exp(-lam (C - m_p))`,
`E = sum_s exp(-lam (C - m_p)) C`, `S = sum_s C` and `least = min_s C`, with a shift m_p (the least cost at
pose p) that cancels in every ratio and keeps large lam from underflowing. A robot grasp r only masks human
grasps: `A[k, r]` is 1 where r leaves k free. Then, for all (p, r) at once (each `X @ A` summed over k in
order, pose by pose, by `free_sums`: a pose's metrics are the same bits whatever other poses are scored with it):

- feasibility: `count @ A` configurations at the handover, plus, with goals, the goal configurations of the
  grasps that have one at the handover;
- expected cost (paper eq. 3; with goals eq. 4): `(E + Z * Eg) @ A / (Z @ A)`, Eg[k] the grasp's expected goal
  cost (Boltzmann within the grasp, over the configurations at all goals; the regrasp penalty where it has none);
- average cost, two readings of the paper's baseline ("average cost accounts for cost at the start and goal"):
  `average`, the per-stage averages summed (eq. 4 with lam = 0: the mean handover cost plus the mean, over the
  handover configurations, of their grasp's mean goal cost), and `average_pooled`, one mean over the pooled
  configurations that `feasibility` counts (every handover configuration and every goal configuration of the
  grasps available at the handover), a handover configuration whose grasp reaches no goal adding one regrasp at
  the penalty. Without goals both are the mean handover cost.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from kinematics.compiled import kernel

DTYPE = torch.float64  # reductions and metrics; IK runs in float32


@dataclass
class GraspStats:
    """Sums over the IK solutions of each (..., grasp), and their least cost (inf where none): shapes [..., K];
    `shift` [...] is m in exp(-lam (C - m))."""

    count: torch.Tensor
    Z: torch.Tensor
    E: torch.Tensor
    S: torch.Tensor
    least: torch.Tensor
    shift: torch.Tensor


def finite_shift(least: torch.Tensor) -> torch.Tensor:
    """The shift m of exp(-lam (C - m)) from least costs: the least cost, or 0 where there is none (inf)."""
    return torch.where(torch.isfinite(least), least, torch.zeros_like(least))


def reduce_solutions(cost: torch.Tensor, valid: torch.Tensor, lam: float) -> GraspStats:
    """Reduce costs [..., K, N] of solutions (valid [..., K, N]) over N, sharing one shift per leading index."""
    cost = cost.to(DTYPE)
    masked = torch.where(valid, cost, torch.inf)
    shift = finite_shift(masked.flatten(-2).amin(-1))
    weight = torch.where(valid, torch.exp(-lam * (cost - shift[..., None, None])), torch.zeros_like(cost))
    zero_cost = torch.where(valid, cost, torch.zeros_like(cost))
    return GraspStats(
        count=valid.sum(-1).to(DTYPE),
        Z=weight.sum(-1),
        E=(weight * zero_cost).sum(-1),
        S=zero_cost.sum(-1),
        least=masked.amin(-1),
        shift=shift,
    )


def reduce_targets(
    cost: torch.Tensor, valid: torch.Tensor, target: torch.Tensor, shape: tuple[int, int], lam: float
) -> GraspStats:
    """`reduce_solutions` of poses x grasps `shape` (P, K) from the solutions of some of their targets only:
    costs [M, N] (valid [M, N]) of targets `target` [M] (p * K + k, distinct); the others have none."""
    P, K = shape
    cost = cost.to(DTYPE)
    pose = target // K
    least = torch.where(valid, cost, torch.inf).amin(-1)
    shift = finite_shift(torch.full((P,), torch.inf, dtype=DTYPE).scatter_reduce(0, pose, least, "amin"))
    weight = torch.where(valid, torch.exp(-lam * (cost - shift[pose, None])), torch.zeros_like(cost))
    zero_cost = torch.where(valid, cost, torch.zeros_like(cost))
    sums = torch.zeros(4, P * K, dtype=DTYPE)
    sums[:, target] = torch.stack(
        (valid.sum(-1).to(DTYPE), weight.sum(-1), (weight * zero_cost).sum(-1), zero_cost.sum(-1))
    )
    count, Z, E, S = sums.view(4, P, K)
    least_cost = torch.full((P * K,), torch.inf, dtype=DTYPE)
    least_cost[target] = least
    return GraspStats(count=count, Z=Z, E=E, S=S, least=least_cost.view(P, K), shift=shift)


def shared_shift(
    count: torch.Tensor, Z: torch.Tensor, E: torch.Tensor, S: torch.Tensor, least: torch.Tensor, lam: float
) -> GraspStats:
    """GraspStats [P, K] from sums whose Z and E are shifted by their own least cost (`kinematics.srs_sums`),
    moved in place to the pose's shift m_p: `exp(-lam (least - m_p))` times (no solution: 0 and 0 already)."""
    shift = finite_shift(least.amin(-1))
    none = torch.isinf(least)
    factor = least.masked_fill(none, 0.0).sub_(shift[:, None]).mul_(-lam).exp_().masked_fill_(none, 0.0)
    return GraspStats(count=count, Z=Z.mul_(factor), E=E.mul_(factor), S=S, least=least, shift=shift)


@dataclass
class GoalCosts:
    """Per human grasp [K]: configurations at the goals, expected goal cost (lam) and mean goal cost (lam = 0),
    the regrasp penalty standing in for both where the grasp has no configuration at any goal."""

    count: torch.Tensor
    expected: torch.Tensor
    average: torch.Tensor


def goal_costs(cost: torch.Tensor, valid: torch.Tensor, lam: float, regrasp_penalty: float) -> GoalCosts:
    """From costs [K, G, N] of the goal IK solutions of each grasp at each goal (valid [K, G, N])."""
    K = cost.shape[0]
    stats = reduce_solutions(cost.reshape(K, 1, -1), valid.reshape(K, 1, -1), lam)  # pooled over goals
    count, Z, E, S = (t[:, 0] for t in (stats.count, stats.Z, stats.E, stats.S))
    has = count > 0
    penalty = torch.full_like(count, regrasp_penalty)
    return GoalCosts(
        count=count,
        expected=torch.where(has, E / torch.where(has, Z, 1.0), penalty),
        average=torch.where(has, S / torch.where(has, count, 1.0), penalty),
    )


@dataclass
class CandidateMetrics:
    """All metrics [P, R] of handover pose p with robot grasp r; NaN where no configuration is available."""

    feasibility: torch.Tensor
    average: torch.Tensor
    average_pooled: torch.Tensor
    expected: torch.Tensor
    expected_handover: torch.Tensor
    expected_goal: torch.Tensor
    available: torch.Tensor


@kernel()
def _free_sums(x, first, grasps, out):
    """out[i, r, p] = the sum of x[i, k, p] over the grasps k = grasps[first[r]:first[r + 1]], in that order."""
    n, _, P = x.shape
    for i in range(n):
        for r in range(first.shape[0] - 1):
            for p in range(P):
                out[i, r, p] = 0.0
            for e in range(first[r], first[r + 1]):
                k = grasps[e]
                for p in range(P):
                    out[i, r, p] += x[i, k, p]


def free_sums(values: list[torch.Tensor], free: torch.Tensor) -> list[torch.Tensor]:
    """Each of `values` [P, K] @ A for the free-grasp matrix A [K, R]: per (p, r) the sum of row p over the human
    grasps that r leaves free, in grasp order (the same bits for a pose alone as among any others)."""
    free_T = free.T.contiguous().numpy()
    grasps = np.nonzero(free_T)[1].astype(np.int64)  # row-major: each robot grasp's free grasps, in order
    first = np.concatenate(([0], np.cumsum(free_T.sum(1)))).astype(np.int64)
    x = torch.stack([v.to(DTYPE) for v in values]).transpose(1, 2).contiguous().numpy()  # [n, K, P]
    out = np.empty((x.shape[0], free_T.shape[0], x.shape[2]))
    _free_sums(x, first, grasps, out)
    return list(torch.from_numpy(out).transpose(1, 2).contiguous())


def candidate_metrics(hand: GraspStats, free: torch.Tensor, goals: GoalCosts | None) -> CandidateMetrics:
    """Metrics of every (p, r) from handover stats [P, K] and the free-grasp matrix A [K, R]."""
    if goals is None:
        count, Z, E, S = free_sums([hand.count, hand.Z, hand.E, hand.S], free)
    else:
        reached = hand.count > 0
        has_goal = goals.count > 0
        goal_sum = torch.where(reached & has_goal, goals.average * goals.count, 0.0)  # sum of the goal costs
        regrasps = torch.where(has_goal, 0.0, hand.count)  # one regrasp per handover configuration
        sums = free_sums(
            [
                hand.count,
                hand.Z,
                hand.E,
                hand.S,
                hand.Z * goals.expected,
                hand.count * goals.average,
                reached.to(DTYPE) * goals.count,
                hand.S + goal_sum + regrasps * goals.average,
                regrasps,
            ],
            free,
        )
        count, Z, E, S, goal_Z, goal_count, goal_configurations, pooled_sum, regrasp_count = sums
    available = count > 0
    denominator = torch.where(available, Z, 1.0)
    expected_handover = E / denominator
    average_handover = S / torch.where(available, count, 1.0)
    feasibility = count
    if goals is None:
        expected_goal = torch.zeros_like(expected_handover)
        average = average_pooled = average_handover
    else:
        expected_goal = goal_Z / denominator
        average = average_handover + goal_count / torch.where(available, count, 1.0)
        feasibility = count + goal_configurations
        average_pooled = pooled_sum / torch.where(available, feasibility + regrasp_count, 1.0)
    nan = torch.full_like(count, torch.nan)

    def masked(value: torch.Tensor) -> torch.Tensor:
        return torch.where(available, value, nan)

    return CandidateMetrics(
        feasibility=feasibility,
        average=masked(average),
        average_pooled=masked(average_pooled),
        expected=masked(expected_handover + expected_goal),
        expected_handover=masked(expected_handover),
        expected_goal=masked(expected_goal),
        available=available,
    )


METRICS = ("expected", "average", "average_pooled", "feasibility")


def least_contributions(hand: GraspStats, goals: GoalCosts | None, metric: str) -> torch.Tensor:
    """[P, K]: per (handover pose, human grasp), a lower bound on the mean of the items that the grasp's
    configurations bring to the mean that the cost `metric` is, whichever of them are kept, from the handover
    stats `hand` [P, K] (inf where the grasp has none). A mean over a union of groups is at least its least group
    mean, so a candidate's `metric` over any non-empty subset of its configurations is at least the least of these
    over its free grasps:

    - `expected`: a Boltzmann-weighted mean over the configurations q of C(q) + E_goal[k(q)] (the transfer cost,
      where on, adds a term >= 0), at least least + E_goal[k];
    - `average`: the plain mean of C(q) + A_goal[k(q)], at least least + A_goal[k];
    - `average_pooled`: a grasp held by j of its n handover configurations brings those j costs and all its m goal
      configurations (mean A_goal[k]), a group mean at least (j least + m A_goal) / (j + m), whose least over
      1 <= j <= n is at j = n where least < A_goal, else at j = 1; a grasp without goal configurations brings
      each configuration with its regrasp, (C(q) + A_goal[k]) / 2."""
    least = hand.least
    if goals is None:
        return least
    if metric == "expected":
        return least + goals.expected
    if metric == "average":
        return least + goals.average
    if metric == "average_pooled":
        m = goals.count
        j = torch.where(least < goals.average, hand.count, 1.0)
        held = (j * least + m * goals.average) / (j + m)
        pooled = torch.where(m > 0, held, (least + goals.average) / 2)
        return torch.where(torch.isfinite(least), pooled, torch.inf)
    raise ValueError(f"metric: expected one of {METRICS[:3]}, got {metric!r}")


def ranking(metrics: CandidateMetrics, metric: str) -> torch.Tensor:
    """Flat indices p * R + r of the available candidates, best first (ties keep index order)."""
    if metric not in METRICS:
        raise ValueError(f"metric: expected one of {METRICS}, got {metric!r}")
    score = getattr(metrics, metric).flatten()
    if metric == "feasibility":
        score = -score
    keep = metrics.available.flatten().nonzero().squeeze(-1)
    order = torch.sort(score[keep], stable=True).indices
    return keep[order]
