"""The super-Fibonacci orientation grid: valid, deterministic, and covering SO(3) better than random draws."""

import pytest
import torch
from scipy.spatial.transform import Rotation

from kinematics.so3 import covering_angle, super_fibonacci


def test_grid_is_deterministic_and_made_of_rotations():
    grid = super_fibonacci(100)
    assert torch.equal(grid, super_fibonacci(100))
    eye = torch.eye(3, dtype=torch.float64).expand(100, 3, 3)
    torch.testing.assert_close(grid.transpose(-1, -2) @ grid, eye, atol=1e-12, rtol=0)
    assert (torch.linalg.det(grid) > 0).all()


def test_coverage_shrinks_with_count_and_beats_random_rotations():
    probes = torch.tensor(Rotation.random(4000, random_state=1).as_matrix())
    covering = {n: covering_angle(super_fibonacci(n), probes).item() for n in (16, 64, 256)}
    assert covering[16] > covering[64] > covering[256]
    # Covering radius of N well-spread rotations scales as N^(-1/3): 4x the count, about 0.63x the radius.
    assert covering[256] / covering[64] < 0.75
    random_grid = torch.tensor(Rotation.random(64, random_state=2).as_matrix())
    assert covering[64] < covering_angle(random_grid, probes).item()


def test_bad_count_is_refused():
    with pytest.raises(ValueError, match="orientation count"):
        super_fibonacci(0)
