"""Object files (YAML or JSON in the wire schema) and the built-in objects, which are such files."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import yaml
from pydantic import ValidationError

from service.runtime.errors import ObjectFileError, RequestError
from service.wire import ObjectSpec, ObjectSummary

BUILTIN_DIR = Path(__file__).parent / "objects"


def parse_object(text: str, source: str = "<object>") -> ObjectSpec:
    """Validate the text of an object file (YAML, of which JSON is a subset) against the schema."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ObjectFileError(f"{source}: not valid YAML or JSON: {error}") from error
    try:
        return ObjectSpec.model_validate(data)
    except ValidationError as error:
        raise ObjectFileError(f"{source}: {error}") from error


def load_object(path: str | Path) -> ObjectSpec:
    """Load an object file (`.yaml`, `.yml` or `.json`)."""
    path = Path(path)
    return parse_object(path.read_text(), str(path))


@cache
def builtin_names() -> tuple[str, ...]:
    return tuple(sorted(p.stem for p in BUILTIN_DIR.glob("*.yaml")))


@cache
def builtin_object(name: str) -> ObjectSpec:
    """A built-in object by name; RequestError at `object` naming the built-in objects if unknown."""
    if name not in builtin_names():
        raise RequestError(("object",), f"unknown object {name!r}; built-in objects: {list(builtin_names())}")
    return load_object(BUILTIN_DIR / f"{name}.yaml")


def object_summaries() -> list[ObjectSummary]:
    """Name, description and goal names of every built-in object, sorted by name."""
    summaries = []
    for name in builtin_names():
        spec = builtin_object(name)
        goals = [goal.name for goal in [*spec.goals, *spec.user_study_goals]]
        summaries.append(ObjectSummary(name=name, description=spec.description, goals=goals))
    return summaries
