"""Command-line options shared by `handover` commands, with help and defaults from the wire models."""

from __future__ import annotations

from typing import Annotated, Any

import typer

from service.wire import PlanRequest, ProblemSpec, RegionSpec
from service.wire.fields import RESOLUTION_DEFAULT, help_of

Goals = Annotated[list[str] | None, typer.Option("--goal", "-g", help="A goal of the object; repeatable.")]
Region = Annotated[tuple[int, int, int] | None, typer.Option(metavar="NX NY NZ", help=help_of(RegionSpec, "counts"))]
Orientations = Annotated[int | None, typer.Option(help=help_of(RegionSpec, "orientations"))]
Resolution = Annotated[
    tuple[float, float] | None,
    typer.Option(metavar="METRES RADIANS", help=f"Grasp grid spacing (default {RESOLUTION_DEFAULT})."),
]
TopK = Annotated[int | None, typer.Option(help=help_of(PlanRequest, "top_k"))]
Seed = Annotated[int | None, typer.Option(help=help_of(ProblemSpec, "seed"))]


def set_fields(**values: Any) -> dict[str, Any]:
    """The options given (not None), as request fields: the wire defaults stand for the rest."""
    return {k: v for k, v in values.items() if v is not None}
