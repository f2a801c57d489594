"""Capsules that bound a URDF solid, from its kind, size and pose in its link (plain numbers, no arrays).

- sphere: the capsule of zero length at its centre, same radius (exact);
- cylinder: the segment along its axis over its whole length, same radius (the cylinder plus two caps);
- box: sliced across its middle side into slices about as wide as its shortest side, each bounded by the segment
  along the longest side over that side's length with the radius half the diagonal of the slice's cross-section
  (every corner within one; the capsules reach past the box's ends by that radius).

A link's capsules drop the ones that lie inside another of the same link (the spheres at the ends of a URDF
capsule, a cylinder with a sphere at each end, are inside the cylinder's capsule).
"""

from __future__ import annotations

import math
from typing import List, Sequence, Tuple

Point = Tuple[float, float, float]
Capsule = Tuple[Point, Point, float]  # start, end (link coordinates), radius


def bounding_capsules(
    kind: str, size: Sequence[float], rotation: Sequence[Sequence[float]], centre: Sequence[float]
) -> List[Capsule]:
    """Capsules bounding a `kind` solid ("sphere", "cylinder", "box") of URDF `size`, turned by `rotation`
    (3 x 3 rows, link_R_solid) and centred at `centre` in its link; ValueError for another kind."""
    if kind == "sphere":
        (radius,) = size
        return [_capsule(centre, (0.0, 0.0, 1.0), 0.0, radius)]
    if kind == "cylinder":
        radius, length = size
        return [_capsule(centre, _column(rotation, 2), length / 2, radius)]
    if kind != "box":
        raise ValueError(f"no capsule bounds a {kind!r} solid (only sphere, cylinder and box)")
    longest, middle, shortest = sorted(range(3), key=lambda i: -size[i])
    slices = max(1, math.ceil(size[middle] / size[shortest] - 1e-9))
    width = size[middle] / slices
    radius = math.hypot(width / 2, size[shortest] / 2)
    axis, across = _column(rotation, longest), _column(rotation, middle)
    capsules = []
    for i in range(slices):
        offset = (i + 0.5) * width - size[middle] / 2
        capsules.append(_capsule([c + offset * a for c, a in zip(centre, across)], axis, size[longest] / 2, radius))
    return capsules


def _capsule(centre: Sequence[float], axis: Point, half: float, radius: float) -> Capsule:
    start = [c - half * a for c, a in zip(centre, axis)]
    end = [c + half * a for c, a in zip(centre, axis)]
    return (start[0], start[1], start[2]), (end[0], end[1], end[2]), float(radius)


def without_contained(capsules: Sequence[Capsule], tolerance: float = 1e-9) -> List[Capsule]:
    """The capsules (of one link) that no other of them contains; of two equal ones, the first."""
    kept = []
    for i, capsule in enumerate(capsules):
        inside = any(
            _contains(other, capsule, tolerance) and not (j > i and _contains(capsule, other, tolerance))
            for j, other in enumerate(capsules)
            if j != i
        )
        if not inside:
            kept.append(capsule)
    return kept


def _column(rotation: Sequence[Sequence[float]], i: int) -> Point:
    return float(rotation[0][i]), float(rotation[1][i]), float(rotation[2][i])


def _point_segment(point: Sequence[float], start: Sequence[float], end: Sequence[float]) -> float:
    d = [e - s for s, e in zip(start, end)]
    w = [p - s for s, p in zip(start, point)]
    length2 = sum(v * v for v in d)
    t = 0.0 if length2 == 0 else min(1.0, max(0.0, sum(a * b for a, b in zip(w, d)) / length2))
    return math.sqrt(sum((wi - t * di) ** 2 for wi, di in zip(w, d)))


def _contains(outer: Capsule, inner: Capsule, tolerance: float) -> bool:
    """Whether `outer` contains `inner` (both ends' balls inside: the distance to a segment is convex)."""
    start, end, radius = outer
    return all(_point_segment(p, start, end) + inner[2] <= radius + tolerance for p in inner[:2])
