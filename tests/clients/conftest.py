"""A planner shared by the robot side's ROS and distribution tests (one start instead of one per module)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from tests.zenoh_live import Planner


@pytest.fixture(scope="session")
def shared_planner() -> Iterator[Planner]:
    running = Planner().start()
    try:
        yield running.wait_ready()
    finally:
        assert running.stop()
