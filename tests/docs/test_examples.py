"""The README's examples run as written."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


MARKER = "<!-- README examples marked like this run in the test suite -->"


def test_marked_python_examples_run(capsys):
    blocks = re.findall(re.escape(MARKER) + r"\n```python\n(.*?)```", README.read_text(), flags=re.S)
    assert len(blocks) >= 2, "README's kinematics and planning examples are not marked"
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {})
    output = capsys.readouterr().out
    assert "valid solutions" in output and "candidates" in output


def test_quick_start_names_the_dev_commands_that_ci_runs():
    text = README.read_text()
    quick_start = text.split("## Quick start", 1)[1].split("##", 1)[0]
    assert "./dev run" in quick_start and "./dev test" in quick_start
    ci = (README.parent / ".ci" / "run").read_text()
    assert "./dev test" in ci
