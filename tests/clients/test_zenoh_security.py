"""zenoh user/password authentication on loopback: a planner (`handover serve --zenoh --zenoh-config`) whose
configuration file names a password dictionary answers a robot with credentials and never sees one without, or
with a wrong password. Planner and robots each run in their own process (explicit tcp/127.0.0.1 endpoints,
multicast scouting off)."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.zenoh_live import ROOT, Planner
from tests.zenoh_robot import HANDOVER_ROBOT

# A robot's session: its planners, and the URDF query's answer (or the client's error).
ASK = """
import json, sys
from clients.zenoh import NoPlannerError, Retry, ZenohClient
endpoint, config = sys.argv[1], sys.argv[2] or None
with ZenohClient([endpoint], config_file=config, retry=Retry(retries=2, backoff_s=0.1), timeout_s=60) as client:
    planners = client.planners(timeout_s=2)
    try:
        urdf = "<robot" in client.pr2_urdf()
    except NoPlannerError as error:
        urdf = f"{type(error).__name__}: {error}"
print(json.dumps({"planners": planners, "urdf": urdf}))
"""


class SecuredPlanner(Planner):
    """A planner with a zenoh configuration file."""

    def __init__(self, config: Path):
        super().__init__()
        self.config = config

    def arguments(self) -> list[str]:
        return [*super().arguments(), "--zenoh-config", str(self.config)]


def usrpwd(folder: Path, name: str, **auth: str) -> Path:
    (folder / name).write_text(json.dumps({"transport": {"auth": {"usrpwd": auth}}}))
    return folder / name


@pytest.fixture(scope="module")
def secured(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Planner, Path]]:
    folder = tmp_path_factory.mktemp("zenoh-auth")
    (folder / "passwords.txt").write_text("robot:robot-password\nplanner:planner-password\n")
    config = usrpwd(
        folder,
        "planner.json5",
        user="planner",
        password="planner-password",
        dictionary_file=str(folder / "passwords.txt"),
    )
    usrpwd(folder, "robot.json5", user="robot", password="robot-password")
    usrpwd(folder, "wrong.json5", user="robot", password="not-the-password")
    usrpwd(folder, "stranger.json5", user="stranger", password="robot-password")
    planner = SecuredPlanner(config).start()
    try:
        yield planner.wait_ready(), folder
    finally:
        assert planner.stop()


def ask(endpoint: str, configs: list[Path | None]) -> list[Any]:
    """What robots with these configuration files (None: none) see, each in its own process, all at once."""
    processes = [
        subprocess.Popen(
            [sys.executable, "-c", ASK, endpoint, "" if config is None else str(config)],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for config in configs
    ]
    results = []
    for process in processes:
        out, err = process.communicate(timeout=90)
        assert process.returncode == 0, err
        results.append(json.loads(out.splitlines()[-1]))
    return results


def test_a_planner_with_user_password_answers_only_robots_with_credentials(secured):
    planner, folder = secured
    admitted, *refused = ask(
        planner.endpoint, [folder / "robot.json5", None, folder / "wrong.json5", folder / "stranger.json5"]
    )
    assert admitted["urdf"] is True and len(admitted["planners"]) == 1, admitted
    nothing = {"planners": [], "urdf": "NoPlannerError: no planner answered on handover/v1/models/pr2.urdf in 3 tries"}
    assert refused == [nothing] * 3


def test_handover_robot_takes_the_configuration_file(secured):
    planner, folder = secured
    command = [HANDOVER_ROBOT, "planners", "--connect", planner.endpoint]
    admitted = subprocess.run(
        [*command, "--zenoh-config", str(folder / "robot.json5")], capture_output=True, text=True, timeout=60
    )
    assert admitted.returncode == 0 and len(admitted.stdout.split()) == 1, admitted.stderr
    refused = subprocess.run(command, capture_output=True, text=True, timeout=60)
    assert refused.returncode == 1 and "no planner answered" in refused.stderr
