"""The previous implementation for a benchmark to run beside this one: a `git worktree` of a revision (main by
default), made for the run and removed after it, and fresh processes that import the project from a tree."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
TREE = HERE.parent


@contextmanager
def baseline_tree(revision: str) -> Iterator[tuple[Path, str]]:
    """A detached worktree of `revision` and its short commit hash, removed on exit."""
    with tempfile.TemporaryDirectory() as scratch:
        tree = Path(scratch) / "baseline"
        git = ["git", "-C", str(TREE)]
        subprocess.run([*git, "worktree", "add", "--detach", str(tree), revision], check=True, capture_output=True)
        try:
            commit = subprocess.run(
                ["git", "-C", str(tree), "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
            ).stdout.strip()
            yield tree, commit
        finally:
            subprocess.run([*git, "worktree", "remove", "--force", str(tree)], check=False, capture_output=True)


def run_in(tree: Path, script: Path, job: Any) -> Any:
    """`script --measure JOB` (JSON) in a fresh process importing the project from `tree`; its JSON output."""
    environment = os.environ | {"PYTHONPATH": f"{tree}{os.pathsep}{HERE}"}
    out = subprocess.run(
        [sys.executable, str(script), "--measure", json.dumps(job)],
        cwd=tree,
        env=environment,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout)
