"""Capsule distances against coal, for numpy and torch alike; the capsules that bound URDF solids."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from capsules.distance import capsule_distance, closest_points, pairwise, segment_distance
from capsules.shapes import bounding_capsules, without_contained
from kinematics.urdf import capsule, rpy_matrix
from tests.reference_capsules import coal_distance, coal_nearest_points


def random_capsules(count: int, seed: int) -> list[np.ndarray]:
    """Segments and radii with the degenerate cases among them: points, and parallel segments."""
    generator = np.random.default_rng(seed)
    p1, q1, p2, q2 = (generator.normal(size=(count, 3)) * 0.3 for _ in range(4))
    q1[:50] = p1[:50]  # points against segments
    q2[25:75] = p2[25:75]  # and points against points
    q2[100:150] = p2[100:150] + 0.7 * (q1[100:150] - p1[100:150])  # parallel
    r1, r2 = generator.uniform(0.005, 0.1, count), generator.uniform(0.005, 0.1, count)
    return [p1, q1, r1, p2, q2, r2]


@pytest.mark.parametrize("xp", [np, torch], ids=["numpy", "torch"])
def test_capsule_distances_agree_with_coal_to_a_micrometre(xp):
    arrays = random_capsules(600, 0)
    values = arrays if xp is np else [torch.tensor(a) for a in arrays]
    ours = np.asarray(capsule_distance(*values, xp))
    reference = np.array([coal_distance(*(a[i] for a in arrays)) for i in range(600)])
    apart = reference > 0  # coal reports overlapping capsules as 0 or a penetration depth of its own
    assert apart.sum() > 300 and (~apart).sum() > 20
    np.testing.assert_allclose(ours[apart], reference[apart], atol=1e-6)
    assert (ours[~apart] <= 1e-9).all()


def test_the_compiled_segment_distance_is_the_batched_one_with_its_degenerate_cases():
    """`kinematics.capsule_bounds.segment_distance` (the planner's least gaps) against `capsules.distance`'s, on
    points, parallel segments and general ones."""
    from kinematics.capsule_bounds import segment_distance as compiled

    p1, q1, _, p2, q2, _ = random_capsules(600, 1)
    q1[200:210] = p1[200:210] + 1e-7  # segments shorter than EPSILON's square root: points too
    batched = segment_distance(p1, q1, p2, q2, np)
    scalar = np.array([compiled(p1[i], q1[i], p2[i], q2[i]) for i in range(600)])
    np.testing.assert_allclose(scalar, batched, rtol=0, atol=1e-15)


@pytest.mark.parametrize("xp", [np, torch], ids=["numpy", "torch"])
def test_the_closest_points_lie_on_the_segments_at_their_distance_and_are_coals(xp):
    p1, q1, r1, p2, q2, r2 = arrays = random_capsules(600, 3)
    values = arrays if xp is np else [torch.tensor(a) for a in arrays]
    on1, on2 = (np.asarray(points) for points in closest_points(values[0], values[1], values[3], values[4], xp))
    np.testing.assert_allclose(np.linalg.norm(on1 - on2, axis=-1), segment_distance(p1, q1, p2, q2, np), atol=1e-12)
    for on, start, end in ((on1, p1, q1), (on2, p2, q2)):  # on its segment: the segment's distance to it is 0
        assert (segment_distance(on, on, start, end, np) < 1e-12).all()
    # Where the closest points are unique (apart, not parallel), the surface points towards each other are coal's.
    gap = np.asarray(capsule_distance(*values, xp))
    unique = (gap > 1e-3) & ~np.isin(np.arange(600), np.arange(100, 150))
    direction = (on2 - on1) / np.linalg.norm(on2 - on1, axis=-1, keepdims=True)
    surface1, surface2 = on1 + r1[:, None] * direction, on2 - r2[:, None] * direction
    for i in np.flatnonzero(unique):
        reference1, reference2 = coal_nearest_points(*(a[i] for a in arrays))
        np.testing.assert_allclose(surface1[i], reference1, atol=1e-6)
        np.testing.assert_allclose(surface2[i], reference2, atol=1e-6)
    assert unique.sum() > 300


def test_pairwise_gaps_are_every_pair_of_the_two_sets():
    p1, q1, r1, p2, q2, r2 = random_capsules(12, 1)
    gaps = pairwise(p1[:4], q1[:4], r1[:4], p2[:3], q2[:3], r2[:3], np)
    assert gaps.shape == (4, 3)
    for i in range(4):
        for j in range(3):
            assert gaps[i, j] == pytest.approx(float(capsule_distance(p1[i], q1[i], r1[i], p2[j], q2[j], r2[j], np)))


def inside(points: np.ndarray, capsules: list) -> np.ndarray:
    """[N]: the points within some capsule (point-segment distance <= radius)."""
    start, end, radius = (np.array([c[i] for c in capsules]) for i in range(3))
    return (capsule_distance(points[:, None], points[:, None], 0.0, start, end, radius, np) <= 1e-12).any(-1)


@pytest.mark.parametrize(
    ("kind", "size"),
    [("box", (0.668, 0.668, 0.28)), ("box", (0.065, 0.012, 0.025)), ("cylinder", (0.12, 0.4)), ("sphere", (0.1,))],
)
def test_the_bounding_capsules_contain_the_solid(kind, size):
    rpy, centre = (0.3, -0.7, 1.1), np.array([0.1, -0.2, 0.3])
    rotation = rpy_matrix(rpy)
    capsules = bounding_capsules(kind, size, rotation.tolist(), centre.tolist())
    generator = np.random.default_rng(2)
    if kind == "box":
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * np.array(size) / 2
        local = np.vstack([corners, generator.uniform(-0.5, 0.5, (2000, 3)) * np.array(size)])
    elif kind == "cylinder":
        radius, length = size
        angle = generator.uniform(0, 2 * math.pi, 2000)
        rim = np.stack([radius * np.cos(angle), radius * np.sin(angle), generator.uniform(-0.5, 0.5, 2000) * length])
        local = rim.T
    else:
        direction = generator.normal(size=(2000, 3))
        local = size[0] * direction / np.linalg.norm(direction, axis=1, keepdims=True)
    points = local @ rotation.T + centre
    assert inside(points, capsules).all()


def test_a_urdf_capsule_is_one_capsule_and_an_unknown_solid_is_refused():
    shapes = capsule((0.08, 0.0, 0.0), (0.37, 0.0, 0.0), 0.065)  # a cylinder and a sphere at each end
    bounds = [c for s in shapes for c in bounding_capsules(s.kind, s.size, rpy_matrix(s.rpy).tolist(), s.xyz)]
    (kept,) = without_contained(bounds)
    np.testing.assert_allclose(kept[0], (0.08, 0.0, 0.0), atol=1e-12)
    np.testing.assert_allclose(kept[1], (0.37, 0.0, 0.0), atol=1e-12)
    assert kept[2] == 0.065
    with pytest.raises(ValueError, match="mesh"):
        bounding_capsules("mesh", (1.0,), np.eye(3).tolist(), (0.0, 0.0, 0.0))


def test_least_gap_of_placed_pairs_is_the_least_checked_gap_where_it_is_below_the_threshold():
    """`kinematics.capsules.least_gap` over n pairs of placed sets (the compiled kernel: sphere bounds, exact
    distances for the near pairs only) against every checked pair's exact gap by `capsules.distance`: equal where
    the least gap is below `below`, a lower bound not below it elsewhere."""
    from kinematics import capsules as placed

    generator = torch.Generator().manual_seed(5)
    A, B, m, b, n, below = 4, 6, 50, 30, 3000, 0.15
    first = placed.CapsuleSet(
        tuple(f"a{i}" for i in range(A)),
        *(torch.zeros(A, 3) for _ in range(2)),
        torch.rand(A, generator=generator, dtype=torch.float64) * 0.05,
    )
    second = placed.CapsuleSet(
        tuple(f"b{j}" for j in range(B)),
        *(torch.zeros(B, 3) for _ in range(2)),
        torch.rand(B, generator=generator, dtype=torch.float64) * 0.05,
    )

    def segments(count: int, per: int) -> tuple[torch.Tensor, torch.Tensor]:  # 20 cm long, in a 1.5 m cube
        start = 1.5 * torch.rand(count, per, 3, generator=generator, dtype=torch.float64)
        return start, start + 0.2 * torch.nn.functional.normalize(
            torch.randn(count, per, 3, generator=generator, dtype=torch.float64), dim=-1
        )

    segments1, segments2 = segments(m, A), segments(b, B)
    at1, at2 = torch.randint(m, (n,), generator=generator), torch.randint(b, (n,), generator=generator)
    checked = torch.rand(A, B, generator=generator) > 0.3
    every = pairwise(
        segments1[0][at1], segments1[1][at1], first.radius, segments2[0][at2], segments2[1][at2], second.radius, torch
    )
    exact = torch.where(checked, every, torch.inf).flatten(1).amin(-1)
    gap = placed.least_gap(first, segments1, at1, second, segments2, at2, below, checked)
    close = exact < below
    assert 500 < int(close.sum()) < n - 500
    torch.testing.assert_close(gap[close], exact[close], rtol=0, atol=1e-15)
    assert (gap[~close] >= below).all() and (gap[~close] <= exact[~close] + 1e-15).all()
