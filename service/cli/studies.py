"""`handover study ...`: each study writes a report folder (markdown, PNG, CSV) stating its parameters."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from service.cli.options import Orientations, Processes, Ray, Seed, StudyResolution, TorchThreads, engine, set_fields
from service.wire import PlanRequest

study_app = typer.Typer(help="Reproduce the paper's studies as report folders.", no_args_is_help=True)


@study_app.callback()
def threads() -> None:
    """A study may plan in this process: the thread policy of a process that plans, before torch loads."""
    from service.runtime.threads import configure

    configure()


Out = Annotated[Path | None, typer.Option("--out", help="Report folder (default: reports/<study>).")]


def _request(orientations: int | None, resolution: tuple[float, float] | None, seed: int | None) -> PlanRequest:
    """The mug plan request each study varies (`resolution` for the human and the robot grasps)."""
    from service.wire.fields import plan_request

    try:
        return plan_request("mug", [], resolution, True, orientations=orientations, **set_fields(seed=seed))
    except ValueError as error:
        raise typer.BadParameter(str(error)) from error


@study_app.command("case")
def case(
    out: Out = None,
    goal: Annotated[str, typer.Option(help="The mug goal of the second case study.")] = "rack_front_upside_down",
    orientations: Orientations = None,
    resolution: StudyResolution = None,
    seed: Seed = None,
    processes: Processes = None,
    ray: Ray = None,
    torch_threads: TorchThreads = None,
) -> None:
    """The two case studies (Figs. 2 and 3): the mug without a goal and with one, for each metric (the two
    cases run in parallel)."""
    from service.studies.case import run_case_studies

    request = _request(orientations, resolution, seed)
    path = run_case_studies(out or Path("reports/case"), request, goal, engine(processes, ray, torch_threads))
    typer.echo(f"report: {path}")


@study_app.command("simulation")
def simulation(
    out: Out = None,
    objects: Annotated[list[str] | None, typer.Option("--object", help="Objects (default: all four).")] = None,
    goals_per_object: Annotated[int | None, typer.Option(min=1, help="First goals of each object.")] = None,
    orientations: Orientations = None,
    resolution: StudyResolution = None,
    seed: Seed = None,
    processes: Processes = None,
    ray: Ray = None,
    torch_threads: TorchThreads = None,
) -> None:
    """3 metrics x 4 objects x 5 goals: expected total cost, ANOVA, Tukey HSD, ratios, Figs. 4 and 5 (the
    conditions run in parallel)."""
    from service.studies.simulation import run_simulation_study

    request = _request(orientations, resolution, seed)
    path = run_simulation_study(
        out or Path("reports/simulation"),
        request,
        objects,
        goals_per_object,
        engine=engine(processes, ray, torch_threads),
    )
    typer.echo(f"report: {path}")


@study_app.command("users")
def users(
    out: Out = None,
    people: Annotated[int, typer.Option(min=2, help="Simulated people.")] = 12,
    goals: Annotated[int | None, typer.Option(min=1, help="First user-study goals (default: all ten).")] = None,
    orientations: Orientations = None,
    resolution: StudyResolution = None,
    seed: Seed = None,
    processes: Processes = None,
    ray: Ray = None,
    torch_threads: TorchThreads = None,
) -> None:
    """The user study's OM1-OM4 (Tables 2 and 3) with simulated myopic and goal-aware people (the seed also
    draws the people; the goals run in parallel)."""
    from service.studies.users import run_user_study

    request = _request(orientations, resolution, seed)
    path = run_user_study(
        out or Path("reports/users"), request, people, goals, engine=engine(processes, ray, torch_threads)
    )
    typer.echo(f"report: {path}")


@study_app.command("personalization")
def personalization(
    out: Out = None,
    people: Annotated[int, typer.Option(min=2, help="Simulated people.")] = 4,
    goal: Annotated[str, typer.Option(help="The mug goal planned for.")] = "shelf_right_upright",
    orientations: Orientations = None,
    resolution: StudyResolution = None,
    seed: Seed = None,
) -> None:
    """Fit simulated people's models from n = 0-20 observed handovers, plan for the fits, and compare their true
    expected cost with plans for the nominal model; parameter recovery against n (the seed draws the people;
    8 orientations unless --orientations)."""
    from service.studies.personalization import run_personalization_study

    request = _request(orientations or 8, resolution, seed).model_copy(update={"goals": [goal]})
    path = run_personalization_study(out or Path("reports/personalization"), request, people)
    typer.echo(f"report: {path}")
