"""A study's report folder: markdown, figures (PNG) and tables (CSV), with the parameters it ran with."""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure


@dataclass
class Report:
    """Collects a study's markdown and writes it, its figures and its tables into `folder`."""

    folder: Path
    title: str
    parameters: dict[str, Any]
    lines: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)

    def text(self, *lines: str) -> None:
        self.lines.extend([*lines, ""])

    def figure(self, figure: Figure, name: str, caption: str) -> Path:
        return self.image(png(figure), name, caption)

    def image(self, data: bytes, name: str, caption: str) -> Path:
        """A figure drawn elsewhere (a study's task, in another process), as PNG bytes."""
        path = self.folder / f"{name}.png"
        path.write_bytes(data)
        self.text(f"![{caption}]({path.name})", f"*{caption}*")
        return path

    def table(self, rows: list[dict[str, Any]], name: str, digits: int = 3, show: bool = True) -> Path:
        """Write rows as CSV (full precision) and, if `show`, as a markdown table (rounded)."""
        path = self.folder / f"{name}.csv"
        columns = list(rows[0]) if rows else []
        with path.open("w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=columns)
            writer.writeheader()
            writer.writerows(rows)
        if show and rows:
            self.text(*markdown_table(rows, digits))
        self.text(f"Data: [{path.name}]({path.name})")
        return path

    def write(self) -> Path:
        path = self.folder / "report.md"
        parameters = ["## Parameters", "", "```json", json.dumps(self.parameters, indent=2), "```", ""]
        path.write_text("\n".join([f"# {self.title}", "", *parameters, *self.lines]))
        return path


def png(figure: Figure) -> bytes:
    """A figure as the PNG every report holds."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    return buffer.getvalue()


def markdown_table(rows: list[dict[str, Any]], digits: int = 3) -> list[str]:
    columns = list(rows[0])

    def cell(value: Any) -> str:
        return f"{value:.{digits}f}" if isinstance(value, float) else str(value)

    return [
        "| " + " | ".join(columns) + " |",
        "|" + "---|" * len(columns),
        *("| " + " | ".join(cell(row[c]) for c in columns) + " |" for row in rows),
    ]
