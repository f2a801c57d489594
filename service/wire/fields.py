"""What command lines take from the wire models: a field's help text with its default, and a plan request from
command-line values (so that no CLI declares a default or a bound of its own)."""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Tuple, Type

from pydantic import BaseModel, ValidationError

from service.wire.requests import PlanRequest, Resolution


def default(model: Type[BaseModel], field: str) -> Any:
    return model.model_fields[field].get_default(call_default_factory=True)


def shown(value: Any) -> str:
    """A default as a command line takes it: tuples space-separated, floats to 4 significant digits."""
    if isinstance(value, tuple):
        return " ".join(shown(v) for v in value)
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def help_of(model: Type[BaseModel], field: str) -> str:
    """The field's description and its default."""
    description = model.model_fields[field].description or field
    return f"{description.rstrip('.')} (default {shown(default(model, field))})."


def _grid(resolution: Resolution) -> str:
    return shown((resolution.metres, resolution.radians))


HUMAN_RESOLUTION_DEFAULT = _grid(default(PlanRequest, "human_resolution"))
ROBOT_RESOLUTION_DEFAULT = _grid(default(PlanRequest, "robot_resolution"))


def plan_request(
    obj: str,
    goals: Optional[List[str]],
    resolution: Optional[Tuple[float, float]] = None,
    robot_resolution: bool = False,
    counts: Optional[Tuple[int, int, int]] = None,
    orientations: Optional[int] = None,
    **fields: Any,
) -> PlanRequest:
    """A plan request from command-line values (None: the wire default); `resolution` sets the human grasp
    grid, and the robot's too with `robot_resolution`. ValueError naming each bad field."""
    values: Dict[str, Any] = {"object": obj, "goals": goals or [], **fields}
    if resolution is not None:
        grid = {"metres": resolution[0], "radians": resolution[1]}
        values["human_resolution"] = grid
        if robot_resolution:
            values["robot_resolution"] = grid
    region = {k: v for k, v in {"counts": counts, "orientations": orientations}.items() if v is not None}
    if region:
        values["region"] = region
    try:
        return PlanRequest.model_validate(values)
    except ValidationError as error:
        raise ValueError("; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in error.errors())) from error
