"""Fresh virtual environments with only the client distribution (`clients/pyproject.toml`) installed, built from a
copy of its sources: the newest Python here with the newest releases; the oldest Python it allows (ROS Noetic's
3.8, pyenv's) with the releases pip picks there, what a PR2 owner gets, and with every dependency at its lower
bound."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

from packaging.requirements import Requirement

from tests.test_layout import ROOT

CLIENTS = tomllib.loads((ROOT / "clients" / "pyproject.toml").read_text())["project"]
OLDEST = tuple(int(part) for part in CLIENTS["requires-python"].removeprefix(">=").split("."))
# name: (which Python, dependencies at their lower bounds)
VENVS = {"newest": ("newest", False), "oldest": ("oldest", False), "oldest-lowest": ("oldest", True)}


def pythons() -> dict[tuple[int, ...], Path]:
    """The CPythons here by version: this one and pyenv's."""
    found = {tuple(sys.version_info[:2]): Path(sys.executable)}
    for python in (Path.home() / ".pyenv" / "versions").glob("3.*/bin/python3"):
        found[tuple(int(part) for part in python.parents[1].name.split(".")[:2])] = python
    return found


def python_of(which: str) -> Path:
    """The newest CPython here, or the oldest the distribution allows."""
    found = pythons()
    if which == "newest":
        return found[max(found)]
    assert OLDEST in found, f"no Python {OLDEST} here (pyenv's ~/.pyenv/versions/{'.'.join(map(str, OLDEST))}.*)"
    return found[OLDEST]


def lower_bounds(python_version: str) -> list[str]:
    """Constraints holding each dependency that applies on `python_version` to its lower bound (`>=X` -> `==X`)."""
    constraints = []
    for text in CLIENTS["dependencies"]:
        requirement = Requirement(text)
        if requirement.marker is None or requirement.marker.evaluate({"python_version": python_version}):
            (low,) = [s.version for s in requirement.specifier if s.operator == ">="]
            constraints.append(f"{requirement.name}=={low}")
    return constraints


def build(name: str, top: Path) -> Path:
    """The venv `name` (of VENVS) under `top`, with the client distribution installed."""
    which, lowest = VENVS[name]
    source = top / "source"
    shutil.copytree(ROOT / "clients", source / "clients", ignore=shutil.ignore_patterns("__pycache__", "build"))
    shutil.copytree(
        ROOT / "service" / "wire", source / "service" / "wire", ignore=shutil.ignore_patterns("__pycache__")
    )
    env = top / "venv"
    subprocess.run([str(python_of(which)), "-m", "venv", str(env)], check=True, timeout=120)
    pip = [str(env / "bin" / "python"), "-m", "pip", "install", "--quiet", "--disable-pip-version-check"]
    if lowest:
        constraints = top / "lowest.txt"
        constraints.write_text("\n".join(lower_bounds(".".join(map(str, OLDEST)))) + "\n")
        pip += ["--constraint", str(constraints)]
    subprocess.run([*pip, str(source / "clients")], check=True, timeout=600)
    return env
