"""The Dockerfile and compose file name only things that exist: files, entry points, routes, ports, settings.

No Docker engine runs here, so the files are parsed and every reference in them is checked against the project.
"""

from __future__ import annotations

import fnmatch
import re
import shlex
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Any

import pytest
import yaml
from typer.testing import CliRunner

import service.http.app
from service.cli.main import app as cli
from service.http.app import create_app
from service.runtime.settings import Settings
from tests.live import LiveServer, loopback_socket

ROOT = Path(__file__).resolve().parents[2]
DOCKERFILE = ROOT / "docker" / "Dockerfile"
COMPOSE = ROOT / "docker" / "compose.yaml"
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def instructions(text: str) -> list[tuple[str, str]]:
    """(INSTRUCTION, arguments) of a Dockerfile, continuation lines joined, comments left out."""
    result: list[tuple[str, str]] = []
    pending = ""
    for raw in text.splitlines():
        line = raw.strip()
        if not pending and (not line or line.startswith("#")):
            continue
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        keyword, _, args = (pending + line).partition(" ")
        result.append((keyword.upper(), args.strip()))
        pending = ""
    return result


def exec_form(args: str) -> list[str]:
    """The JSON array of an exec-form CMD (yaml parses JSON)."""
    value = yaml.safe_load(args)
    assert isinstance(value, list) and all(isinstance(v, str) for v in value), args
    return value


STEPS = instructions(DOCKERFILE.read_text())


def steps(keyword: str) -> list[str]:
    return [args for k, args in STEPS if k == keyword]


@pytest.fixture(scope="module")
def compose() -> dict[str, Any]:
    return yaml.safe_load(COMPOSE.read_text())


def test_base_image_and_the_pinned_cpu_torch_before_the_project():
    assert steps("FROM") == ["python:3.11-slim"]
    runs = steps("RUN")
    torch = next(i for i, run in enumerate(runs) if "torch==" in run)
    project = next(i for i, run in enumerate(runs) if re.search(r"pip install \S*\.\[", run))
    assert torch < project
    assert "--index-url https://download.pytorch.org/whl/cpu" in runs[torch]
    pin = re.search(r"torch==(\S+)", runs[torch])
    dev_pin = re.search(r"^TORCH_VERSION=(\S+)$", (ROOT / "dev").read_text(), flags=re.M)
    assert pin and dev_pin and pin.group(1) == dev_pin.group(1) == "2.13.0"


def test_copied_sources_exist_are_in_the_context_and_cover_the_packages():
    ignored = [line for line in (ROOT / ".dockerignore").read_text().splitlines() if line and not line.startswith("#")]
    sources = []
    for args in steps("COPY"):
        *srcs, _dest = shlex.split(args)
        sources += srcs
    for source in sources:
        assert (ROOT / source).exists(), source
        assert not any(fnmatch.fnmatch(source, pattern) for pattern in ignored), source
    packages = {pattern.rstrip("*") for pattern in PYPROJECT["tool"]["setuptools"]["packages"]["find"]["include"]}
    assert packages | {"pyproject.toml", PYPROJECT["project"]["readme"]} <= set(sources)


def test_runs_as_a_user_it_creates_not_root():
    users = steps("USER")
    assert len(users) == 1 and users[0] not in ("root", "0")
    assert any("useradd" in run and run.split()[-1] == users[0] for run in steps("RUN"))
    assert [k for k, _ in STEPS].index("USER") < [k for k, _ in STEPS].index("CMD")


def test_the_kernels_are_compiled_into_a_numba_cache_the_user_owns():
    """The image compiles the closed forms and the planner's kernels once, after installing the project and
    before dropping to its user, from the installed package, for a generic CPU, into `NUMBA_CACHE_DIR`, which it
    gives to that user and to group 0 (Numba reads and updates its cache there)."""
    env = re.search(r"NUMBA_CACHE_DIR=(\S+)", " ".join(steps("ENV")))
    assert env, "NUMBA_CACHE_DIR is not set"
    runs = steps("RUN")
    project = next(i for i, run in enumerate(runs) if re.search(r"pip install \S*\.\[", run))
    compiled = next(i for i, run in enumerate(runs) if "kinematics.compile_kernels()" in run)
    user = steps("USER")[0]
    cache = env.group(1)
    assert project < compiled and f"chown -R {user}:0 {cache}" in runs[compiled]
    assert runs[compiled].index("kinematics.compile_kernels()") < runs[compiled].index("compile_planner()")
    assert runs[compiled].index("compile_planner()") < runs[compiled].index("chown")
    assert f"chmod -R g=u {cache}" in runs[compiled]  # an arbitrary user in group 0 may write it too
    # Compiled for a generic CPU: the cache is keyed by the CPU, and the image runs on others than its builder's.
    assert "NUMBA_CPU_NAME=generic" in " ".join(steps("ENV"))
    # The installed package, not the copied sources of the working directory (the cache is keyed by source file).
    workdir = steps("WORKDIR")[0]
    assert runs[compiled].startswith("cd ") and runs[compiled].split()[1] != workdir
    kinds = [k for k, _ in STEPS]
    assert kinds.index("USER") > [i for i, k in enumerate(kinds) if k == "RUN"][compiled]


def test_cmd_is_the_handover_entry_point_and_parses(monkeypatch):
    command = exec_form(steps("CMD")[0])
    assert command[0] in PYPROJECT["project"]["scripts"]
    assert PYPROJECT["project"]["scripts"][command[0]] == "service.cli.main:app"
    for name in Settings.env_names():
        monkeypatch.delenv(name, raising=False)
    served: list[Settings] = []
    monkeypatch.setattr(service.http.app, "serve", lambda settings, *companions: served.append(settings))
    result = CliRunner().invoke(cli, command[1:])
    assert result.exit_code == 0, result.output
    assert served[0].http.host == "0.0.0.0" and served[0].http.port == int(steps("EXPOSE")[0])


def test_the_image_installs_serving_only():
    """The server extra (SciPy included: the fit's optimiser), not the studies' plotting stack nor the test tools."""
    extras = re.search(r"pip install \S*\.\[([a-z,]+)\]", " ".join(steps("RUN")))
    assert extras and extras.group(1).split(",") == ["server"]
    server = " ".join(PYPROJECT["project"]["optional-dependencies"]["server"])
    assert "torch" in server and "fastapi" in server and "matplotlib" not in server


def test_exposed_port_is_the_default_port():
    assert steps("EXPOSE") == [str(Settings().http.port)]


def test_healthcheck_hits_an_app_route_and_works_against_a_server():
    check = steps("HEALTHCHECK")
    assert len(check) == 1
    command = exec_form(check[0].split(" CMD ", 1)[1])
    url = re.search(r"http://127\.0\.0\.1:(\d+)(/\S*?)'", " ".join(command))
    assert url and int(url.group(1)) == Settings().http.port
    routes = {getattr(route, "path", None) for route in create_app(Settings()).routes}
    assert url.group(2) in routes
    with LiveServer() as live:
        port = live.url.rsplit(":", 1)[1]
        probe = [sys.executable if part == "python" else part.replace(url.group(1), port) for part in command]
        assert subprocess.run(probe, capture_output=True).returncode == 0
    refused = loopback_socket()
    port = str(refused.getsockname()[1])
    probe = [sys.executable if part == "python" else part.replace(url.group(1), port) for part in command]
    assert subprocess.run(probe, capture_output=True).returncode != 0
    refused.close()


def test_compose_builds_this_dockerfile_and_publishes_the_default_port(compose):
    planner = compose["services"]["planner"]
    context = (COMPOSE.parent / planner["build"]["context"]).resolve()
    assert context == ROOT and (context / planner["build"]["dockerfile"]).resolve() == DOCKERFILE
    port = Settings().http.port
    replicas = re.fullmatch(r"\$\{PLANNER_REPLICAS:-(\d+)\}", str(planner["deploy"]["replicas"]))
    assert replicas and int(replicas.group(1)) >= 2  # several planners share the router's queries
    (ports,) = planner["ports"]
    host, container = ports.split(":")
    first, last = map(int, host.split("-"))
    assert first == int(container) == port and last - first + 1 >= int(replicas.group(1))  # a host port each
    grace = float(planner["environment"]["HANDOVER_SHUTDOWN_GRACE_S"])
    assert grace < float(planner["stop_grace_period"].removesuffix("s"))  # drained before Docker kills it
    assert "zenoh" in planner["depends_on"]


def test_compose_settings_are_the_service_settings(compose, monkeypatch):
    environment = compose["services"]["planner"]["environment"]
    assert set(environment) <= set(Settings.env_names())
    for name in Settings.env_names():
        monkeypatch.delenv(name, raising=False)
    for name, value in environment.items():
        monkeypatch.setenv(name, value)
    settings = Settings.from_env()
    assert settings.compute.workers == 2 and settings.compute.plan_time_budget_s == 30
    # The planner joins the compose file's router as a zenoh client.
    zenoh = settings.zenoh
    assert zenoh.enabled and zenoh.mode == "client" and zenoh.connect == ["tcp/zenoh:7447"]


def test_compose_runs_a_zenoh_router_on_its_port(compose):
    zenoh = compose["services"]["zenoh"]
    assert zenoh["image"].startswith("eclipse/zenoh:")
    assert zenoh["ports"] == ["7447:7447"]
