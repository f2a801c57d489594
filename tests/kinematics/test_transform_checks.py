"""`check_transforms` (its compiled checks) against NumPy's reading of the same rules, on batches with defects."""

import re

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from kinematics.se3 import PoseError, check_transforms, make_transform

TOLERANCE = 1e-4


def reference(a: np.ndarray) -> str | None:
    """The message's start that NumPy's checks give: the first failing rule, at its first pose."""
    rules = (
        ("NaN or infinite entries in pose", ~np.isfinite(a).all((-1, -2))),
        ("bottom row is not (0, 0, 0, 1) in pose", np.abs(a[:, 3] - [0.0, 0.0, 0.0, 1.0]).max(-1) > TOLERANCE),
    )
    for message, bad in rules:
        if bad.any():
            return f"{message} {np.flatnonzero(bad)[0]}"
    R = a[:, :3, :3].astype(np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        skew = np.abs(R.transpose(0, 2, 1) @ R - np.eye(3)).max((-1, -2))
    bad = ~(skew <= TOLERANCE)
    if bad.any():
        return f"rotation is not orthonormal in pose {np.flatnonzero(bad)[0]}"
    bad = np.linalg.det(R) < 0
    if bad.any():
        return f"rotation is a reflection (det < 0) in pose {np.flatnonzero(bad)[0]}"
    return None


DEFECTS = {
    "nan": lambda T: T.__setitem__((1, 2), float("nan")),
    "inf": lambda T: T.__setitem__((0, 3), float("inf")),
    "bottom": lambda T: T.__setitem__((3, 0), 0.01),
    "skewed": lambda T: T.__setitem__((0, 1), T[0, 1] + 0.01),
    "huge": lambda T: T.__setitem__((2, 2), 1e30),
    "reflection": lambda T: T[:3, 0].neg_(),
}


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_the_first_failing_rule_is_reported_at_its_first_pose(dtype):
    generator = np.random.default_rng(4)
    for _ in range(60):
        rotations = torch.from_numpy(Rotation.random(50, random_state=generator).as_matrix())
        T = make_transform(rotations, torch.from_numpy(generator.normal(size=(50, 3)))).to(dtype)
        for name in generator.choice(list(DEFECTS), size=int(generator.integers(0, 4))):
            DEFECTS[name](T[int(generator.integers(50))])
        expected = reference(T.numpy())
        if expected is None:
            assert check_transforms(T, "poses") is T
        else:
            with pytest.raises(PoseError, match="^poses: " + re.escape(expected) + r"\b"):
                check_transforms(T, "poses")
