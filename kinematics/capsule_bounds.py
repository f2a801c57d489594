"""The bounding-sphere test of `kinematics.capsules.least_gap`, compiled (Numba): per pair of placed capsule sets,
which capsule pairs come close enough to need their exact distance, and the least bound over the others.

A capsule lies within `reach` (half its segment's length plus its radius) of its segment's centre, so two
capsules are at least |centre1 - centre2| - reach1 - reach2 apart. As torch this was a [pairs, A, B, 3] tensor of
differences per check; here each pair's A x B spheres stay in registers.
"""

from __future__ import annotations

import math

from kinematics.compiled import kernel


@kernel()
def sphere_bounds(centre1, reach1, at1, centre2, reach2, at2, checked, below, near, least):  # fmt: skip
    """For n pairs (set 1 placed as `at1` [n] of centres [m, A, 3] and reaches [m, A], set 2 as `at2` [n] of
    [b, B, 3] and [b, B]): near [n, A, B] = whether a `checked` [A, B] pair's bound is below `below`, and least
    [n] = the least bound of the other checked pairs (inf where there is none)."""
    A, B = checked.shape
    for pair in range(at1.shape[0]):
        first, second = at1[pair], at2[pair]
        low = math.inf
        for i in range(A):
            for j in range(B):
                near[pair, i, j] = False
                if not checked[i, j]:
                    continue
                dx = centre1[first, i, 0] - centre2[second, j, 0]
                dy = centre1[first, i, 1] - centre2[second, j, 1]
                dz = centre1[first, i, 2] - centre2[second, j, 2]
                bound = math.sqrt(dx * dx + dy * dy + dz * dz) - reach1[first, i] - reach2[second, j]
                if bound < below:
                    near[pair, i, j] = True
                else:
                    low = min(low, bound)
        least[pair] = low
