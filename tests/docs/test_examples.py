"""The README and docs/*.md: their marked Python examples and the README's command-line examples run as written,
the Quick start is the two commands CI runs, the README stays short and maps every page, and links resolve."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.docs.pages import MARKER, PAGES, README, ROOT, block_after, commands, marked, name, section

# What each page's marked examples print (a part of it), and which pages must have marked examples.
EXPECTED = {
    "README.md": ["candidates,", "skipped as out of the PR2's reach"],
    "docs/model.md": ["valid solutions"],
    "docs/planning.md": ["configurations at the handover", "checked for the PR2's reach", "('goals', 0)"],
    "docs/objects.md": ["user-study goals", "human TSRs", "tumbler"],
}
WITH_EXAMPLES = [page for page in PAGES if marked(page.read_text())]
README_LIMIT_BYTES = 10 * 1024
BIN = Path(sys.executable).parent


def test_the_pages_with_examples_mark_them():
    assert sorted(EXPECTED) == sorted(name(page) for page in WITH_EXAMPLES)
    for page in PAGES:
        lines = page.read_text().splitlines()
        for i, line in enumerate(lines):
            if line == MARKER:
                assert lines[i + 1] == "```python", f"{name(page)}:{i + 1}: the marker is not before a Python block"


@pytest.mark.parametrize("page", WITH_EXAMPLES, ids=name)
def test_marked_python_examples_run(page, capsys):
    for block in marked(page.read_text()):
        exec(compile(block, name(page), "exec"), {})
    output = capsys.readouterr().out
    for expected in EXPECTED[name(page)]:
        assert expected in output


def test_quick_start_is_the_two_dev_commands_that_ci_runs():
    quick_start = section(README.read_text(), "Quick start")
    shell = re.findall(r"^```bash\n(.*?)^```$", quick_start, flags=re.S | re.M)
    assert [command for block in shell for command in commands(block)] == ["./dev run", "./dev test"]
    ci = (ROOT / ".ci" / "run").read_text()
    assert "./dev test" in ci


def test_the_readme_is_short_and_maps_every_page():
    assert len(README.read_bytes()) <= README_LIMIT_BYTES
    documentation = section(README.read_text(), "Documentation")
    for page in PAGES[1:]:
        assert f"]({name(page)})" in documentation, name(page)


def anchors(page: Path) -> set[str]:
    """The anchors of a page's headings, as GitHub makes them."""
    headings = re.findall(r"^#+ (.+)$", re.sub(r"^```.*?^```$", "", page.read_text(), flags=re.S | re.M), re.M)
    return {re.sub(r"[^\w\- ]", "", heading.lower()).replace(" ", "-") for heading in headings}


@pytest.mark.parametrize("page", PAGES, ids=name)
def test_links_resolve(page):
    for target in re.findall(r"\]\(([^)\s]+)\)", page.read_text()):
        if re.match(r"[a-z]+://", target):
            continue
        path, _, anchor = target.partition("#")
        linked = (page.parent / path).resolve() if path else page
        assert linked.is_file(), f"{name(page)} links to {target}, which does not exist"
        if anchor:
            assert anchor in anchors(linked), f"{name(page)} links to {target}: no such heading"


def test_the_command_line_examples_run(tmp_path):
    """Every command of the README's command-line block but the long-running ones (serve, view, the studies), the
    batch (which needs a file: tests/cli/test_batch.py) and the robot side's (run against a planner by
    `test_zenoh_examples`), in a temporary folder."""
    block = block_after(README.read_text(), "**Command line**", "bash")
    runnable = [c for c in commands(block) if not re.search(r"handover (serve|view|study|batch)|handover-robot", c)]
    assert len(runnable) == 4
    outputs = []
    for command in runnable:
        assert command.startswith(".venv/bin/")
        command = command.replace(".venv/bin/", f"{BIN}/", 1)
        result = subprocess.run(["bash", "-c", command], cwd=tmp_path, capture_output=True, text=True, timeout=300)
        assert result.returncode == 0, result.stderr
        outputs.append(result.stdout)
    plan, objects, _, _ = outputs
    assert "ranked by expected cost" in plan and re.search(r"^ +1 +robot_", plan, re.M)
    assert (tmp_path / "plan.png").stat().st_size > 0
    assert all(name in objects for name in ("glass", "mug", "pitcher", "plate"))
    assert 'name="human_left_arm"' in (tmp_path / "human.urdf").read_text()
    assert "r_gripper_tool_frame" in (tmp_path / "pr2.urdf").read_text()
