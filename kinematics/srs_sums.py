"""The closed form of `kinematics.srs_kernel` reduced, per target, to the sums a Boltzmann choice over a weighted
joint distance needs, so that only a part's configurations are kept at a time (`kinematics.srs_ik.PART`).

A target is (object pose p, grasp k): the hand frame `base_T_object[p] @ object_T_palm[k] @ palm_T_hand`, made
in float64 as `kinematics.se3.compose` makes it and rounded once to the IK's dtype (as `HumanArm.inverse` rounds
float64 palm poses), so the same to the bit as the planner's own IK of the same target. Its solutions q (of
that dtype) cost `C(q) = scale sqrt(sum_i w_i (q_i - rest_i)^2)`, in float64 joint by joint (as
`service.core.costs.WeightedDistance`), and the target's sums over its valid solutions are their number,
`Z = sum exp(-lam (C - least))`, `E = sum exp(-lam (C - least)) C`, `S = sum C` and `least = min C` (0, 0, 0, 0
and inf where it has none): shifted by its own least cost, which a caller moves to any common shift by the
factor `exp(-lam (least - shift))`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import torch

from kinematics.compiled import kernel
from kinematics.srs_ik import compact_rows, listed_part, parameters, run_parts, solutions_per_target, solve_part
from kinematics.srs_kernel import Parameters

if TYPE_CHECKING:
    from kinematics.human import HumanArm


class TargetSums(NamedTuple):
    """Per target, flat (p * K + k) float64 arrays [P * K]: how many valid solutions it has, and their Z, E, S and
    least cost (see the module's docstring)."""

    solutions: np.ndarray
    Z: np.ndarray
    E: np.ndarray
    S: np.ndarray
    least: np.ndarray


@kernel()
def hand_frames(base_T_object, object_T_palm, palm_T_hand, targets, R, p):  # fmt: skip
    """The hand frames `base_T_object[t // K] @ object_T_palm[t % K] @ palm_T_hand` of the targets t in
    `targets` [M] in float64, each product's entries summed in the order of the inner index (as
    `kinematics.se3.compose`), rounded into R [M, 3, 3] and p [M, 3] (the IK's dtype). The products are written
    out here rather than called: a call per target with its arrays costs their reference counts' atomic
    operations, more than the products."""
    K = object_T_palm.shape[0]
    base_T_palm = np.empty((3, 4))
    for row in range(targets.shape[0]):
        pose, grasp = targets[row] // K, targets[row] % K
        for i in range(3):
            for j in range(4):
                base_T_palm[i, j] = (
                    base_T_object[pose, i, 0] * object_T_palm[grasp, 0, j]
                    + base_T_object[pose, i, 1] * object_T_palm[grasp, 1, j]
                    + base_T_object[pose, i, 2] * object_T_palm[grasp, 2, j]
                    + base_T_object[pose, i, 3] * object_T_palm[grasp, 3, j]
                )
        for i in range(3):
            for j in range(4):
                entry = (
                    base_T_palm[i, 0] * palm_T_hand[0, j]
                    + base_T_palm[i, 1] * palm_T_hand[1, j]
                    + base_T_palm[i, 2] * palm_T_hand[2, j]
                    + base_T_palm[i, 3] * palm_T_hand[3, j]
                )
                if j == 3:
                    p[row, i] = entry
                else:
                    R[row, i, j] = entry


@kernel()
def solution_sums(q, valid, found, count, start, stop, rest, weights, scale, lam, solutions, Z, E, S, least):
    """Sums of targets `start:stop` into solutions, Z, E, S and least [P * K]: those of the solutions q [., N,
    7] and valid [., N] of the targets start + found[:count] (in order), and none for the others."""
    N = valid.shape[1]
    cost = np.empty(N)
    for b in range(start, stop):
        solutions[b], Z[b], E[b], S[b], least[b] = 0.0, 0.0, 0.0, 0.0, math.inf
    for row in range(count):
        b = start + found[row]
        low, kept, total = math.inf, 0, 0.0
        for n in range(N):
            if valid[row, n]:
                squares = 0.0
                for j in range(7):
                    difference = float(q[row, n, j]) - rest[j]
                    squares += difference * difference * weights[j]
                cost[n] = scale * math.sqrt(squares)
                low = min(low, cost[n])
                kept += 1
                total += cost[n]
        if not kept:
            continue
        weight_sum, weighted = 0.0, 0.0
        for n in range(N):
            if valid[row, n]:
                weight = math.exp(-lam * (cost[n] - low))
                weight_sum += weight
                weighted += weight * cost[n]
        solutions[b], Z[b], E[b], S[b], least[b] = float(kept), weight_sum, weighted, total, low


class _Inputs(NamedTuple):
    """What `target_sums` and `listed_target_sums` hand the kernels: the arm's parameters, the float64 frames
    (base_T_object, object_T_palm, palm_T_hand), the cost's rest and weights, N and the IK's NumPy dtype."""

    params: Parameters
    frames: list[np.ndarray]
    rest: np.ndarray
    weights: np.ndarray
    N: int
    dtype: np.dtype


def _inputs(
    arm: HumanArm,
    base_T_object: torch.Tensor,
    object_T_palm: torch.Tensor,
    swivel_samples: int,
    cost: tuple[torch.Tensor, torch.Tensor, float],
    dtype: torch.dtype,
) -> _Inputs:
    if not isinstance(swivel_samples, int) or swivel_samples < 1:
        raise ValueError(f"swivel_samples: expected a positive integer, got {swivel_samples!r}")
    geometry = arm.geometry
    transforms = (base_T_object, object_T_palm, arm.palm_T_hand(torch.float64))
    frames = [t.detach().to(torch.float64).contiguous().numpy() for t in transforms]
    rest, weights = (t.detach().to(torch.float64).contiguous().numpy() for t in cost[:2])
    numpy_dtype = torch.empty(0, dtype=dtype).numpy().dtype
    return _Inputs(parameters(geometry, dtype), frames, rest, weights, solutions_per_target(geometry, swivel_samples),
                   numpy_dtype)  # fmt: skip


def _solve_and_sum(
    inputs: _Inputs, R: np.ndarray, p: np.ndarray, start: int, stop: int, swivel_samples: int, scale: float,
    lam: float, out: TargetSums,
) -> None:  # fmt: skip
    """The sums of the targets of hand frames R [n, 3, 3], p [n, 3] into out[start:stop] (n = stop - start)."""
    found, q, valid, swivel, step = compact_rows(stop - start, inputs.N, inputs.dtype)
    count = solve_part(R, p, 0, stop - start, swivel_samples, inputs.params, False, (found, q, valid, swivel, step))
    solution_sums(q, valid, found, count, start, stop, inputs.rest, inputs.weights, scale, lam, *out)


def target_sums(
    arm: HumanArm,
    base_T_object: torch.Tensor,
    object_T_palm: torch.Tensor,
    swivel_samples: int,
    cost: tuple[torch.Tensor, torch.Tensor, float],
    lam: float,
    dtype: torch.dtype,
    targets: range,
    out: TargetSums,
    cancelled: Callable[[], bool] | None = None,
) -> bool:
    """The sums of the IK solutions of `targets` (a range of p * K + k: object pose [P, 4, 4] p, in the arm's
    base frame, with palm grasp [K, 4, 4] k, float64) of `arm` into `out`, keeping a part's configurations only;
    each target's solutions are those `arm.inverse` gives its palm pose `compose(base_T_object[p], object_T_palm[k])`
    in `dtype`. `cost` is (rest [7], weights [7], scale). On torch's intra-op thread count of threads; the results
    do not depend on the split. `cancelled` is asked before each part of `kinematics.srs_ik.PART` targets: once it
    answers True the rest are left, and this returns False. The poses are not checked (as
    `HumanArm.inverse_solvable`)."""
    inputs = _inputs(arm, base_T_object, object_T_palm, swivel_samples, cost, dtype)

    def run(offset: int, end: int) -> bool:
        if cancelled is not None and cancelled():
            return False
        start, stop, size = targets.start + offset, targets.start + end, end - offset
        R, p = np.empty((size, 3, 3), inputs.dtype), np.empty((size, 3), inputs.dtype)
        hand_frames(*inputs.frames, np.arange(start, stop), R, p)
        _solve_and_sum(inputs, R, p, start, stop, swivel_samples, cost[2], lam, out)
        return True

    return all(run_parts(len(targets), run))


def listed_target_sums(
    arm: HumanArm,
    base_T_object: torch.Tensor,
    object_T_palm: torch.Tensor,
    swivel_samples: int,
    cost: tuple[torch.Tensor, torch.Tensor, float],
    lam: float,
    dtype: torch.dtype,
    targets: np.ndarray,
    out: TargetSums,
    cancelled: Callable[[], bool] | None = None,
) -> bool:
    """`target_sums` of the targets `targets` [M] (p * K + k, any order) into `out` [M], row by row: the same
    sums to the bit as `target_sums` gives each of them."""
    inputs = _inputs(arm, base_T_object, object_T_palm, swivel_samples, cost, dtype)

    def run(start: int, stop: int) -> bool:
        if cancelled is not None and cancelled():
            return False
        R, p = np.empty((stop - start, 3, 3), inputs.dtype), np.empty((stop - start, 3), inputs.dtype)
        hand_frames(*inputs.frames, targets[start:stop], R, p)
        _solve_and_sum(inputs, R, p, start, stop, swivel_samples, cost[2], lam, out)
        return True

    return all(run_parts(targets.shape[0], run, listed_part(targets.shape[0])))
