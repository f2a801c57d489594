"""Shared fixtures: the default arms (built once per session), seeded random configurations, and one torch thread."""

import pytest
import torch

from kinematics import HumanArm, PR2Arm


@pytest.fixture()
def one_torch_thread():
    """One intra-op thread, as each worker of a 2-core server has: two threads that wait for a core busy with
    other work spin, and slow small operations tenfold."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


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
