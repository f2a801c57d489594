"""The distribution's dependency groups: the base install is the robot side (no torch, no SciPy); `server` adds
the planner and its transports, `studies` the statistics and figures. Each group covers what its code imports."""

from __future__ import annotations

import re
import sys
import tomllib
from importlib.metadata import packages_distributions

import pytest

from tests.test_layout import MODULES, ROOT, imports, layer

PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
GROUPS = {"base": PROJECT["dependencies"], **PROJECT["optional-dependencies"]}
# The layers each install serves, and the groups it has.
INSTALLS = {
    "base": ({"capsules", "clients", "service.wire"}, ("base",)),
    "server": (
        {
            "kinematics",
            "service.errors",
            "service.core",
            "service.runtime",
            "service.http",
            "service.zenoh",
            "service.cli",
        },
        ("base", "server"),
    ),
    "ray": ({"service.batch"}, ("base", "server", "ray")),
    "studies": ({"service.studies"}, ("base", "server", "studies")),
    "viewer": ({"service.viewer"}, ("base", "server", "studies", "viewer")),
}


# ROS 1's Python libraries come with ROS (Noetic, or Debian's python3-rospy and message packages), not from PyPI:
# the ROS 1 node (clients.ros1_node) imports them only when it runs.
ROS = {"rospy", "genpy", "std_msgs", "sensor_msgs", "trajectory_msgs", "geometry_msgs"}


def names(requirements: list[str]) -> set[str]:
    """Distribution names of requirement strings (extras of this project itself left out)."""
    found = {re.split(r"[\s\[<>=!~;]", r, maxsplit=1)[0].lower().replace("_", "-") for r in requirements}
    return found - {PROJECT["name"]}


def distributions(layers: set[str]) -> set[str]:
    """The third-party distributions the modules of `layers` import."""
    provided = packages_distributions()
    top = {
        t.split(".")[0]
        for n, path in MODULES.items()
        if n != "service" and layer(n) in layers
        for t in imports(n, path)
    }
    third = top - set(sys.stdlib_module_names) - {"capsules", "kinematics", "service", "clients", "__future__"} - ROS
    return {d.lower().replace("_", "-") for module in third for d in provided.get(module, [module])}


def test_the_base_install_has_no_torch_no_scipy_and_no_plotting():
    assert not names(GROUPS["base"]) & {"torch", "pytorch-kinematics", "scipy", "matplotlib", "fastapi", "uvicorn"}
    assert "matplotlib" not in names(GROUPS["server"])  # SciPy is the server's: the person-model fit


@pytest.mark.parametrize("install", INSTALLS)
def test_each_install_has_every_library_its_code_imports(install):
    layers, groups = INSTALLS[install]
    declared = set().union(*(names(GROUPS[g]) for g in groups))
    missing = distributions(layers) - declared
    assert not missing, f"{install} install imports {sorted(missing)} but its groups {groups} do not declare them"
