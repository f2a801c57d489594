"""Shared fixtures: the default arms (built once per session) and seeded random configurations."""

import pytest
import torch

from kinematics import HumanArm, PR2Arm


@pytest.fixture(scope="session")
def right_arm() -> HumanArm:
    return HumanArm(stature=1.75, side="right")


@pytest.fixture(scope="session")
def left_arm() -> HumanArm:
    return HumanArm(stature=1.75, side="left")


@pytest.fixture(scope="session")
def pr2() -> PR2Arm:
    return PR2Arm(torso=0.2)


def random_configurations(limits: torch.Tensor, count: int, seed: int) -> torch.Tensor:
    """`count` configurations uniform within `limits` [dof, 2] (float64)."""
    generator = torch.Generator().manual_seed(seed)
    unit = torch.rand(count, limits.shape[0], generator=generator, dtype=torch.float64)
    return limits[:, 0] + unit * (limits[:, 1] - limits[:, 0])
