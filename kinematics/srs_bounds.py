"""Before a target's IK is solved: a lower bound on the weighted-distance cost of every configuration that
reaches it, and, for listed targets, whether they have any solution (what the planner's bounded search,
`service.core.bounds`, prunes with).

A target (object pose p, grasp k) puts the wrist at `c = base_T_object[p] @ object_T_hand[k]` (its centre and
the hand's z axis; the hand's direction g is -z). It has no solution unless it passes `reach_geometry`'s two tests
(here with some slack: the frames are not rounded to the IK's dtype, so a target the IK reaches always passes;
its bound is inf where it fails). The bound comes from three terms of `C(q)^2 / scale^2 = sum_i w_i (q_i -
rest_i)^2`, each at least its least value over the swivel circle:

- the elbow's flexion is fixed by the shoulder-wrist distance (clamped into its limits, as the IK clamps it);
- the upper arm's direction `Ry(s1 q1) Rx(s2 q2) (0, 0, -1)` (q3 turns the arm about itself) lies on the cone
  of half-angle alpha about the shoulder-wrist line, so its angle theta to the rest direction is at least
  |beta - alpha| (beta: the rest direction's angle to the line); each of the two rotations moves it by at most
  its own angle, so theta <= |dq1| + |dq2| and `w1 dq1^2 + w2 dq2^2 >= min(w1, w2) theta^2 / 2`;
- where the wrist rests straight (rest q6 = q7 = 0), the hand's angle phi to the forearm has
  `cos phi = cos q6 cos q7`, so `q6^2 + q7^2 >= phi^2`, and cos phi is at most the closest approach over the
  swivel circle (`reach_geometry`'s hand-bend test).

Each angle enters as `2 (1 - cos)`, which is at most its square, so no inverse cosine is taken. The bound is
lowered by `MARGIN` (cost units) for the IK's rounding of its frames and its clamping into the limits.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import torch

from kinematics.compiled import kernel
from kinematics.se3 import compose
from kinematics.srs_ik import compact_rows, listed_part, parameters, run_parts, solutions_per_target, solve_part
from kinematics.srs_kernel import reach_geometry
from kinematics.srs_sums import hand_frames

if TYPE_CHECKING:
    from kinematics.human import HumanArm

# Cost units (C(q) is 4-20 for the planner's targets): the unrounded frames' geometry differs from the IK's
# float32 frames' by ~1e-7, by ~1e-3 rad where the arm is straight (the elbow's angle is a square root there).
MARGIN = 0.05
SLACK = 1e-3  # added to `reach_geometry`'s tolerances (squared metres, radians, cosine), for the same reason


@kernel()
def bound_range(base_T_object, object_T_hand, start, stop, lengths, limits, bend, eps, rest_direction, terms,
                out):  # fmt: skip
    """The bounds of targets `start:stop` (b = p * K + k; wrist frames `base_T_object[p] @ object_T_hand[k]`,
    float64) into out [stop - start]; terms = (rest elbow, elbow weight, shoulder weight min(w1, w2), wrist
    weight (min(w6, w7), or 0 where the wrist does not rest straight), scale, margin), rest_direction [3] the
    upper arm's at rest."""
    K = object_T_hand.shape[0]
    upper = lengths[0]
    rest_elbow, w_elbow, w_shoulder, w_wrist, scale, margin = terms[0], terms[1], terms[2], terms[3], terms[4], terms[5]
    for b in range(start, stop):
        T, H = base_T_object[b // K], object_T_hand[b % K]
        p0 = T[0, 0] * H[0, 3] + T[0, 1] * H[1, 3] + T[0, 2] * H[2, 3] + T[0, 3]
        p1 = T[1, 0] * H[0, 3] + T[1, 1] * H[1, 3] + T[1, 2] * H[2, 3] + T[1, 3]
        p2 = T[2, 0] * H[0, 3] + T[2, 1] * H[1, 3] + T[2, 2] * H[2, 3] + T[2, 3]
        z0 = T[0, 0] * H[0, 2] + T[0, 1] * H[1, 2] + T[0, 2] * H[2, 2]
        z1 = T[1, 0] * H[0, 2] + T[1, 1] * H[1, 2] + T[1, 2] * H[2, 2]
        z2 = T[2, 0] * H[0, 2] + T[2, 1] * H[1, 2] + T[2, 2] * H[2, 2]
        passes, elbow, d, h, r, closest = reach_geometry(z0, z1, z2, p0, p1, p2, lengths, limits, bend, eps, SLACK)
        if not passes:
            out[b - start] = math.inf
            continue
        cos_alpha, sin_alpha = min(max(h / upper, -1.0), 1.0), min(r / upper, 1.0)
        cos_beta = min(max((p0 * rest_direction[0] + p1 * rest_direction[1] + p2 * rest_direction[2]) / d, -1.0), 1.0)
        cos_theta = cos_beta * cos_alpha + math.sqrt(1.0 - cos_beta * cos_beta) * sin_alpha  # theta = |beta - alpha|
        elbow = min(max(elbow, limits[3, 0]), limits[3, 1])
        squares = (
            w_elbow * (elbow - rest_elbow) ** 2
            + w_shoulder * (1.0 - min(cos_theta, 1.0))  # theta^2 / 2 >= 1 - cos theta
            + w_wrist * 2.0 * (1.0 - min(closest, 1.0))  # phi^2 >= 2 (1 - cos phi)
        )
        out[b - start] = max(scale * math.sqrt(squares) - margin, 0.0)


def _terms(arm: HumanArm, cost: tuple[torch.Tensor, torch.Tensor, float]) -> tuple[np.ndarray, np.ndarray]:
    """bound_range's rest_direction and terms for a cost (rest [7], weights [7], scale)."""
    rest, weights = (t.detach().to(torch.float64) for t in cost[:2])
    signs = arm.geometry.signs
    first, second = signs[0] * float(rest[0]), signs[1] * float(rest[1])
    # Ry(first) Rx(second) (0, 0, -1)
    direction = np.array([-math.sin(first) * math.cos(second), math.sin(second), -math.cos(first) * math.cos(second)])
    straight = float(rest[5]) == 0.0 and float(rest[6]) == 0.0
    terms = np.array(
        [
            float(rest[3]),
            float(weights[3]),
            min(float(weights[0]), float(weights[1])),
            min(float(weights[5]), float(weights[6])) if straight else 0.0,
            float(cost[2]),
            MARGIN,
        ]
    )
    return direction, terms


def _arrays(arm: HumanArm, base_T_object: torch.Tensor, object_T_palm: torch.Tensor) -> list[np.ndarray]:
    transforms = (base_T_object, object_T_palm, arm.palm_T_hand(torch.float64))
    return [t.detach().to(torch.float64).contiguous().numpy() for t in transforms]


def least_cost_bounds(
    arm: HumanArm,
    base_T_object: torch.Tensor,
    object_T_palm: torch.Tensor,
    cost: tuple[torch.Tensor, torch.Tensor, float],
    dtype: torch.dtype,
) -> np.ndarray:
    """[P * K] (p * K + k): a lower bound on the cost of every solution of each target (object pose [P, 4, 4] p,
    in the arm's base frame, with palm grasp [K, 4, 4] k) that the IK in `dtype` finds, inf where it finds none.
    `cost` is (rest [7], weights [7], scale)."""
    params = parameters(arm.geometry, dtype)
    object_T_hand = compose(object_T_palm.to(torch.float64), arm.palm_T_hand(torch.float64))
    frames = [t.detach().to(torch.float64).contiguous().numpy() for t in (base_T_object, object_T_hand)]
    direction, terms = _terms(arm, cost)
    total = frames[0].shape[0] * frames[1].shape[0]
    out = np.empty(total)

    def run(start: int, stop: int) -> None:
        bound_range(*frames, start, stop, params.lengths, params.limits, params.bend,
                    params.eps, direction, terms, out[start:stop])  # fmt: skip

    run_parts(total, run)
    return out


def solvable(
    arm: HumanArm,
    base_T_object: torch.Tensor,
    object_T_palm: torch.Tensor,
    swivel_samples: int,
    dtype: torch.dtype,
    targets: np.ndarray,
    cancelled: Callable[[], bool] | None = None,
) -> np.ndarray | None:
    """[M] bool: whether each of the targets `targets` [M] (p * K + k, as in `least_cost_bounds`) has a valid
    solution, as `kinematics.srs_sums.target_sums` solves it (the same closed form on the same hand frames).
    `cancelled` is asked before each part: once it answers True the rest are left, and this returns None."""
    params = parameters(arm.geometry, dtype)
    arrays = _arrays(arm, base_T_object, object_T_palm)
    N, numpy_dtype = solutions_per_target(arm.geometry, swivel_samples), torch.empty(0, dtype=dtype).numpy().dtype
    has = np.zeros(targets.shape[0], dtype=np.bool_)

    def run(start: int, stop: int) -> bool:
        if cancelled is not None and cancelled():
            return False
        size = stop - start
        R, p = np.empty((size, 3, 3), numpy_dtype), np.empty((size, 3), numpy_dtype)
        hand_frames(*arrays, targets[start:stop], R, p)
        found, q, valid, swivel, step = compact_rows(size, N, numpy_dtype)
        count = solve_part(R, p, 0, size, swivel_samples, params, False, (found, q, valid, swivel, step))
        has[start + found[:count]] = valid[:count].any(axis=1)
        return True

    return has if all(run_parts(targets.shape[0], run, listed_part(targets.shape[0]))) else None
