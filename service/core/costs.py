"""Ergonomic costs of human arm configurations: any callable `q [..., 7] -> cost [...]` plugs into the planner."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import torch


class CostFunction(Protocol):
    def __call__(self, q: torch.Tensor) -> torch.Tensor: ...


# The paper's cost units (its eq. 1 gives no scale): `PAPER_SCALE` x the weighted distance in radians, so that its
# lambda = 10 means here what it meant there. Derived from its published magnitudes, once, before the studies were
# run on it: the geometric mean, over the 8 lambda = 0 cells of its Tables 2 and 3 (OM2 and OM4, min |Q| and min
# E[C], users unaware and aware of the goal), of the paper's value / this project's value of the same measure from
# `handover study users` in radians (the lambda = 0 measures average the goal costs of a TSR's configurations, so
# their magnitude is the cost's scale and not the choice model's sharpness): 6.85, with the human TSRs of
# service/runtime/objects (2026-12-14); the 8 ratios ranged 5.6-17.1, all 16 cells give 7.8. docs/studies.md#cost-units.
PAPER_SCALE = 6.85


@dataclass(frozen=True)
class WeightedDistance:
    """The paper's cost: `C(q) = scale sqrt(sum_i w_i (q_i - q*_i)^2)` from a rest configuration q* (radians),
    in the paper's units by default (`PAPER_SCALE`)."""

    rest: torch.Tensor
    weights: torch.Tensor
    scale: float = PAPER_SCALE

    def __call__(self, q: torch.Tensor) -> torch.Tensor:
        """C(q) [...] of configurations [..., 7] of any float dtype, in float64, summed joint by joint in order as
        the planner's compiled sums sum it (`kinematics.srs_sums`: the same bits), with [...]-sized temporaries.
        The square root is NumPy's, correctly rounded as the kernel's is (torch's float64 `sqrt` is an ulp off
        for ~1 % of values)."""
        rest, weights = self.rest.to(torch.float64), self.weights.to(torch.float64)
        squares = torch.zeros(q.shape[:-1], dtype=torch.float64)
        for joint in range(q.shape[-1]):
            difference = q[..., joint].to(torch.float64) - rest[joint]
            squares = squares + difference * difference * weights[joint]
        np.sqrt(squares.numpy(), out=squares.numpy())  # in place, of any shape (one configuration too)
        return squares * self.scale


@dataclass(frozen=True)
class RulaScore:
    """A RULA-style joint-angle score (McAtamney and Corlett 1993, arm and wrist only): upper arm 1-4 by
    flexion band (+1 abducted past 20 degrees), lower arm 1-2 (outside 60-100 degrees of elbow flexion),
    wrist 1-3 by flexion band (+1 deviated past 10 degrees), +1 for pronation or supination past 45 degrees.
    Piecewise constant; the sum of the arm's scores, from 3 (neutral) to 12."""

    def __call__(self, q: torch.Tensor) -> torch.Tensor:
        deg = q * (180.0 / math.pi)
        flexion, abduction, elbow = deg[..., 0], deg[..., 1], deg[..., 3]
        pronation, wrist, deviation = deg[..., 4], deg[..., 5], deg[..., 6]
        one = torch.ones_like(flexion)
        upper = torch.where(flexion.abs() <= 20, one, 2 * one)
        upper = torch.where(flexion > 45, 3 * one, upper)
        upper = torch.where(flexion > 90, 4 * one, upper) + (abduction > 20).to(q.dtype)
        lower = torch.where((elbow >= 60) & (elbow <= 100), one, 2 * one)
        wrist_score = torch.where(wrist.abs() < 1, one, torch.where(wrist.abs() <= 15, 2 * one, 3 * one))
        wrist_score = wrist_score + (deviation.abs() > 10).to(q.dtype) + (pronation.abs() > 45).to(q.dtype)
        return upper + lower + wrist_score
