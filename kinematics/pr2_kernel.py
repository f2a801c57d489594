"""The PR2 arm's closed form at given upper-arm roll angles (`kinematics.pr2_ik`), compiled (Numba): both
branches of every (target, roll) pair in float64 scalars. The refinement evaluates a few targets at a time, for
which the same steps as torch operations cost far more in dispatch than in arithmetic."""

from __future__ import annotations

import math

import numpy as np

from kinematics.compiled import kernel

INFEASIBLE = 10.0  # violation of a branch without a real solution (above any limit violation in radians)
FEASIBILITY_TOLERANCE = 1e-6  # how far rounding may take a real solution off the reals or past |cos| = 1
LIMITED = (0, 1, 3, 5)  # pan, lift, elbow flex, wrist flex: the joints whose limits a given roll can violate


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


@kernel()
def branches(d, rotation, roll, lift_offset, upper, fore, limits, q, violation):  # fmt: skip
    """Both branches at roll angles [B, S] for wrist centres d [B, 3] (from the pan joint's origin) and tool
    rotations [B, 3, 3]: writes q [B, S, 2, 7] and each solution's largest limit violation [B, S, 2]
    (`INFEASIBLE` and more where the branch has no real solution). The equations are `kinematics.pr2_ik`'s."""
    offset, a, b = lift_offset, upper, fore
    R = np.empty((3, 3))
    step = np.empty((3, 3))
    product = np.empty((3, 3))
    forearm_R = np.empty((3, 3))
    for t in range(d.shape[0]):
        dx, dy, dz = d[t, 0], d[t, 1], d[t, 2]
        rho = max(math.hypot(dx, dy), 1e-12)
        phi = math.atan2(dy, dx)
        K = dx * dx + dy * dy + dz * dz + offset * offset - a * a - b * b
        for s_index in range(roll.shape[1]):
            t3 = roll[t, s_index]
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
                    q[t, s_index, branch, k] = joints[k]
                for k in LIMITED:
                    over = max(over, limits[k, 0] - joints[k], joints[k] - limits[k, 1])
                violation[t, s_index, branch] = INFEASIBLE + deficit if deficit > FEASIBILITY_TOLERANCE else over
