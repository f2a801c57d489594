"""Command-line options shared by `handover` commands, with help and defaults from the wire models."""

from __future__ import annotations

from typing import Annotated, Any

import typer

from service.batch.engine import Engine, EngineError
from service.wire import PlanRequest, ProblemSpec, RegionSpec
from service.wire.fields import HUMAN_RESOLUTION_DEFAULT, ROBOT_RESOLUTION_DEFAULT, help_of

Goals = Annotated[list[str] | None, typer.Option("--goal", "-g", help="A goal of the object; repeatable.")]
Region = Annotated[tuple[int, int, int] | None, typer.Option(metavar="NX NY NZ", help=help_of(RegionSpec, "counts"))]
Orientations = Annotated[int | None, typer.Option(help=help_of(RegionSpec, "orientations"))]
Resolution = Annotated[
    tuple[float, float] | None,
    typer.Option(
        metavar="METRES RADIANS", help=f"The person's grasp grid spacing (default {HUMAN_RESOLUTION_DEFAULT})."
    ),
]
StudyResolution = Annotated[
    tuple[float, float] | None,
    typer.Option(
        metavar="METRES RADIANS",
        help=f"The person's and the robot's grasp grid spacing (default {HUMAN_RESOLUTION_DEFAULT} and "
        f"{ROBOT_RESOLUTION_DEFAULT}).",
    ),
]
TopK = Annotated[int | None, typer.Option(help=help_of(PlanRequest, "top_k"))]
Seed = Annotated[int | None, typer.Option(help=help_of(ProblemSpec, "seed"))]


def set_fields(**values: Any) -> dict[str, Any]:
    """The options given (not None), as request fields: the wire defaults stand for the rest."""
    return {k: v for k, v in values.items() if v is not None}


Processes = Annotated[
    int | None, typer.Option(min=1, help="Local worker processes (default: every core); 1 runs in this process.")
]
Ray = Annotated[
    str | None,
    typer.Option(
        "--ray",
        metavar="ADDRESS",
        help="Run on this Ray cluster instead: 'auto' (the cluster of this machine), HOST:6379 or ray://HOST:10001.",
    ),
]
TorchThreads = Annotated[
    int | None,
    typer.Option(min=1, help="Torch threads of each task, its CPUs on Ray (default 1: the same answers anywhere)."),
]


def engine(processes: int | None, ray: str | None, torch_threads: int | None) -> Engine:
    """Where the tasks of a batch or a study run."""
    try:
        chosen = Engine(processes=processes, ray=ray, torch_threads=torch_threads)
        chosen.connect()
    except EngineError as error:
        raise typer.BadParameter(str(error), param_hint="'--ray'" if ray else None) from error
    return chosen
