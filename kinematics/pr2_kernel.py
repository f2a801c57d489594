"""The PR2 arm's closed form at given upper-arm roll angles (`kinematics.pr2_ik`), compiled (Numba): both
branches of every (target, roll) pair in float64 scalars, and the golden-section refinement of the roll for the
targets without a solution at the samples, each target on its own (as torch operations, its 48 steps over a few
targets cost far more in dispatch than in arithmetic)."""

from __future__ import annotations

import math

import numpy as np

from kinematics.compiled import kernel

INFEASIBLE = 10.0  # violation of a branch without a real solution (above any limit violation in radians)
FEASIBILITY_TOLERANCE = 1e-6  # how far rounding may take a real solution off the reals or past |cos| = 1
LIMITED = (0, 1, 3, 5)  # pan, lift, elbow flex, wrist flex: the joints whose limits a given roll can violate
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


@kernel()
def wrap(angle: float) -> float:
    """An angle in [-pi, pi), as torch's `(angle + pi).remainder(2 pi) - pi`."""
    shifted = angle + math.pi
    return shifted - 2.0 * math.pi * math.floor(shifted / (2.0 * math.pi)) - math.pi


@kernel()
def _matmul(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]


@kernel()
def _rotation(axis: int, angle: float, out: np.ndarray) -> None:
    """Rotation about x (0), y (1) or z (2) by `angle`, into out [3, 3]."""
    c, s = math.cos(angle), math.sin(angle)
    out[:, :] = 0.0
    out[axis, axis] = 1.0
    i, j = (axis + 1) % 3, (axis + 2) % 3
    out[i, i], out[i, j], out[j, i], out[j, j] = c, -s, s, c


@kernel(inline=True)
def _both_branches(d, rotation, t, t3, offset, a, b, limits, R, step, product, forearm_R, q, violation):  # fmt: skip
    """Both branches of target t (wrist centre d[t] from the pan joint's origin, tool rotation rotation[t]) at
    upper-arm roll t3: q [2, 7] and each one's largest limit violation [2] (`INFEASIBLE` and more where the branch
    has no real solution). R, step, product and forearm_R [3, 3] are scratch."""
    dx, dy, dz = d[t, 0], d[t, 1], d[t, 2]
    rho = max(math.hypot(dx, dy), 1e-12)
    phi = math.atan2(dy, dx)
    K = dx * dx + dy * dy + dz * dz + offset * offset - a * a - b * b
    s3, c3 = math.sin(t3), math.cos(t3)
    s3sq = s3 * s3
    A = rho * rho * (1.0 - s3sq * (offset * offset) / (a * a))
    Bq = s3sq * offset * rho * K / (a * a)
    C = s3sq * (b * b - K * K / (4 * a * a)) - rho * rho
    disc = Bq * Bq - 4 * A * C
    for branch in range(2):
        sign = -1.0 if branch == 0 else 1.0
        x = (-Bq + sign * math.sqrt(max(disc, 0.0))) / (2 * A)  # cos(alpha)
        c4 = (K - 2 * offset * rho * x) / (2 * a * b)
        deficit = max(math.sqrt(max(-disc, 0.0)) / (2 * A), abs(x) - 1, abs(c4) - 1)
        x, c4 = min(max(x, -1.0), 1.0), min(max(c4, -1.0), 1.0)
        s4 = -math.sqrt(1 - c4 * c4)
        alpha = math.atan2(b * s3 * s4 / rho, x)
        pan = wrap(phi - alpha)
        elbow = math.atan2(s4, c4)
        wx = math.cos(pan) * dx + math.sin(pan) * dy - offset
        vx, vz = a + b * c4, -b * s4 * c3
        lift = math.atan2(wx * vz - dz * vx, wx * vx + dz * vz)
        # base_R_forearm = Rz(pan) Ry(lift) Rx(roll) Ry(elbow); forearm_R_tool = Rx(forearm) Ry(flex) Rx(wrist)
        _rotation(2, pan, R)
        _rotation(1, lift, step)
        _matmul(R, step, product)
        _rotation(0, t3, step)
        _matmul(product, step, R)
        _rotation(1, elbow, step)
        _matmul(R, step, forearm_R)
        for i in range(3):
            for j in range(3):
                R[i, j] = (
                    forearm_R[0, i] * rotation[t, 0, j]
                    + forearm_R[1, i] * rotation[t, 1, j]
                    + forearm_R[2, i] * rotation[t, 2, j]
                )
        sin_flex = math.hypot(R[1, 0], R[2, 0])
        flex = math.atan2(-sin_flex, R[0, 0])
        if sin_flex < 1e-9:  # wrist flex at 0: only forearm roll + wrist roll is determined
            forearm, wrist = 0.0, math.atan2(R[2, 1], R[1, 1])
        else:
            forearm, wrist = math.atan2(-R[1, 0], R[2, 0]), math.atan2(-R[0, 1], -R[0, 2])
        joints = (pan, lift, t3, elbow, wrap(forearm), flex, wrap(wrist))
        over = 0.0
        for k in range(7):
            q[branch, k] = joints[k]
        for k in LIMITED:
            over = max(over, limits[k, 0] - joints[k], joints[k] - limits[k, 1])
        violation[branch] = INFEASIBLE + deficit if deficit > FEASIBILITY_TOLERANCE else over


@kernel()
def branches(d, rotation, roll, lift_offset, upper, fore, limits, q, violation):  # fmt: skip
    """Both branches at roll angles [B, S] for wrist centres d [B, 3] (from the pan joint's origin) and tool
    rotations [B, 3, 3]: writes q [B, S, 2, 7] and each solution's largest limit violation [B, S, 2]
    (`INFEASIBLE` and more where the branch has no real solution). The equations are `kinematics.pr2_ik`'s."""
    R, step, product, forearm_R = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    for t in range(d.shape[0]):
        for s_index in range(roll.shape[1]):
            _both_branches(d, rotation, t, roll[t, s_index], lift_offset, upper, fore, limits, R, step, product,
                           forearm_R, q[t, s_index], violation[t, s_index])  # fmt: skip


@kernel(inline=True)
def _least_at(d, rotation, t, t3, offset, a, b, limits, R, step, product, forearm_R, q, violation):  # fmt: skip
    """`_both_branches` of target t at roll t3 into q [2, 7] and violation [2], and the branch of least violation
    (the first on a tie; NaN counts as least, as torch's `min`)."""
    _both_branches(d, rotation, t, t3, offset, a, b, limits, R, step, product, forearm_R, q, violation)
    first, second = violation[0], violation[1]
    return 1 if (second < first or (math.isnan(second) and not math.isnan(first))) else 0


@kernel(inline=True)
def _nan_min(x, y):  # fmt: skip
    """min(x, y), NaN where either is (as torch's `minimum`)."""
    return math.nan if math.isnan(x) or math.isnan(y) else min(x, y)


@kernel()
def refine(d, rotation, low, high, lift_offset, upper, fore, limits, iterations, q, violation):  # fmt: skip
    """Golden-section search of the upper-arm roll in [low, high] [B] for the least violation of either branch, per
    target (d [B, 3], rotation [B, 3, 3] as in `branches`): the best solution seen into q [B, 7] and its
    violation [B], after `iterations` steps or once it is 0 (no later step could then change the solution)."""
    R, step, product, forearm_R = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    pair_q, pair_violation = np.empty((2, 7)), np.empty(2)
    q_left, q_right = np.empty(7), np.empty(7)
    for t in range(d.shape[0]):
        lo, hi = low[t], high[t]
        left, right = hi - GOLDEN * (hi - lo), lo + GOLDEN * (hi - lo)
        branch = _least_at(d, rotation, t, left, lift_offset, upper, fore, limits, R, step, product, forearm_R,
                           pair_q, pair_violation)  # fmt: skip
        f_left = pair_violation[branch]
        q_left[:] = pair_q[branch]
        branch = _least_at(d, rotation, t, right, lift_offset, upper, fore, limits, R, step, product, forearm_R,
                           pair_q, pair_violation)  # fmt: skip
        f_right = pair_violation[branch]
        q_right[:] = pair_q[branch]
        q[t] = q_left if f_left <= f_right else q_right
        best = _nan_min(f_left, f_right)
        for _ in range(iterations):
            if best == 0.0:
                break
            keep = f_left <= f_right  # the least violation is in [low, right]: drop (right, high], else [low, left)
            if keep:
                hi = right
            else:
                lo = left
            new = hi - GOLDEN * (hi - lo) if keep else lo + GOLDEN * (hi - lo)
            branch = _least_at(d, rotation, t, new, lift_offset, upper, fore, limits, R, step, product, forearm_R,
                               pair_q, pair_violation)  # fmt: skip
            f_new = pair_violation[branch]
            if f_new < best:  # the best point seen, not the bracket's end: violation is flat (0) where feasible
                best = f_new
                q[t] = pair_q[branch]
            if keep:
                left, right, f_left, f_right = new, left, f_new, f_left
            else:
                left, right, f_left, f_right = right, new, f_right, f_new
        violation[t] = best
