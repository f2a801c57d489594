"""The weighted distance: float64 of any configuration dtype and shape, correctly rounded as `math` computes it."""

import math

import torch

from service.core.costs import PAPER_SCALE, WeightedDistance


def by_hand(q: list[float], rest: list[float], weights: list[float]) -> float:
    squares = 0.0
    for x, r, w in zip(q, rest, weights, strict=True):
        squares += (x - r) * (x - r) * w
    return PAPER_SCALE * math.sqrt(squares)


def test_the_weighted_distance_equals_the_formula_to_the_bit_for_one_configuration_and_for_batches():
    generator = torch.Generator().manual_seed(4)
    rest = torch.rand(7, generator=generator, dtype=torch.float64)
    weights = torch.rand(7, generator=generator, dtype=torch.float64) * 2
    cost = WeightedDistance(rest, weights)
    q = torch.rand(5, 400, 7, generator=generator, dtype=torch.float64) * 3 - 1.5
    for batch in (q, q.float()):
        got = cost(batch)
        assert got.shape == (5, 400) and got.dtype == torch.float64
        want = [by_hand(row, rest.tolist(), weights.tolist()) for row in batch.double().reshape(-1, 7).tolist()]
        assert got.flatten().tolist() == want
    one = cost(q[0, 0])
    assert one.shape == () and float(one) == by_hand(q[0, 0].tolist(), rest.tolist(), weights.tolist())
    assert cost(torch.zeros(0, 7)).shape == (0,)
