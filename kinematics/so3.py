"""Deterministic near-uniform grids on SO(3)."""

from __future__ import annotations

import math

import torch
from pytorch_kinematics.transforms import quaternion_to_matrix

from kinematics.se3 import rotation_angle

# Constants of the super-Fibonacci spiral (Alexa, CVPR 2022): sqrt(2) and the real root of x^4 = x + 4.
PHI = math.sqrt(2.0)
PSI = 1.533751168755204288118041


def super_fibonacci(count: int, dtype: torch.dtype = torch.float64) -> torch.Tensor:
    """`count` rotations [count, 3, 3] from the super-Fibonacci spiral: deterministic, near-uniform on SO(3)."""
    if not isinstance(count, int) or count < 1:
        raise ValueError(f"orientation count: expected a positive integer, got {count!r}")
    s = torch.arange(count, dtype=torch.float64) + 0.5
    t = s / count
    r, R = t.sqrt(), (1.0 - t).sqrt()
    alpha, beta = 2.0 * math.pi * s / PHI, 2.0 * math.pi * s / PSI
    xyzw = torch.stack((r * alpha.sin(), r * alpha.cos(), R * beta.sin(), R * beta.cos()), -1)
    wxyz = xyzw[:, [3, 0, 1, 2]]
    return quaternion_to_matrix(wxyz).to(dtype)


def covering_angle(grid: torch.Tensor, probes: torch.Tensor) -> torch.Tensor:
    """Largest, over rotations `probes` [P, 3, 3], of the angle to the nearest rotation of `grid` [N, 3, 3]."""
    relative = grid.transpose(-1, -2).unsqueeze(0) @ probes.unsqueeze(1)  # [P, N, 3, 3]
    return rotation_angle(relative).amin(-1).amax()
