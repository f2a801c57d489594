"""The `handover` command line."""

from __future__ import annotations

import json
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from clients.cli import ZenohMode, robot_app
from service.cli_options import Goals, Orientations, Region
from service.studies.cli import study_app

app = typer.Typer(help="Robot-to-human handover planning.", no_args_is_help=True, add_completion=False)
app.add_typer(study_app, name="study")
app.add_typer(robot_app, name="robot")


class Side(StrEnum):
    right = "right"
    left = "left"


class Model(StrEnum):
    human = "human"
    pr2 = "pr2"


@app.command()
def demo(
    stature: Annotated[float, typer.Option(help="The person's stature, metres.")] = 1.75,
    side: Annotated[Side, typer.Option(help="The person's arm.")] = Side.right,
    torso: Annotated[float, typer.Option(help="PR2 torso lift, metres.")] = 0.2,
    swivel_samples: Annotated[int, typer.Option(min=1, help="Swivel samples of the human IK.")] = 16,
    seed: Annotated[int, typer.Option(help="Seed of the random starts and test poses.")] = 0,
) -> None:
    """Kinematics demo: human and PR2 IK on example poses, and closed-form IK throughput, as JSON."""
    from service.demo import run_demo

    typer.echo(json.dumps(run_demo(stature, side.value, torso, swivel_samples, seed), indent=2))


@app.command()
def urdf(
    model: Annotated[Model, typer.Argument(help="Which model.")],
    stature: Annotated[float, typer.Option(help="Human stature, metres.")] = 1.75,
    side: Annotated[Side, typer.Option(help="Human arm side.")] = Side.right,
    torso: Annotated[float, typer.Option(help="PR2 torso lift, metres.")] = 0.2,
) -> None:
    """Print the URDF of the human arm or the PR2 arm."""
    from kinematics import HumanArm, PR2Arm

    try:
        text = HumanArm(stature=stature, side=side.value).urdf if model is Model.human else PR2Arm(torso=torso).urdf
    except ValueError as error:
        raise typer.BadParameter(str(error)) from error
    typer.echo(text, nl=False)


class Metric(StrEnum):
    expected = "expected"
    average = "average"
    feasibility = "feasibility"


@app.command()
def serve(
    host: Annotated[
        str | None, typer.Option(help="Address to listen on (env HANDOVER_HOST, default 127.0.0.1).")
    ] = None,
    port: Annotated[
        int | None, typer.Option(min=0, max=65535, help="Port to listen on (env HANDOVER_PORT, default 8000).")
    ] = None,
    workers: Annotated[
        int | None, typer.Option(min=1, max=64, help="Plans computed at once (env HANDOVER_WORKERS, default 2).")
    ] = None,
    zenoh: Annotated[
        bool | None, typer.Option("--zenoh/--no-zenoh", help="Serve over zenoh too (env HANDOVER_ZENOH, default off).")
    ] = None,
    zenoh_mode: Annotated[
        ZenohMode | None, typer.Option(help="zenoh session mode (env HANDOVER_ZENOH_MODE, default peer).")
    ] = None,
    zenoh_listen: Annotated[
        list[str] | None,
        typer.Option(help="zenoh endpoint to listen on, repeatable (env HANDOVER_ZENOH_LISTEN; '' for none)."),
    ] = None,
    zenoh_connect: Annotated[
        list[str] | None, typer.Option(help="zenoh endpoint to connect to, repeatable (env HANDOVER_ZENOH_CONNECT).")
    ] = None,
) -> None:
    """Run the HTTP planning service, and zenoh with --zenoh (settings from HANDOVER_* variables, overridden by
    these options)."""
    from service.http import serve as run_server
    from service.settings import Settings
    from service.zenoh_settings import ZenohSettings

    try:
        settings = Settings.from_env()
        zenoh_settings = ZenohSettings.from_env(
            enabled=zenoh, mode=zenoh_mode, listen=zenoh_listen or None, connect=zenoh_connect or None
        )
    except ValueError as error:
        typer.echo(str(error), err=True)
        raise typer.Exit(2) from error
    options = {"host": host, "port": port, "workers": workers}
    settings = settings.model_copy(update={k: v for k, v in options.items() if v is not None})
    url = f"http://{settings.host}:{settings.port}"
    typer.echo(
        f"Handover planner on {url} (API docs at {url}/docs). A first request:\n"
        f"  curl -s {url}/v1/plan -H 'content-type: application/json' "
        """-d '{"object": "mug", "goals": ["shelf_right_upright"], "top_k": 3}'""",
        err=True,
    )
    if zenoh_settings.enabled:
        run_server(settings, zenoh_settings)
    else:
        run_server(settings)


@app.command()
def plan(
    obj: Annotated[str, typer.Argument(metavar="OBJECT", help="A built-in object (see `handover objects`).")],
    goal: Goals = None,
    metric: Annotated[Metric, typer.Option(help="What to rank the candidates by.")] = Metric.expected,
    resolution: Annotated[
        tuple[float, float] | None,
        typer.Option(metavar="METRES RADIANS", help="Human grasp grid spacing (default 0.02 0.3927)."),
    ] = None,
    region: Region = None,
    orientations: Orientations = None,
    top_k: Annotated[int, typer.Option(min=1, max=100, help="Plans to return.")] = 5,
    seed: Annotated[int, typer.Option(help="Seed of the PR2 IK starts.")] = 0,
    as_json: Annotated[bool, typer.Option("--json", help="Print the PlanResponse as JSON.")] = False,
    plot: Annotated[Path | None, typer.Option(help="Draw the best plan into this PNG file.")] = None,
) -> None:
    """Plan a handover of a built-in object in-process and print the ranked plans."""
    from pydantic import ValidationError

    from service.api import PlanningError, RequestError, run_plan
    from service.schema import PlanRequest

    fields: dict[str, object] = {
        "object": obj,
        "goals": goal or [],
        "metric": metric.value,
        "top_k": top_k,
        "seed": seed,
    }
    if resolution is not None:
        fields["human_resolution"] = {"metres": resolution[0], "radians": resolution[1]}
    if region is not None or orientations is not None:
        fields["region"] = {k: v for k, v in {"counts": region, "orientations": orientations}.items() if v is not None}
    try:
        request = PlanRequest.model_validate(fields)
        response = run_plan(request)
    except ValidationError as error:
        problems = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in error.errors())
        raise typer.BadParameter(problems) from error
    except RequestError as error:
        hint = "'OBJECT'" if error.location[0] == "object" else "'--goal'"
        raise typer.BadParameter(error.message, param_hint=hint) from error
    except PlanningError as error:
        typer.echo(f"Error: {error}", err=True)
        raise typer.Exit(1) from error
    if as_json:
        typer.echo(response.model_dump_json(indent=2))
    else:
        from service.tables import plan_table

        typer.echo(plan_table(response, goal or []))
    if plot is not None:
        if not response.plans:
            typer.echo(f"Error: nothing to plot: {response.reason}", err=True)
            raise typer.Exit(1)
        from service.api import build_problem
        from service.studies.drawing import plan_figure

        plan_figure(build_problem(request), response.plans[0]).savefig(plot, dpi=110, bbox_inches="tight")
        typer.echo(f"plot: {plot}", err=as_json)


@app.command()
def objects(as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False) -> None:
    """List the built-in objects and their goals."""
    from service.catalog import object_summaries
    from service.tables import objects_table

    summaries = object_summaries()
    if as_json:
        typer.echo(json.dumps([s.model_dump() for s in summaries], indent=2))
    else:
        typer.echo(objects_table(summaries))
