"""The `handover` command line: serve, plan in-process or in batches, list objects, print URDFs, run the studies."""

from __future__ import annotations

import json
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from service.cli.options import (
    Goals,
    Orientations,
    Processes,
    Ray,
    Region,
    Resolution,
    Seed,
    TopK,
    TorchThreads,
    engine,
    set_fields,
)
from service.cli.studies import study_app
from service.runtime.settings import ComputeSettings, HttpSettings, ZenohSettings
from service.wire import Metric, PersonSpec, PlanRequest, RobotSpec, Side
from service.wire.fields import help_of
from service.wire.zenoh import Mode as ZenohMode

app = typer.Typer(help="Robot-to-human handover planning.", no_args_is_help=True, add_completion=False)
app.add_typer(study_app, name="study")


class Model(StrEnum):
    human = "human"
    pr2 = "pr2"


def env_help(section: str, model: type, field: str) -> str:
    from service.runtime.settings import Settings

    return f"{help_of(model, field).removesuffix('.')}; env {Settings.env_name(section, field)}."


@app.command()
def urdf(
    model: Annotated[Model, typer.Argument(help="Which model.")],
    stature: Annotated[float | None, typer.Option(help=help_of(PersonSpec, "stature"))] = None,
    side: Annotated[Side | None, typer.Option(help=help_of(PersonSpec, "side"))] = None,
    torso: Annotated[float | None, typer.Option(help=help_of(RobotSpec, "torso"))] = None,
) -> None:
    """Print the URDF of the human arm or the PR2 arm."""
    from pydantic import ValidationError

    from service.runtime.models import human_urdf, pr2_urdf

    try:
        if model is Model.human:
            text = human_urdf(PersonSpec.model_validate(set_fields(stature=stature, side=side)))
        else:
            text = pr2_urdf(RobotSpec.model_validate(set_fields(torso=torso)))
    except ValidationError as error:
        raise typer.BadParameter("; ".join(f"{e['loc'][0]}: {e['msg']}" for e in error.errors())) from error
    typer.echo(text, nl=False)


@app.command()
def serve(
    host: Annotated[str | None, typer.Option(help=env_help("http", HttpSettings, "host"))] = None,
    port: Annotated[int | None, typer.Option(help=env_help("http", HttpSettings, "port"))] = None,
    workers: Annotated[int | None, typer.Option(help=env_help("compute", ComputeSettings, "workers"))] = None,
    auth_tokens_file: Annotated[
        Path | None, typer.Option(help=env_help("http", HttpSettings, "auth_tokens_file"), metavar="FILE")
    ] = None,
    zenoh: Annotated[
        bool | None, typer.Option("--zenoh/--no-zenoh", help=env_help("zenoh", ZenohSettings, "enabled"))
    ] = None,
    zenoh_mode: Annotated[ZenohMode | None, typer.Option(help=env_help("zenoh", ZenohSettings, "mode"))] = None,
    zenoh_listen: Annotated[
        list[str] | None, typer.Option(help=f"{env_help('zenoh', ZenohSettings, 'listen')} Repeatable; '' for none.")
    ] = None,
    zenoh_connect: Annotated[
        list[str] | None, typer.Option(help=f"{env_help('zenoh', ZenohSettings, 'connect')} Repeatable.")
    ] = None,
    zenoh_config: Annotated[
        Path | None, typer.Option(help=env_help("zenoh", ZenohSettings, "config_file"), metavar="FILE")
    ] = None,
) -> None:
    """Run the HTTP planning service, and zenoh with --zenoh (settings from HANDOVER_* variables, overridden by
    these options)."""
    from service.http.app import serve as run_server
    from service.runtime.errors import SettingsError
    from service.runtime.settings import Settings

    try:
        settings = Settings.from_env(
            http={"host": host, "port": port, "auth_tokens_file": auth_tokens_file},
            compute={"workers": workers},
            zenoh={
                "enabled": zenoh,
                "mode": zenoh_mode,
                "listen": zenoh_listen or None,
                "connect": zenoh_connect or None,
                "config_file": zenoh_config,
            },
        )
    except SettingsError as error:
        typer.echo(str(error), err=True)
        raise typer.Exit(2) from error
    url = f"http://{settings.http.host}:{settings.http.port}"
    secured = settings.http.auth_tokens is not None or settings.http.auth_tokens_file is not None
    typer.echo(
        f"Handover planner on {url} (API docs at {url}/docs). A first request:\n"
        f"  curl -s {url}/v1/plan -H 'content-type: application/json' "
        + ("""-H "authorization: Bearer $TOKEN" """ if secured else "")
        + """-d '{"object": "mug", "goals": ["shelf_right_upright"], "top_k": 3}'""",
        err=True,
    )
    if settings.zenoh.enabled:
        from service.zenoh.bridge import ZenohBridge

        run_server(settings, [ZenohBridge])
    else:
        run_server(settings)


@app.command()
def plan(
    obj: Annotated[str, typer.Argument(metavar="OBJECT", help="A built-in object (see `handover objects`).")],
    goal: Goals = None,
    metric: Annotated[Metric | None, typer.Option(help=help_of(PlanRequest, "metric"))] = None,
    resolution: Resolution = None,
    region: Region = None,
    orientations: Orientations = None,
    top_k: TopK = None,
    seed: Seed = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the PlanResponse as JSON.")] = False,
    plot: Annotated[Path | None, typer.Option(help="Draw the best plan into this PNG file.")] = None,
) -> None:
    """Plan a handover of a built-in object in-process and print the ranked plans (human grasp grid at
    --resolution)."""
    from service.runtime.threads import configure

    configure()  # before the planner loads torch: the thread policy of a process that plans
    from service.core.errors import PlanningError
    from service.runtime.errors import RequestError
    from service.runtime.planning import run_plan
    from service.wire.fields import plan_request

    try:
        request = plan_request(
            obj,
            goal,
            resolution,
            counts=region,
            orientations=orientations,
            **set_fields(metric=metric, top_k=top_k, seed=seed),
        )
        response = run_plan(request)
    except RequestError as error:
        hint = "'OBJECT'" if error.location[0] == "object" else "'--goal'"
        raise typer.BadParameter(error.message, param_hint=hint) from error
    except PlanningError as error:
        typer.echo(f"Error: {error}", err=True)
        raise typer.Exit(1) from error
    except ValueError as error:
        raise typer.BadParameter(str(error)) from error
    if as_json:
        typer.echo(response.model_dump_json(indent=2))
    else:
        from service.cli.tables import plan_table

        typer.echo(plan_table(response, goal or []))
    if plot is not None:
        if not response.plans:
            typer.echo(f"Error: nothing to plot: {response.reason}", err=True)
            raise typer.Exit(1)
        from service.studies.drawing import plan_figure

        plan_figure(request, response.plans[0]).savefig(plot, dpi=110, bbox_inches="tight")
        typer.echo(f"plot: {plot}", err=as_json)


@app.command()
def batch(
    requests: Annotated[Path, typer.Argument(help="JSON Lines: one {'id', 'plan' or 'evaluate'} a line.")],
    out: Annotated[Path, typer.Option("--out", help="JSON Lines results, appended to and resumed.")],
    processes: Processes = None,
    ray: Ray = None,
    torch_threads: TorchThreads = None,
    progress: Annotated[bool, typer.Option("--progress/--no-progress", help="Show a progress bar.")] = True,
) -> None:
    """Plan and evaluate many requests (docs/batch.md): one result record a line in --out, tagged with the
    request's id; requests already answered there are skipped, bad lines recorded with their errors."""
    from service.runtime.threads import configure

    configure()  # before the planner loads torch, should this process plan
    from service.batch.engine import EngineError
    from service.batch.files import BatchFileError
    from service.batch.runner import run_batch

    try:
        summary = run_batch(requests, out, engine(processes, ray, torch_threads), progress)
    except (BatchFileError, EngineError) as error:
        typer.echo(f"Error: {error}", err=True)
        raise typer.Exit(1) from error
    typer.echo(f"{out}: {summary.text()}", err=True)


@app.command()
def fit(
    file: Annotated[
        Path, typer.Argument(metavar="FILE", help="A fit request, JSON or YAML (docs/personalization.md).")
    ],
    as_json: Annotated[bool, typer.Option("--json", help="Print the FitResponse as JSON.")] = False,
) -> None:
    """Fit a person's rationality, cost weights and rest configuration to the handovers they took, in-process."""
    from service.runtime.threads import configure

    configure()  # before the planner loads torch
    import yaml
    from pydantic import ValidationError

    from service.runtime.errors import RequestError
    from service.runtime.fitting import run_fit
    from service.wire.fit import FitRequest

    try:
        request = FitRequest.model_validate(yaml.safe_load(file.read_text()))
        response = run_fit(request)
    except (OSError, yaml.YAMLError) as error:
        raise typer.BadParameter(str(error), param_hint="'FILE'") from error
    except ValidationError as error:
        problems = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in error.errors())
        raise typer.BadParameter(problems, param_hint="'FILE'") from error
    except RequestError as error:
        raise typer.BadParameter(
            f"{'.'.join(map(str, error.location))}: {error.message}", param_hint="'FILE'"
        ) from error
    if as_json:
        typer.echo(response.model_dump_json(indent=2))
    else:
        from service.cli.tables import fit_table

        typer.echo(fit_table(response))


@app.command()
def objects(as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False) -> None:
    """List the built-in objects and their goals."""
    from service.cli.tables import objects_table
    from service.runtime.catalog import object_summaries

    summaries = object_summaries()
    if as_json:
        typer.echo(json.dumps([s.model_dump() for s in summaries], indent=2))
    else:
        typer.echo(objects_table(summaries))


@app.command()
def view(
    obj: Annotated[str, typer.Argument(metavar="OBJECT", help="A built-in object (see `handover objects`).")] = "mug",
    goal: Annotated[str | None, typer.Option("--goal", "-g", help="A goal of the object.")] = None,
    metric: Annotated[Metric | None, typer.Option(help=help_of(PlanRequest, "metric"))] = None,
    resolution: Resolution = None,
    region: Region = None,
    orientations: Orientations = None,
    top_k: TopK = None,
    url: Annotated[str | None, typer.Option(help="Plan on the service at this URL instead of in-process.")] = None,
    host: Annotated[str, typer.Option(help="Address the viewer listens on.")] = "127.0.0.1",
    port: Annotated[int, typer.Option(help="Port of the viewer.")] = 8080,
    open_browser: Annotated[bool, typer.Option("--open", help="Open the viewer in the default browser.")] = False,
) -> None:
    """Show plans in 3D in the browser: the person, the PR2, the object at the handover and at the goal, the
    person's configurations; choose the object, goal, metric, rank and grasp (docs/viewer.md)."""
    from service.runtime.threads import configure

    configure()  # before the planner loads torch
    from service.errors import HandoverError
    from service.viewer.app import Viewer
    from service.viewer.sources import LocalSource, PlanSource, RemoteSource
    from service.wire.fields import plan_request

    try:
        request = plan_request(
            obj,
            [goal] if goal else None,
            resolution,
            counts=region,
            orientations=orientations,
            **set_fields(metric=metric, top_k=top_k),
        )
        source: PlanSource = LocalSource() if url is None else RemoteSource(url)
        viewer = Viewer(source, request, host=host, port=port)
    except ValueError as error:
        raise typer.BadParameter(str(error)) from error
    except (HandoverError, OSError) as error:
        typer.echo(f"Error: {error}", err=True)
        raise typer.Exit(1) from error
    typer.echo(f"Handover viewer on {viewer.url} (Ctrl-C to stop)", err=True)
    viewer.serve_forever(open_browser)
