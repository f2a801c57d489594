"""The riskiest configuration: the largest contribution to the expected excess cost, not the most probable one."""

import math

import torch

from service.core.detail import riskiest


def boltzmann(costs: list[float], lam: float) -> torch.Tensor:
    weights = torch.tensor([math.exp(-lam * c) for c in costs], dtype=torch.float64)
    return weights / weights.sum()


def test_riskiest_is_a_likely_costly_choice_not_the_most_probable_one():
    # A great configuration, a tempting OK one and a bad one (the paper's "problematic" middle column).
    costs = [1.0, 1.1, 2.0]
    probability = boltzmann(costs, 10.0)
    total = torch.tensor(costs, dtype=torch.float64)
    assert int(probability.argmax()) == 0 and int((probability * total).argmax()) == 0  # the old reading
    excess = [p * (c - min(costs)) for p, c in zip(probability.tolist(), costs, strict=True)]
    assert riskiest(probability, total) == max(range(3), key=excess.__getitem__) == 1


def test_a_bad_choice_is_riskiest_only_when_it_is_likely_enough():
    costs = [1.0, 1.1, 2.0]
    assert riskiest(boltzmann(costs, 10.0), torch.tensor(costs)) == 1
    assert riskiest(boltzmann(costs, 1.0), torch.tensor(costs)) == 2  # a less rational person may well take it


def test_with_goals_the_total_cost_decides():
    # Configuration 0 is the cheapest at the handover but its grasp is costly at the goal.
    handover = [1.0, 1.1, 1.3]
    probability = boltzmann(handover, 10.0)
    total = torch.tensor(handover) + torch.tensor([2.0, 0.0, 0.0])
    assert riskiest(probability, total) == 0


def test_a_single_configuration_is_its_own_riskiest():
    assert riskiest(torch.tensor([1.0]), torch.tensor([0.7])) == 0
