"""The checks of `kinematics.se3.check_transforms`, compiled (Numba): one pass over a batch of poses where NumPy
made some fifteen (36 ms for 10^5 poses, the IK's check of its targets; under 1 ms here)."""

from __future__ import annotations

import math

from kinematics.compiled import kernel


@kernel()
def transform_errors(a, tolerance):  # fmt: skip
    """For poses a [B, 4, 4] (float32 or float64, checked in their dtype), the first pose with a non-finite
    entry, the first whose bottom row is off (0, 0, 0, 1) by more than `tolerance` in an entry, the first whose
    rotation R has |R^T R - I| above `tolerance` in an entry (or NaN, from huge entries) and that excess, and
    the first whose rotation is a reflection (det < 0); -1 for a check that every pose passes."""
    nonfinite, bottom, skewed, reflection, excess = -1, -1, -1, -1, 0.0
    for b in range(a.shape[0]):
        R = a[b]
        if nonfinite < 0:
            for i in range(4):
                for j in range(4):
                    if not math.isfinite(R[i, j]):
                        nonfinite = b
        if bottom < 0:
            for j in range(4):
                if abs(R[3, j] - (1.0 if j == 3 else 0.0)) > tolerance:
                    bottom = b
        if skewed < 0:
            worst = 0.0
            for i in range(3):
                for j in range(3):
                    product = R[0, i] * R[0, j] + R[1, i] * R[1, j] + R[2, i] * R[2, j]
                    error = abs(product - (1.0 if i == j else 0.0))
                    if not error <= worst:  # NaN wins
                        worst = error
            if not worst <= tolerance:
                skewed, excess = b, worst
        if reflection < 0:
            det = (
                R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1])
                - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
                + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0])
            )
            if det < 0.0:
                reflection = b
    return nonfinite, bottom, skewed, excess, reflection
