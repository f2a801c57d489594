"""`handover-robot`: the robot side's commands: plan over zenoh, then execute the plan on the PR2 (or print the
commands). Torch-free, like the rest of `clients`; its help and defaults come from the wire models."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from service.wire import RegionSpec
from service.wire.fields import RESOLUTION_DEFAULT, help_of
from service.wire.zenoh import DEFAULT_ENDPOINT
from service.wire.zenoh import Mode as ZenohMode

if TYPE_CHECKING:
    from clients.zenoh import ZenohClient

robot_app = typer.Typer(
    help="The robot side: plan over zenoh and execute the plan on the PR2.", no_args_is_help=True, add_completion=False
)

Goals = Annotated[list[str] | None, typer.Option("--goal", "-g", help="A goal of the object; repeatable.")]
Region = Annotated[tuple[int, int, int] | None, typer.Option(metavar="NX NY NZ", help=help_of(RegionSpec, "counts"))]
Orientations = Annotated[int | None, typer.Option(help=help_of(RegionSpec, "orientations"))]

Connect = Annotated[
    list[str] | None,
    typer.Option("--connect", help=f"zenoh endpoint of a planner or router; repeatable (default {DEFAULT_ENDPOINT})."),
]
Mode = Annotated[
    ZenohMode | None,
    typer.Option(
        "--mode", help="zenoh session mode (client: of a router); default peer, or the --zenoh-config file's."
    ),
]
ZenohConfig = Annotated[
    Path | None,
    typer.Option(
        "--zenoh-config",
        metavar="FILE",
        help="zenoh configuration file (JSON5, as zenohd's -c takes it: TLS, user/password); the options win.",
    ),
]
Joints = tuple[float, float, float, float, float, float, float]


def zenoh_client(
    connect: list[str] | None, mode: ZenohMode | None, config: Path | None, timeout_s: float = 60.0
) -> ZenohClient:
    """The robot's zenoh client; a bad --zenoh-config file is a bad parameter (exit 2), said in one plain line."""
    from clients.zenoh import ZenohClient
    from service.wire.zenoh import ZenohConfigError

    try:
        return ZenohClient(connect or None, mode=mode, timeout_s=timeout_s, config_file=config)
    except ZenohConfigError as error:
        typer.echo(f"Error: --zenoh-config: {error}", err=True)
        raise typer.Exit(2) from error


@robot_app.command("plan")
def plan(
    obj: Annotated[str, typer.Option("--object", help="A built-in object (see `handover objects`).")],
    goal: Goals = None,
    robot_id: Annotated[str, typer.Option(help="The robot: prefix of its command keys, and its pub/sub id.")] = "pr2",
    top_k: Annotated[int, typer.Option(min=1, max=100, help="Plans to ask for; the best executable runs.")] = 3,
    resolution: Annotated[
        tuple[float, float] | None,
        typer.Option(
            metavar="METRES RADIANS", help=f"Human and robot grasp grid spacing (default {RESOLUTION_DEFAULT})."
        ),
    ] = None,
    region: Region = None,
    orientations: Orientations = None,
    current: Annotated[
        Joints | None,
        typer.Option(metavar="Q1 ... Q7", help="The arm's joint values now (default: the next JointState on zenoh)."),
    ] = None,
    joint_states: Annotated[
        str | None, typer.Option(help="Key of the robot's sensor_msgs/JointState JSON (default ROBOT_ID/joint_states).")
    ] = None,
    urdf: Annotated[
        Path | None,
        typer.Option(
            exists=True,
            dir_okay=False,
            readable=True,
            help="The PR2's URDF (its robot_description) for the arm model (default: the planner's, over zenoh).",
        ),
    ] = None,
    approach: Annotated[float, typer.Option(min=0.0, help="Pre-handover back-off of the tool, metres.")] = 0.1,
    velocity_scale: Annotated[float, typer.Option(min=0.01, max=1.0, help="Fraction of the velocity limits.")] = 0.5,
    pubsub: Annotated[bool, typer.Option(help="Publish the request and wait for the plan (no query).")] = False,
    dry_run: Annotated[bool, typer.Option(help="Print the commands as JSON instead of publishing them.")] = False,
    timeout: Annotated[float, typer.Option(min=0.1, help="Seconds to wait for the plan (and the joint state).")] = 60.0,
    connect: Connect = None,
    mode: Mode = None,
    zenoh_config: ZenohConfig = None,
) -> None:
    """Plan a handover over zenoh, then send the arm's trajectory and the gripper's release to the PR2.

    The arm model (joints, limits, velocity limits) is the chain torso_lift_link -> r_gripper_tool_frame of the
    PR2's URDF: `--urdf FILE`, or else the planner's (queried on handover/v1/models/pr2.urdf).
    """
    from pydantic import TypeAdapter

    from clients.executor import (
        ExecutionError,
        Keys,
        Motion,
        Publication,
        arm_model,
        current_state,
        prepare,
        publish,
    )
    from clients.messages import JointState
    from clients.urdf import UrdfError
    from clients.zenoh import NoPlannerError, PlannerTimeoutError, ServiceError
    from service.wire.fields import plan_request

    try:
        request = plan_request(obj, goal, resolution, True, region, orientations, top_k=top_k)
    except ValueError as error:
        raise typer.BadParameter(str(error)) from error
    try:
        arm = None if urdf is None else arm_model(urdf.read_bytes())
    except UrdfError as error:  # a bad file is a bad parameter (exit 2), said in one plain line
        typer.echo(f"Error: --urdf {urdf}: {error}", err=True)
        raise typer.Exit(2) from error
    motion = Motion(approach_m=approach, velocity_scale=velocity_scale)
    with zenoh_client(connect, mode, zenoh_config, timeout) as client:
        try:
            if arm is None:
                arm = arm_model(client.pr2_urdf())
            response = client.submit(request, robot_id).result(timeout) if pubsub else client.plan(request)
            if current is None:
                state = current_state(client.session, joint_states or f"{robot_id}/joint_states", timeout)
            else:
                state = JointState(name=list(arm.joint_names), position=list(current))
        except UrdfError as error:
            typer.echo(f"Error: the planner's URDF of the PR2: {error}", err=True)
            raise typer.Exit(1) from error
        except (ServiceError, NoPlannerError, PlannerTimeoutError, TimeoutError) as error:
            typer.echo(f"Error: {error}", err=True)
            raise typer.Exit(1) from error
        problems = [] if response.plans else [response.reason or "no plan"]
        for candidate in response.plans:
            try:
                publications = prepare(arm, candidate, state, motion, Keys.of(robot_id))
            except ExecutionError as error:
                problems.append(f"plan {candidate.rank}: {error}")
                continue
            arrival = publications[-1].after_s - motion.release_delay_s
            typer.echo(
                f"plan {candidate.rank} ({candidate.robot_grasp}, expected cost {candidate.expected_total_cost:.3f}):"
                f" {arrival:.1f} s to the handover, then the gripper opens",
                err=True,
            )
            if dry_run:
                typer.echo(TypeAdapter(list[Publication]).dump_json(publications, indent=2).decode())
            else:
                publish(client.session, publications)
            return
    typer.echo(f"Error: no executable plan: {'; '.join(problems)}", err=True)
    raise typer.Exit(1)


@robot_app.command()
def planners(connect: Connect = None, mode: Mode = None, zenoh_config: ZenohConfig = None) -> None:
    """List the planners running now (their zenoh liveliness tokens), one instance a line."""
    with zenoh_client(connect, mode, zenoh_config) as client:
        found = client.planners()
    if not found:
        typer.echo("no planner answered", err=True)
        raise typer.Exit(1)
    typer.echo("\n".join(found))
