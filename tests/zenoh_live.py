"""Processes for the zenoh tests: planners (`handover serve --zenoh`) and robot-side scenarios, each in a fresh
interpreter, so that every zenoh session is opened in the process that uses it (none in the test process)."""

from __future__ import annotations

import json
import os
import re
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx

HANDOVER = Path(sys.executable).with_name("handover")
ROOT = Path(__file__).resolve().parents[1]
# A small search (a few tenths of a second; a default plan takes about a second) that yields one plan.
TINY_PLAN: dict[str, Any] = {
    "object": "mug",
    "goals": ["shelf_right_upright"],
    "region": {"counts": [1, 1, 2], "orientations": 4},
    "human_resolution": {"metres": 0.05, "radians": 1.0},
    "robot_resolution": {"metres": 0.05, "radians": 1.0},
    "top_k": 1,
}
EXIT_TIMEOUT_S = 45.0
CLOSED = re.compile(r"zenoh session [0-9a-f]+ closed")
SHUT_DOWN = "Application shutdown complete."


def free_port() -> int:
    """A loopback port free now (bound and released: a race only with other processes taking ports)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM, socket.IPPROTO_TCP) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def endpoint(port: int) -> str:
    return f"tcp/127.0.0.1:{port}"


class Planner:
    """`handover serve --zenoh` in a child process, listening on loopback (zenoh on `zenoh_port`, HTTP on
    `http_port`; free ports by default), with multicast scouting off (the service's default); `env` adds to or
    overrides its settings (`HANDOVER_*`)."""

    def __init__(
        self,
        zenoh_port: int | None = None,
        http_port: int | None = None,
        mode: str = "peer",
        connect: list[str] | None = None,
        env: dict[str, str] | None = None,
    ):
        self.mode, self.connect, self.env = mode, connect or [], env or {}
        self.zenoh_port = zenoh_port or free_port()
        self.http_port = http_port or free_port()
        self.endpoint = endpoint(self.zenoh_port)
        self.url = f"http://127.0.0.1:{self.http_port}"
        self.process: subprocess.Popen[bytes] | None = None
        self.log = Path(tempfile.gettempdir()) / f"handover-planner-{self.zenoh_port}-{self.http_port}.log"

    def arguments(self) -> list[str]:
        where = [] if self.mode == "client" else ["--zenoh-listen", self.endpoint]
        where += [arg for c in self.connect for arg in ("--zenoh-connect", c)]
        mode = [] if self.mode == "peer" else ["--zenoh-mode", self.mode]  # peer: the default, as the docs run it
        return ["serve", "--zenoh", *mode, *where, "--port", str(self.http_port)]

    def start(self) -> Planner:
        args = self.arguments()
        # A long grace: the tests check that a stop answers the queries in flight, on machines however loaded.
        env = {
            **os.environ,
            "HANDOVER_LOG_LEVEL": "info",
            "HANDOVER_COMPUTE_WORKERS": "1",
            "HANDOVER_SHUTDOWN_GRACE_S": "30",
            **self.env,
        }
        with self.log.open("wb") as log:  # the child writes to its own copy of the file
            self.process = subprocess.Popen([HANDOVER, *args], env=env, stdout=log, stderr=subprocess.STDOUT)
        return self

    def wait_ready(self, timeout_s: float = 90.0) -> Planner:
        """Until /healthz answers: the app's lifespan, and with it the zenoh bridge, is up."""
        assert self.process is not None
        deadline = time.monotonic() + timeout_s
        while True:
            assert self.process.poll() is None, f"the planner exited with {self.process.returncode}"
            try:
                if httpx.get(f"{self.url}/healthz", timeout=1.0).status_code == 200:
                    return self
            except httpx.TransportError:
                pass
            assert time.monotonic() < deadline, "the planner did not start"
            time.sleep(0.1)

    def stop(self) -> bool:
        """SIGTERM; whether the planner then shut down cleanly within EXIT_TIMEOUT_S (else it is killed): its zenoh
        session closed, its app's shutdown completed, and it exited with status 0."""
        assert self.process is not None
        self.process.terminate()
        try:
            code = self.process.wait(EXIT_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
            return False
        log = self.log.read_text(errors="replace")
        self.log.unlink()
        return code == 0 and CLOSED.search(log) is not None and SHUT_DOWN in log


def robot(scenario: str, *args: Any, timeout_s: float = 90.0) -> Any:
    """Run a scenario of `tests.zenoh_robot` in a fresh interpreter; its JSON result. Asserts that it exits with
    0 within `timeout_s`."""
    command = [sys.executable, "-m", "tests.zenoh_robot", scenario, "-"]  # the arguments on stdin: any size
    result = subprocess.run(
        command, input=json.dumps(args), cwd=ROOT, capture_output=True, text=True, timeout=timeout_s
    )
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.splitlines()[-1])


def robot_process(scenario: str, *args: Any) -> subprocess.Popen[str]:
    """A scenario of `tests.zenoh_robot` that talks with the test over its stdin and stdout, a line at a time."""
    command = [sys.executable, "-m", "tests.zenoh_robot", scenario, json.dumps(args)]
    pipe = subprocess.PIPE
    return subprocess.Popen(command, cwd=ROOT, stdin=pipe, stdout=pipe, stderr=pipe, text=True, bufsize=1)
