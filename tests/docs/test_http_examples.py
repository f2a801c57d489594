"""The README's HTTP section: its curl and Python examples work as written against a real server."""

import json
import re
import subprocess
from pathlib import Path

from service.schema import ErrorBody, PlanResponse
from service.settings import Settings
from tests.live import LiveServer

README = Path(__file__).resolve().parents[1] / "README.md"
SECTION = README.read_text().split("\n## HTTP service\n", 1)[1].split("\n## ", 1)[0]
DEFAULT_URL = f"http://127.0.0.1:{Settings().port}"


def test_python_client_examples_run(capsys):
    blocks = re.findall(r"```python\n(.*?)```", SECTION, flags=re.S)
    assert len(blocks) == 2
    with LiveServer() as live:
        for block in blocks:
            assert DEFAULT_URL in block
            exec(compile(block.replace(DEFAULT_URL, live.url), "README.md", "exec"), {})
    out = capsys.readouterr().out
    assert "configurations at the handover" in out and "422 ['body', 'goals', 0]" in out
    assert re.search(r"^mug \d+ candidates$", out, flags=re.M) and re.search(r"^glass \d+ candidates$", out, flags=re.M)


def test_curl_examples_run(tmp_path):
    block = re.findall(r"```bash\n(.*?)```", SECTION, flags=re.S)[0]
    commands = block.replace("\\\n", " ").strip().splitlines()
    assert all(c.startswith("curl ") and DEFAULT_URL in c for c in commands)
    with LiveServer() as live:
        outputs = [
            subprocess.run(
                ["bash", "-c", command.replace(DEFAULT_URL, live.url)],
                cwd=tmp_path,
                capture_output=True,
                text=True,
                check=True,
            ).stdout
            for command in commands
        ]
    health, objects, plan, urdf, error = outputs
    assert json.loads(health)["status"] == "ok" and "mug" in [o["name"] for o in json.loads(objects)]
    assert len(PlanResponse.model_validate_json(plan).plans) == 3
    assert urdf == "" and 'name="human_left_arm"' in (tmp_path / "human.urdf").read_text()
    assert ErrorBody.model_validate_json(error).detail[0].loc == ["body", "goals", 0]


def test_every_setting_is_documented():
    for field in Settings.model_fields:
        assert f"`{Settings.env_name(field)}`" in SECTION, field
