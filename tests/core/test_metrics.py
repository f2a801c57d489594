"""The factorised metrics against plain-Python sums of the paper's equations, and the paper's two insights."""

import itertools
import math
import random

import pytest
import torch

from service.core.metrics import (
    candidate_metrics,
    goal_costs,
    least_contributions,
    ranking,
    reduce_solutions,
    reduce_targets,
)


def random_problem(seed: int, P=3, K=5, N=4, R=4, G=2):
    rng = random.Random(seed)
    cost = [[[rng.uniform(0.1, 3.0) for _ in range(N)] for _ in range(K)] for _ in range(P)]
    valid = [[[rng.random() < 0.6 for _ in range(N)] for _ in range(K)] for _ in range(P)]
    free = [[rng.random() < 0.6 for _ in range(R)] for _ in range(K)]
    goal_cost = [[[rng.uniform(0.1, 3.0) for _ in range(N)] for _ in range(G)] for _ in range(K)]
    goal_valid = [[[rng.random() < 0.4 for _ in range(N)] for _ in range(G)] for _ in range(K)]
    return cost, valid, free, goal_cost, goal_valid


def brute_force(cost, valid, free, goal_cost, goal_valid, lam, penalty, with_goal):
    """Equations 2-4 of the paper as written: sums over configurations and grasps, one candidate at a time."""
    P, K, R = len(cost), len(cost[0]), len(free[0])
    out = {}
    for p in range(P):
        for r in range(R):
            hand = [(k, c) for k in range(K) if free[k][r] for c, v in zip(cost[p][k], valid[p][k], strict=True) if v]
            if not hand:
                continue
            Z = sum(math.exp(-lam * c) for _, c in hand)
            prob = [(k, c, math.exp(-lam * c) / Z) for k, c in hand]
            grasps = sorted({k for k, _ in hand})
            P_g = {k: sum(pq for kk, _, pq in prob if kk == k) for k in grasps}
            expected_hand = sum(pq * c for _, c, pq in prob)  # eq. 3
            n_hand = {k: sum(1 for kk, _ in hand if kk == k) for k in grasps}
            average = sum(c for _, c in hand) / len(hand)
            feasibility = len(hand)
            pooled_sum, pooled_count = sum(c for _, c in hand), len(hand)  # every configuration, one mean
            expected_goal = 0.0
            if with_goal:
                for k in grasps:
                    at_goal = [
                        c
                        for cs, vs in zip(goal_cost[k], goal_valid[k], strict=True)
                        for c, v in zip(cs, vs, strict=True)
                        if v
                    ]
                    if at_goal:
                        Zg = sum(math.exp(-lam * c) for c in at_goal)
                        goal_k = sum(math.exp(-lam * c) / Zg * c for c in at_goal)  # P(q | g) C(q)
                        mean_k = sum(at_goal) / len(at_goal)
                    else:
                        goal_k = mean_k = penalty
                    expected_goal += P_g[k] * goal_k  # eq. 4's second sum
                    average += n_hand[k] / len(hand) * mean_k
                    feasibility += len(at_goal)
                    pooled_sum += sum(at_goal) if at_goal else penalty * n_hand[k]  # a regrasp per configuration
                    pooled_count += len(at_goal) if at_goal else n_hand[k]
            out[p, r] = {
                "expected": expected_hand + expected_goal,
                "expected_handover": expected_hand,
                "expected_goal": expected_goal,
                "average": average,
                "average_pooled": pooled_sum / pooled_count,
                "feasibility": feasibility,
            }
    return out


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("with_goal", [False, True])
def test_metrics_equal_the_brute_force_sums(seed, with_goal):
    cost, valid, free, goal_cost, goal_valid = random_problem(seed)
    lam, penalty = 10.0 if seed % 2 else 2.5, 4.0
    reference = brute_force(cost, valid, free, goal_cost, goal_valid, lam, penalty, with_goal)
    hand = reduce_solutions(torch.tensor(cost, dtype=torch.float64), torch.tensor(valid), lam)
    goal_tensor = torch.tensor(goal_cost, dtype=torch.float64)
    goals = goal_costs(goal_tensor, torch.tensor(goal_valid), lam, penalty) if with_goal else None
    metrics = candidate_metrics(hand, torch.tensor(free), goals)
    P, R = metrics.expected.shape
    assert int(metrics.available.sum()) == len(reference)
    for p in range(P):
        for r in range(R):
            if (p, r) not in reference:
                assert torch.isnan(metrics.expected[p, r]) and metrics.feasibility[p, r] == 0
                continue
            for name, value in reference[p, r].items():
                assert getattr(metrics, name)[p, r].item() == pytest.approx(value, rel=1e-9, abs=1e-12), name


def test_large_rationality_does_not_underflow_and_tends_to_the_cheapest_configuration():
    cost, valid, free, goal_cost, goal_valid = random_problem(7)
    hand = reduce_solutions(torch.tensor(cost, dtype=torch.float64) + 50.0, torch.tensor(valid), lam=1000.0)
    metrics = candidate_metrics(hand, torch.tensor(free), None)
    cheapest = brute_force(cost, valid, free, goal_cost, goal_valid, 0.0, 0.0, False)
    for (p, r), _ in cheapest.items():
        available = [
            c + 50.0 for k in range(len(free)) if free[k][r] for c, v in zip(cost[p][k], valid[p][k], strict=True) if v
        ]
        assert metrics.expected[p, r].item() == pytest.approx(min(available), abs=1e-3)


def candidates(hand_costs: dict[int, list[float]], free: list[list[int]]):
    """One handover pose; grasp k has the given configuration costs; free[k][r]."""
    N = max(len(c) for c in hand_costs.values())
    cost = torch.zeros(1, len(hand_costs), N, dtype=torch.float64)
    valid = torch.zeros(1, len(hand_costs), N, dtype=torch.bool)
    for k, costs in hand_costs.items():
        cost[0, k, : len(costs)] = torch.tensor(costs)
        valid[0, k, : len(costs)] = True
    return reduce_solutions(cost, valid, 10.0), torch.tensor(free, dtype=torch.bool)


def test_insight_1_keep_high_cost_choices_remove_tempting_mid_cost_ones():
    # Grasp 0: one great configuration; 1: three tempting OK ones; 2: six bad ones.
    # Robot grasp 0 leaves {0, 1} free, robot grasp 1 leaves {0, 2}.
    hand, free = candidates({0: [0.5], 1: [0.8, 0.8, 0.8], 2: [3.0] * 6}, [[1, 1], [1, 0], [0, 1]])
    metrics = candidate_metrics(hand, free, None)
    assert ranking(metrics, "expected")[0] == 1  # keeps the bad ones: nobody picks them
    assert ranking(metrics, "average")[0] == 0  # avoids the bad ones, leaves the tempting ones
    assert ranking(metrics, "average_pooled")[0] == 0  # the same reading without goals
    assert metrics.expected[0, 1] < metrics.expected[0, 0]


def test_insight_2_a_grasp_cheap_at_the_handover_but_bad_at_the_goal_is_made_unavailable():
    # Grasp 0: cheap at the handover, bad at the goal; grasp 1: a little worse at the handover, good at the goal.
    hand, free = candidates({0: [0.3], 1: [0.6]}, [[1, 0], [1, 1]])
    goal_cost = torch.tensor([[[2.5]], [[0.3]]], dtype=torch.float64)  # [K, G, N]
    goals = goal_costs(goal_cost, torch.ones_like(goal_cost, dtype=torch.bool), 10.0, regrasp_penalty=5.0)
    myopic = candidate_metrics(hand, free, None)
    aware = candidate_metrics(hand, free, goals)
    assert ranking(myopic, "expected")[0] == 0  # without the goal, offering both grasps looks best
    assert ranking(aware, "expected")[0] == 1  # with it, the robot blocks the tempting grasp
    assert aware.expected[0, 1].item() == pytest.approx(0.6 + 0.3)


def test_a_grasp_without_goal_configurations_costs_the_regrasp_penalty():
    cost = torch.tensor([[[1.0, 2.0]], [[0.5, 0.7]]], dtype=torch.float64)
    valid = torch.tensor([[[False, False]], [[True, False]]])
    goals = goal_costs(cost, valid, 10.0, regrasp_penalty=7.5)
    assert goals.expected.tolist() == [7.5, 0.5] and goals.count.tolist() == [0.0, 1.0]


def test_unknown_metric_is_refused():
    hand, free = candidates({0: [0.5]}, [[1]])
    with pytest.raises(ValueError, match="metric"):
        ranking(candidate_metrics(hand, free, None), "comfort")


def test_the_two_average_readings_differ_with_goals_and_rank_differently():
    # Grasp 0: a cheap handover configuration (0.1) with ten costly goal configurations (0.9); grasp 1: 0.6 at the
    # handover and 0.6 at the goal. Robot grasp 0 leaves grasp 0 free, robot grasp 1 grasp 1.
    hand, free = candidates({0: [0.1], 1: [0.6]}, [[1, 0], [0, 1]])
    goal_cost = torch.tensor([[[0.9] * 10], [[0.6] + [0.0] * 9]], dtype=torch.float64)
    goal_valid = torch.tensor([[[True] * 10], [[True] + [False] * 9]])
    goals = goal_costs(goal_cost, goal_valid, 10.0, regrasp_penalty=5.0)
    metrics = candidate_metrics(hand, free, goals)
    assert metrics.average[0].tolist() == pytest.approx([0.1 + 0.9, 0.6 + 0.6])  # per-stage means summed
    assert metrics.average_pooled[0].tolist() == pytest.approx([(0.1 + 9.0) / 11, (0.6 + 0.6) / 2])  # one mean
    assert ranking(metrics, "average")[0] == 0 and ranking(metrics, "average_pooled")[0] == 1


def test_pooled_average_counts_a_regrasp_per_handover_configuration():
    hand, free = candidates({0: [0.2, 0.4]}, [[1]])
    goals = goal_costs(torch.zeros(1, 1, 1, dtype=torch.float64), torch.zeros(1, 1, 1, dtype=torch.bool), 10.0, 5.0)
    metrics = candidate_metrics(hand, free, goals)
    assert metrics.average_pooled[0, 0].item() == pytest.approx((0.2 + 0.4 + 5.0 + 5.0) / 4)
    assert metrics.average[0, 0].item() == pytest.approx(0.3 + 5.0)


@pytest.mark.parametrize("seed", range(4))
def test_reducing_the_solvable_targets_only_equals_reducing_every_target(seed):
    """`reduce_targets` (the planner's: solutions of some targets, the others none) against `reduce_solutions`
    over the dense [P, K, N] block, the missing targets invalid: the same sums and shifts, exactly."""
    cost, valid, _, _, _ = random_problem(seed, P=4, K=6, N=5)
    cost, valid = torch.tensor(cost, dtype=torch.float64), torch.tensor(valid)
    kept = torch.rand(4 * 6, generator=torch.Generator().manual_seed(seed)) < 0.5
    valid = valid & kept.view(4, 6, 1)
    dense = reduce_solutions(cost, valid, 10.0)
    target = kept.nonzero().squeeze(-1)
    sparse = reduce_targets(cost.view(24, 5)[target], valid.view(24, 5)[target], target, (4, 6), 10.0)
    for name in ("count", "Z", "E", "S", "shift"):
        assert torch.equal(getattr(sparse, name), getattr(dense, name)), name


@pytest.mark.parametrize("seed", range(4))
def test_no_subset_of_a_candidates_configurations_scores_below_its_cost_bound(seed):
    """Every non-empty subset of one pose's valid configurations (what the body checks may leave), each grasp's
    goal costs unchanged: each cost metric over the subset is at least the least contribution of its grasps."""
    cost, valid, _, goal_cost, goal_valid = random_problem(seed, P=1, K=3, N=4, G=2)
    goal_valid[0] = [[False] * 4, [False] * 4]  # grasp 0 reaches no goal: a regrasp
    goal_valid[1][0] = [True] * 4
    hand = reduce_solutions(torch.tensor(cost, dtype=torch.float64), torch.tensor(valid), 2.0)
    goals = goal_costs(torch.tensor(goal_cost, dtype=torch.float64), torch.tensor(goal_valid), 2.0, 4.0)
    slots = torch.tensor(valid).nonzero().tolist()  # (pose, grasp, configuration)
    assert len(slots) >= 3 and goals.count[0] == 0 and goals.count[1] >= 4
    everything = torch.ones(3, 1, dtype=torch.bool)
    for metric in ("expected", "average", "average_pooled"):
        bound = least_contributions(hand, goals, metric)[0]
        for size in range(1, len(slots) + 1):
            for kept in itertools.combinations(slots, size):
                mask = torch.zeros(1, 3, 4, dtype=torch.bool)
                mask[tuple(torch.tensor(kept).T)] = True
                subset = reduce_solutions(torch.tensor(cost, dtype=torch.float64), mask, 2.0)
                value = float(getattr(candidate_metrics(subset, everything, goals), metric)[0, 0])
                grasps = sorted({k for _, k, _ in kept})
                assert value >= float(bound[grasps].min()) - 1e-12, (metric, kept)
