"""zenoh security on loopback: a planner (`handover serve --zenoh --zenoh-config`) listening on TLS only, with a
certificate of a test CA (made with the openssl command), and admitting the users of a password dictionary,
answers a robot that trusts the CA and has credentials, and never sees one without credentials, with a wrong
password or user, or that does not trust its certificate. Planner and robots each run in their own process
(explicit 127.0.0.1 endpoints, multicast scouting off)."""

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
    """A planner with a zenoh configuration file, listening on TLS."""

    def __init__(self, config: Path):
        super().__init__()
        self.config, self.endpoint = config, f"tls/127.0.0.1:{self.zenoh_port}"

    def arguments(self) -> list[str]:
        return [*super().arguments(), "--zenoh-config", str(self.config)]


def certificates(folder: Path) -> tuple[Path, Path, Path]:
    """A test CA's certificate, and a key and certificate it signed for 127.0.0.1."""
    ca, key, cert = folder / "ca.pem", folder / "key.pem", folder / "cert.pem"
    (folder / "ext.cnf").write_text("subjectAltName=IP:127.0.0.1\nbasicConstraints=CA:FALSE\n")
    new_key = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes", "-days", "2"]
    signed = ["-CA", ca, "-CAkey", folder / "ca.key", "-CAcreateserial", "-days", "2", "-extfile", folder / "ext.cnf"]
    for command in (
        ["req", "-x509", *new_key, "-keyout", folder / "ca.key", "-out", ca, "-subj", "/CN=test CA"],
        ["req", *new_key, "-keyout", key, "-out", folder / "cert.csr", "-subj", "/CN=planner"],
        ["x509", "-req", "-in", folder / "cert.csr", *signed, "-out", cert],
    ):
        subprocess.run(["openssl", *map(str, command)], check=True, capture_output=True)
    return ca, key, cert


def configuration(folder: Path, name: str, ca: Path | None = None, **usrpwd: str) -> Path:
    tls = {"root_ca_certificate": str(ca)} if ca is not None else {}
    (folder / name).write_text(json.dumps({"transport": {"auth": {"usrpwd": usrpwd}, "link": {"tls": tls}}}))
    return folder / name


@pytest.fixture(scope="module")
def secured(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Planner, dict[str, Path]]]:
    folder = tmp_path_factory.mktemp("zenoh-security")
    ca, key, cert = certificates(folder)
    (folder / "passwords.txt").write_text("robot:robot-password\nplanner:planner-password\n")
    config = folder / "planner.json5"
    tls = {"listen_private_key": str(key), "listen_certificate": str(cert)}
    usrpwd = {"user": "planner", "password": "planner-password", "dictionary_file": str(folder / "passwords.txt")}
    config.write_text(json.dumps({"transport": {"auth": {"usrpwd": usrpwd}, "link": {"tls": tls}}}))
    robots = {
        "admitted": configuration(folder, "robot.json5", ca, user="robot", password="robot-password"),
        "no credentials": configuration(folder, "anonymous.json5", ca),
        "a wrong password": configuration(folder, "wrong.json5", ca, user="robot", password="not-the-password"),
        "an unknown user": configuration(folder, "stranger.json5", ca, user="stranger", password="robot-password"),
        "not trusting the CA": configuration(folder, "untrusting.json5", user="robot", password="robot-password"),
    }
    planner = SecuredPlanner(config).start()
    try:
        yield planner.wait_ready(), robots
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


def test_a_planner_answers_only_robots_with_credentials_that_trust_its_certificate(secured):
    planner, robots = secured
    admitted, *refused = ask(planner.endpoint, list(robots.values()))
    assert admitted["urdf"] is True and len(admitted["planners"]) == 1, admitted
    nothing = {"planners": [], "urdf": "NoPlannerError: no planner answered on handover/v1/models/pr2.urdf in 3 tries"}
    assert dict(zip(list(robots)[1:], refused, strict=True)) == dict.fromkeys(list(robots)[1:], nothing)


def test_handover_robot_takes_the_configuration_file(secured):
    planner, robots = secured
    command = [HANDOVER_ROBOT, "planners", "--connect", planner.endpoint]
    admitted = subprocess.run(
        [*command, "--zenoh-config", str(robots["admitted"])], capture_output=True, text=True, timeout=60
    )
    assert admitted.returncode == 0 and len(admitted.stdout.split()) == 1, admitted.stderr
    refused = subprocess.run(
        [*command, "--zenoh-config", str(robots["no credentials"])], capture_output=True, text=True, timeout=60
    )
    assert refused.returncode == 1 and "no planner answered" in refused.stderr
