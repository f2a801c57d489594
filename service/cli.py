"""The `handover` command line."""

from __future__ import annotations

import json
from enum import StrEnum
from typing import Annotated

import typer

app = typer.Typer(help="Robot-to-human handover planning.", no_args_is_help=True, add_completion=False)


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
