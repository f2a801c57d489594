"""Distances between capsules (segments with a radius), batched, for numpy arrays or torch tensors alike.

`xp` is the array module (`numpy` or `torch`): the code uses only what both have (`xp.where`, `xp.clip`,
`xp.sqrt`, arithmetic, `.sum(-1)`), so the robot side's check and the planner's are the same code. The closest
points of two segments follow Ericson's clamped solution (Real-Time Collision Detection, 5.1.9), with the
degenerate cases (a segment of zero length, parallel segments) handled in the same batched expressions.
"""

from __future__ import annotations

from typing import Any, Tuple

EPSILON = 1e-12  # squared lengths (m^2) below this are points; parallel segments below this of a e - b^2


def _parameters(p1: Any, q1: Any, p2: Any, q2: Any, xp: Any) -> Tuple[Any, Any, Any, Any, Any]:
    """Where segments p1-q1 and p2-q2 come closest: s and t [...] along each (0 at p, 1 at q), with d1 = q1 - p1,
    d2 = q2 - p2 and r = p1 - p2 [..., 3]."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e = (d1 * d1).sum(-1), (d2 * d2).sum(-1)
    b, c, f = (d1 * d2).sum(-1), (d1 * r).sum(-1), (d2 * r).sum(-1)
    point1, point2 = a <= EPSILON, e <= EPSILON
    safe_a, safe_e = xp.where(point1, 1.0, a), xp.where(point2, 1.0, e)
    denominator = a * e - b * b
    parallel = denominator <= EPSILON * xp.where(point1 | point2, 1.0, a * e)
    # s on the first segment where the infinite lines are closest (0 for parallel ones), then t for that s,
    # then s again for t clamped to the second segment.
    s = xp.where(parallel, 0.0, xp.clip((b * f - c * e) / xp.where(parallel, 1.0, denominator), 0.0, 1.0))
    t = (b * s + f) / safe_e
    s = xp.where(t < 0.0, xp.clip(-c / safe_a, 0.0, 1.0), xp.where(t > 1.0, xp.clip((b - c) / safe_a, 0.0, 1.0), s))
    t = xp.clip(t, 0.0, 1.0)
    # A point against a segment, or two points.
    s = xp.where(point1, 0.0, xp.where(point2, xp.clip(-c / safe_a, 0.0, 1.0), s))
    t = xp.where(point2, 0.0, xp.where(point1, xp.clip(f / safe_e, 0.0, 1.0), t))
    return s, t, d1, d2, r


def segment_distance(p1: Any, q1: Any, p2: Any, q2: Any, xp: Any) -> Any:
    """The distance [...] between segments p1-q1 and p2-q2 (points [..., 3], broadcast together)."""
    s, t, d1, d2, r = _parameters(p1, q1, p2, q2, xp)
    gap = r + s[..., None] * d1 - t[..., None] * d2
    return xp.sqrt((gap * gap).sum(-1))


def closest_points(p1: Any, q1: Any, p2: Any, q2: Any, xp: Any) -> Tuple[Any, Any]:
    """The points [..., 3] of segments p1-q1 and p2-q2 (broadcast together) where they come closest, one on each
    (of several such pairs, as for parallel segments, the one `segment_distance` measures)."""
    s, t, d1, d2, _ = _parameters(p1, q1, p2, q2, xp)
    return p1 + s[..., None] * d1, p2 + t[..., None] * d2


def capsule_distance(start1: Any, end1: Any, radius1: Any, start2: Any, end2: Any, radius2: Any, xp: Any) -> Any:
    """The gap [...] between capsules (segments [..., 3], radii [...], broadcast together): the segments' distance
    less both radii, negative where they overlap."""
    return segment_distance(start1, end1, start2, end2, xp) - radius1 - radius2


def pairwise(start1: Any, end1: Any, radius1: Any, start2: Any, end2: Any, radius2: Any, xp: Any) -> Any:
    """Gaps [..., A, B] between every capsule of a set [..., A] (segments [..., A, 3], radii [A] or [..., A]) and
    every capsule of another [..., B]."""
    return capsule_distance(
        start1[..., :, None, :],
        end1[..., :, None, :],
        radius1[..., :, None],
        start2[..., None, :, :],
        end2[..., None, :, :],
        radius2[..., None, :],
        xp,
    )
