"""The import contract: the packages' dependencies point one way (adapters -> runtime -> core -> kinematics; the
wire schema imported by runtime, adapters and clients, never by core), without cycles, and each layer uses only
the third-party libraries it may. Every import counts, at module level or inside a function."""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("capsules", "kinematics", "service", "clients")

# Which project packages each layer may import (besides itself). The CLI is the composition root.
ALLOWED = {
    "capsules": set(),  # the capsule geometry the planner and the robot side share: a leaf
    "kinematics": {"capsules"},
    "service.errors": set(),
    "service.wire": set(),
    "service.core": {"kinematics", "service.errors"},
    "service.runtime": {"kinematics", "service.errors", "service.core", "service.wire"},
    "service.http": {"kinematics", "service.errors", "service.runtime", "service.wire"},
    "service.zenoh": {"service.errors", "service.runtime", "service.wire"},
    # Where a batch's and the studies' tasks run (local processes or Ray), and `handover batch` itself.
    "service.batch": {"service.errors", "service.runtime", "service.wire"},
    "service.studies": {"kinematics", "service.core", "service.runtime", "service.wire", "service.batch"},
    # The viewer plans through the runtime or over HTTP (clients), and draws capsules (their closest points); only
    # the CLI imports it, never the server.
    "service.viewer": {
        "capsules",
        "kinematics",
        "service.errors",
        "service.core",
        "service.runtime",
        "service.studies",
        "service.wire",
        "clients",
    },
    "service.cli": {
        "kinematics",
        "service.errors",
        "service.core",
        "service.runtime",
        "service.wire",
        "service.http",
        "service.zenoh",
        "service.batch",
        "service.studies",
        "service.viewer",
    },
    "clients": {"capsules", "service.wire"},
}
# Third-party libraries a layer must not import.
WEB = {"fastapi", "starlette", "uvicorn", "httpx", "zenoh", "prometheus_client", "anyio"}
FORBIDDEN = {
    "capsules": WEB | {"torch", "numpy", "pydantic", "yaml", "scipy", "matplotlib", "pytorch_kinematics"},
    "kinematics": WEB | {"pydantic", "yaml", "scipy", "matplotlib"},
    "service.errors": WEB | {"torch", "pydantic"},
    "service.core": WEB | {"pydantic", "yaml", "matplotlib"},  # SciPy: the person-model fit's optimiser
    "service.wire": (WEB - {"zenoh"}) | {"torch", "numpy", "pytorch_kinematics", "yaml", "scipy", "matplotlib"},
    "service.runtime": {"fastapi", "starlette", "uvicorn", "httpx", "zenoh", "scipy", "matplotlib"},
    "service.batch": WEB | {"scipy", "matplotlib"},
    "service.viewer": {"fastapi", "starlette", "uvicorn", "zenoh", "prometheus_client"},
    "clients": {"torch", "pytorch_kinematics", "scipy", "matplotlib", "fastapi", "uvicorn", "yaml"},
}


def modules() -> dict[str, Path]:
    found = {}
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return found


MODULES = modules()


def imports(name: str, path: Path) -> Iterator[str]:
    """Every module `name` imports (absolute names; `from a import b` gives a.b where that is a module)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(
                    package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else [])
                )
            yield base
            yield from (f"{base}.{alias.name}" for alias in node.names if f"{base}.{alias.name}" in MODULES)


def layer(name: str) -> str:
    """The layer of a project module: the longest key of ALLOWED it lies in."""
    return max((key for key in ALLOWED if name == key or name.startswith(key + ".")), key=len)


def project_imports(name: str) -> set[str]:
    return {target for target in imports(name, MODULES[name]) if target in MODULES and target != name}


def against(name: str, targets: set[str]) -> list[str]:
    """The targets `name` may not import by the layering."""
    own = layer(name)
    return sorted(t for t in targets if t not in PACKAGES and layer(t) != own and layer(t) not in ALLOWED[own])


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle of the import graph (its modules, the first repeated at the end), or None."""
    state: dict[str, int] = {}  # 1 on the current path, 2 done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for target in sorted(graph.get(node, ())):
            if state.get(target) == 1:
                return [*path[path.index(target) :], target]
            if target not in state and (cycle := visit(target)):
                return cycle
        path.pop()
        state[node] = 2
        return None

    for name in sorted(graph):
        if name not in state and (cycle := visit(name)):
            return cycle
    return None


def test_every_module_has_a_layer():
    assert {layer(name) for name in MODULES if name not in PACKAGES} <= set(ALLOWED)


@pytest.mark.parametrize("name", sorted(n for n in MODULES if n not in PACKAGES))
def test_imports_point_one_way_and_use_only_the_layers_libraries(name):
    wrong = against(name, project_imports(name))
    assert not wrong, f"{name} ({layer(name)}) imports {wrong}, against the layering"
    libraries = sorted({t.split(".")[0] for t in imports(name, MODULES[name])} & FORBIDDEN.get(layer(name), set()))
    assert not libraries, f"{name} ({layer(name)}) imports {libraries}"


def test_there_is_no_import_cycle():
    cycle = find_cycle({name: project_imports(name) for name in MODULES})
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_the_checks_find_edges_against_the_layering_and_cycles():
    assert against("service.core.planner", {"service.wire", "service.runtime.problems", "kinematics.tsr"}) == [
        "service.runtime.problems",
        "service.wire",
    ]
    assert against("clients.executor", {"kinematics.pr2", "service.wire.requests", "service.runtime.catalog"}) == [
        "kinematics.pr2",
        "service.runtime.catalog",
    ]
    assert against("service.http.app", {"service.zenoh.bridge"}) == ["service.zenoh.bridge"]
    assert against("service.runtime.service", {"service.viewer.app"}) == ["service.viewer.app"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None
