"""`handover study ...`: each study writes a report folder (markdown, PNG, CSV) stating its parameters."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from service.schema import PlanRequest, RegionSpec, Resolution

study_app = typer.Typer(help="Reproduce the paper's studies as report folders.", no_args_is_help=True)

Out = Annotated[Path | None, typer.Option("--out", help="Report folder (default: reports/<study>).")]
Orientations = Annotated[int, typer.Option(min=1, help="Object orientations per handover position.")]
Metres = Annotated[float, typer.Option(min=0.001, help="TSR grid spacing, metres.")]
Radians = Annotated[float, typer.Option(min=0.01, help="TSR grid spacing, radians.")]
Seed = Annotated[int, typer.Option(help="Seed of the PR2 IK starts (and of the simulated people).")]


def _request(orientations: int, metres: float, radians: float, seed: int) -> PlanRequest:
    resolution = Resolution(metres=metres, radians=radians)
    return PlanRequest(
        object="mug",
        region=RegionSpec(orientations=orientations),
        human_resolution=resolution,
        robot_resolution=resolution,
        seed=seed,
    )


@study_app.command("case")
def case(
    out: Out = None,
    goal: Annotated[str, typer.Option(help="The mug goal of the second case study.")] = "rack_front_upside_down",
    orientations: Orientations = 32,
    metres: Metres = 0.02,
    radians: Radians = 0.3927,
    seed: Seed = 0,
) -> None:
    """The two case studies (Figs. 2 and 3): the mug without a goal and with one, for each metric."""
    from service.studies.case import run_case_studies

    path = run_case_studies(out or Path("reports/case"), _request(orientations, metres, radians, seed), goal)
    typer.echo(f"report: {path}")


@study_app.command("simulation")
def simulation(
    out: Out = None,
    objects: Annotated[list[str] | None, typer.Option("--object", help="Objects (default: all four).")] = None,
    goals_per_object: Annotated[int | None, typer.Option(min=1, help="First goals of each object.")] = None,
    orientations: Orientations = 32,
    metres: Metres = 0.02,
    radians: Radians = 0.3927,
    seed: Seed = 0,
) -> None:
    """3 metrics x 4 objects x 5 goals: expected total cost, ANOVA, Tukey HSD, ratios, Figs. 4 and 5."""
    from service.studies.simulation import run_simulation_study

    request = _request(orientations, metres, radians, seed)
    path = run_simulation_study(out or Path("reports/simulation"), request, objects, goals_per_object)
    typer.echo(f"report: {path}")


@study_app.command("users")
def users(
    out: Out = None,
    people: Annotated[int, typer.Option(min=2, help="Simulated people.")] = 12,
    goals: Annotated[int | None, typer.Option(min=1, help="First user-study goals (default: all ten).")] = None,
    orientations: Orientations = 32,
    metres: Metres = 0.02,
    radians: Radians = 0.3927,
    seed: Seed = 0,
) -> None:
    """The user study's OM1-OM4 (Tables 2 and 3) with simulated myopic and goal-aware people."""
    from service.studies.users import run_user_study

    request = _request(orientations, metres, radians, seed)
    path = run_user_study(out or Path("reports/users"), request, people, goals, seed)
    typer.echo(f"report: {path}")
