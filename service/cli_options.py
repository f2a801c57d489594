"""Command-line options shared by `handover plan` and `handover robot plan` (typer only, no torch)."""

from __future__ import annotations

from typing import Annotated

import typer

Goals = Annotated[list[str] | None, typer.Option("--goal", "-g", help="A goal of the object; repeatable.")]
Region = Annotated[
    tuple[int, int, int] | None,
    typer.Option(metavar="NX NY NZ", help="Handover positions per axis (default 3 3 3)."),
]
Orientations = Annotated[int | None, typer.Option(help="Handover orientations per position (default 32).")]
