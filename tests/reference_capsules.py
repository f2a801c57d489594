"""Capsule distances by an independent collision library (coal, the Flexible Collision Library's successor, which
Pinocchio depends on): the tests' reference for `capsules.distance`."""

from __future__ import annotations

import coal
import numpy as np


def _placed(start: np.ndarray, end: np.ndarray, radius: float) -> tuple[coal.Capsule, coal.Transform3s]:
    """coal's capsule (along its z, centred) and its pose for a segment and a radius."""
    axis = end - start
    length = float(np.linalg.norm(axis))
    z = axis / length if length > 0 else np.array([0.0, 0.0, 1.0])
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return coal.Capsule(radius, length), coal.Transform3s(np.stack([x, np.cross(z, x), z], 1), (start + end) / 2)


def coal_distance(start1, end1, radius1, start2, end2, radius2) -> float:
    """The gap between two capsules by coal (0 or less where they touch or overlap)."""
    shape1, pose1 = _placed(np.asarray(start1, float), np.asarray(end1, float), float(radius1))
    shape2, pose2 = _placed(np.asarray(start2, float), np.asarray(end2, float), float(radius2))
    return coal.distance(shape1, pose1, shape2, pose2, coal.DistanceRequest(), coal.DistanceResult())


def coal_nearest_points(start1, end1, radius1, start2, end2, radius2) -> tuple[np.ndarray, np.ndarray]:
    """The points of two capsules' surfaces where coal finds them closest."""
    shape1, pose1 = _placed(np.asarray(start1, float), np.asarray(end1, float), float(radius1))
    shape2, pose2 = _placed(np.asarray(start2, float), np.asarray(end2, float), float(radius2))
    result = coal.DistanceResult()
    coal.distance(shape1, pose1, shape2, pose2, coal.DistanceRequest(), result)
    return np.array(result.getNearestPoint1()), np.array(result.getNearestPoint2())


def least_gap(first: tuple[np.ndarray, np.ndarray, np.ndarray], second: tuple[np.ndarray, np.ndarray, np.ndarray]):
    """The least coal gap between any capsule of one set (starts [A, 3], ends [A, 3], radii [A]) and any of
    another, with the pair (i, j)."""
    best = (np.inf, (-1, -1))
    for i in range(len(first[2])):
        for j in range(len(second[2])):
            gap = coal_distance(first[0][i], first[1][i], first[2][i], second[0][j], second[1][j], second[2][j])
            best = min(best, (gap, (i, j)))
    return best
