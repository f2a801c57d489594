"""The least gap of `kinematics.capsules.least_gap`, compiled (Numba): per pair of placed capsule sets, the least
gap over their checked capsule pairs, exact for the pairs whose bounding spheres come close, a bound for the rest.

A capsule lies within `reach` (half its segment's length plus its radius) of its segment's centre, so two
capsules are at least |centre1 - centre2| - reach1 - reach2 apart; only the pairs where that is below the
threshold get the exact distance (`segment_distance`, the clamped closest points of `capsules.distance` in
scalars, its degenerate cases the same). As torch the near pairs were gathered into tensors per check; here
each pair's A x B capsules stay in registers.
"""

from __future__ import annotations

import math

from capsules.distance import EPSILON
from kinematics.compiled import kernel


@kernel(inline=True)
def _clip(x: float) -> float:
    return min(max(x, 0.0), 1.0)


@kernel(inline=True)
def segment_distance(p1, q1, p2, q2):  # fmt: skip
    """The distance between segments p1-q1 and p2-q2 (arrays [3]): `capsules.distance.segment_distance`'s steps."""
    d10, d11, d12 = q1[0] - p1[0], q1[1] - p1[1], q1[2] - p1[2]
    d20, d21, d22 = q2[0] - p2[0], q2[1] - p2[1], q2[2] - p2[2]
    r0, r1, r2 = p1[0] - p2[0], p1[1] - p2[1], p1[2] - p2[2]
    a, e = d10 * d10 + d11 * d11 + d12 * d12, d20 * d20 + d21 * d21 + d22 * d22
    b, c, f = d10 * d20 + d11 * d21 + d12 * d22, d10 * r0 + d11 * r1 + d12 * r2, d20 * r0 + d21 * r1 + d22 * r2
    point1, point2 = a <= EPSILON, e <= EPSILON
    safe_a, safe_e = 1.0 if point1 else a, 1.0 if point2 else e
    denominator = a * e - b * b
    parallel = denominator <= EPSILON * (1.0 if point1 or point2 else a * e)
    s = 0.0 if parallel else _clip((b * f - c * e) / denominator)
    t = (b * s + f) / safe_e
    if t < 0.0:
        s = _clip(-c / safe_a)
    elif t > 1.0:
        s = _clip((b - c) / safe_a)
    t = _clip(t)
    if point1:
        s = 0.0
    elif point2:
        s = _clip(-c / safe_a)
    if point2:
        t = 0.0
    elif point1:
        t = _clip(f / safe_e)
    g0, g1, g2 = r0 + s * d10 - t * d20, r1 + s * d11 - t * d21, r2 + s * d12 - t * d22
    return math.sqrt(g0 * g0 + g1 * g1 + g2 * g2)


@kernel()
def least_gaps(start1, end1, radius1, centre1, reach1, at1, start2, end2, radius2, centre2, reach2, at2, checked,
               below, least):  # fmt: skip
    """For n pairs (set 1 placed as `at1` [n] of segments start1, end1 [m, A, 3] with radii [A], bounding
    spheres centre1 [m, A, 3] and reach1 [m, A]; set 2 as `at2` [n] of [b, B, ...]): least [n] = the least gap
    over the `checked` [A, B] pairs, exact for those whose sphere bound is below `below`, the bound for the
    others (inf where none is checked)."""
    A, B = checked.shape
    for pair in range(at1.shape[0]):
        first, second = at1[pair], at2[pair]
        low = math.inf
        for i in range(A):
            for j in range(B):
                if not checked[i, j]:
                    continue
                dx = centre1[first, i, 0] - centre2[second, j, 0]
                dy = centre1[first, i, 1] - centre2[second, j, 1]
                dz = centre1[first, i, 2] - centre2[second, j, 2]
                gap = math.sqrt(dx * dx + dy * dy + dz * dz) - reach1[first, i] - reach2[second, j]
                if gap < below:
                    distance = segment_distance(start1[first, i], end1[first, i], start2[second, j], end2[second, j])
                    gap = distance - radius1[i] - radius2[j]
                low = min(low, gap)
        least[pair] = low
