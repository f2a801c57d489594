"""The README's examples run as written."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_python_api_example_runs(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "README has no python example"
    exec(compile(blocks[0], "README.md", "exec"), {})
    assert "valid solutions" in capsys.readouterr().out


def test_quick_start_names_the_dev_commands_that_ci_runs():
    text = README.read_text()
    quick_start = text.split("## Quick start", 1)[1].split("##", 1)[0]
    assert "./dev run" in quick_start and "./dev test" in quick_start
    ci = (README.parent / ".ci" / "run").read_text()
    assert "./dev test" in ci
