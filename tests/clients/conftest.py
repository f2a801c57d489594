"""A planner shared by the robot side's ROS and distribution tests (one start instead of one per module), and the
client distribution's virtual environments, each built once."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from tests.clients import venvs
from tests.zenoh_live import Planner


@pytest.fixture(scope="session")
def shared_planner() -> Iterator[Planner]:
    running = Planner().start()
    try:
        yield running.wait_ready()
    finally:
        assert running.stop()


@pytest.fixture(scope="session")
def client_venv(tmp_path_factory: pytest.TempPathFactory) -> Callable[[str], Path]:
    """`client_venv(name)`: the venv `name` of `tests.clients.venvs.VENVS`, built on first use."""
    built: dict[str, Path] = {}

    def get(name: str) -> Path:
        if name not in built:
            built[name] = venvs.build(name, tmp_path_factory.mktemp(f"distribution-{name}"))
        return built[name]

    return get
