"""`handover-robot`: the robot side's commands: plan over zenoh, then execute the plan on the PR2 (or print the
commands). Torch-free, like the rest of `clients`; its help and defaults come from the wire models."""

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING, List, Optional, Tuple

import typer
from typing_extensions import Annotated

from clients.ros import Wire
from service.wire import RegionSpec
from service.wire.fields import HUMAN_RESOLUTION_DEFAULT, ROBOT_RESOLUTION_DEFAULT, help_of
from service.wire.zenoh import DEFAULT_ENDPOINT
from service.wire.zenoh import Mode as ZenohMode

if TYPE_CHECKING:
    from clients.zenoh import ZenohClient

robot_app = typer.Typer(
    help="The robot side: plan over zenoh and execute the plan on the PR2.", no_args_is_help=True, add_completion=False
)

Goals = Annotated[Optional[List[str]], typer.Option("--goal", "-g", help="A goal of the object; repeatable.")]
Region = Annotated[Optional[Tuple[int, int, int]], typer.Option(metavar="NX NY NZ", help=help_of(RegionSpec, "counts"))]
Orientations = Annotated[Optional[int], typer.Option(help=help_of(RegionSpec, "orientations"))]

Connect = Annotated[
    Optional[List[str]],
    typer.Option("--connect", help=f"zenoh endpoint of a planner or router; repeatable (default {DEFAULT_ENDPOINT})."),
]
Mode = Annotated[
    Optional[ZenohMode],
    typer.Option(
        "--mode", help="zenoh session mode (client: of a router); default peer, or the --zenoh-config file's."
    ),
]
ZenohConfig = Annotated[
    Optional[Path],
    typer.Option(
        "--zenoh-config",
        metavar="FILE",
        help="zenoh configuration file (JSON5, as zenohd's -c takes it: TLS, user/password); the options win.",
    ),
]
Joints = Tuple[float, float, float, float, float, float, float]


def zenoh_client(
    connect: Optional[List[str]], mode: Optional[ZenohMode], config: Optional[Path], timeout_s: float = 60.0
) -> "ZenohClient":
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
        Optional[Tuple[float, float]],
        typer.Option(
            metavar="METRES RADIANS",
            help=f"The person's and the robot's grasp grid spacing (default {HUMAN_RESOLUTION_DEFAULT} and "
            f"{ROBOT_RESOLUTION_DEFAULT}).",
        ),
    ] = None,
    region: Region = None,
    orientations: Orientations = None,
    current: Annotated[
        Optional[Joints],
        typer.Option(metavar="Q1 ... Q7", help="The arm's joint values now (default: the next JointState on zenoh)."),
    ] = None,
    joint_states: Annotated[
        Optional[str],
        typer.Option(help="Key of the robot's sensor_msgs/JointState (default: the wire's key of /joint_states)."),
    ] = None,
    urdf: Annotated[
        Optional[Path],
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
    dry_run: Annotated[bool, typer.Option(help="Print the messages as JSON instead of publishing them.")] = False,
    wire: Annotated[
        Wire,
        typer.Option(help="Payloads and keys: JSON, ROS 1 (zenoh's ROS 1 bridge) or ROS 2 CDR (zenoh-bridge-ros2dds)."),
    ] = "json",
    payloads: Annotated[
        Optional[Path],
        typer.Option(file_okay=False, help="Also write each payload, as bytes, to DIR/KEY (one file per message)."),
    ] = None,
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
        write_payloads,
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
    keys = Keys.of(robot_id, wire)
    if joint_states is not None:
        keys = dataclasses.replace(keys, joint_states=joint_states)
    with zenoh_client(connect, mode, zenoh_config, timeout) as client:
        try:
            if arm is None:
                arm = arm_model(client.pr2_urdf())
            response = client.submit(request, robot_id).result(timeout) if pubsub else client.plan(request)
            if current is None:
                state = current_state(client.session, keys, timeout)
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
                prepared = prepare(arm, candidate, state, motion, keys)
            except ExecutionError as error:
                problems.append(f"plan {candidate.rank}: {error}")
                continue
            publications, closest = prepared.publications, prepared.closest
            arrival = publications[-1].after_s - motion.release_delay_s
            nearest = (
                f" (closest to the person {closest.distance:.3f} m: {closest.robot_link} and {closest.person_link}"
                f" at {closest.time_s:.1f} s)"
                if closest is not None
                else ""
            )
            typer.echo(
                f"plan {candidate.rank} ({candidate.robot_grasp}, expected cost {candidate.expected_total_cost:.3f}):"
                f" {arrival:.1f} s to the handover{nearest}, then the gripper opens",
                err=True,
            )
            if payloads is not None:
                for path in write_payloads(payloads, publications, keys.wire):
                    typer.echo(f"wrote {path}", err=True)
            if dry_run:
                typer.echo(TypeAdapter(List[Publication]).dump_json(publications, indent=2).decode())
            else:
                publish(client.session, publications, keys.wire)
            return
    typer.echo(f"Error: no executable plan: {'; '.join(problems)}", err=True)
    raise typer.Exit(1)


@robot_app.command()
def ros1(
    connect: Connect = None,
    mode: Mode = None,
    approach: Annotated[float, typer.Option(min=0.0, help="Pre-handover back-off of the tool, metres.")] = 0.1,
    velocity_scale: Annotated[float, typer.Option(min=0.01, max=1.0, help="Fraction of the velocity limits.")] = 0.5,
    pull_effort: Annotated[
        float, typer.Option(min=0.0, help="Newtons of change in the gripper's effort that count as the person's pull.")
    ] = 5.0,
    pull_timeout: Annotated[float, typer.Option(min=0.1, help="Seconds to wait for the pull at the handover.")] = 30.0,
    timeout: Annotated[float, typer.Option(min=0.1, help="Seconds to wait for a plan.")] = 60.0,
) -> None:
    """Run the ROS 1 node `handover_robot` (needs rospy): plan requests on ~request (std_msgs/String, a PlanRequest
    as JSON), the trajectory to r_arm_controller, the gripper opened on the person's pull; see docs/robot.md."""
    from clients.executor import Motion
    from clients.ros1_node import Release, run

    motion = Motion(approach_m=approach, velocity_scale=velocity_scale)
    run(connect or [DEFAULT_ENDPOINT], mode or "peer", motion, Release(pull_effort, pull_timeout), timeout)


@robot_app.command()
def planners(connect: Connect = None, mode: Mode = None, zenoh_config: ZenohConfig = None) -> None:
    """List the planners running now (their zenoh liveliness tokens), one instance a line."""
    with zenoh_client(connect, mode, zenoh_config) as client:
        found = client.planners()
    if not found:
        typer.echo("no planner answered", err=True)
        raise typer.Exit(1)
    typer.echo("\n".join(found))
