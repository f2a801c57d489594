"""docs/http.md and the README's HTTP example: the curl and Python examples work as written against a real server,
and every setting (and no other `HANDOVER_*` name) is documented."""

from __future__ import annotations

import json
import re
import subprocess

from service.runtime.settings import Settings
from service.wire import ErrorBody, PlanResponse
from tests.docs.pages import DOCS, PAGES, README, block_after, blocks, commands, name
from tests.live import LiveServer

HTTP = (DOCS / "http.md").read_text()
ZENOH = (DOCS / "zenoh.md").read_text()
DEFAULT_URL = f"http://127.0.0.1:{Settings().http.port}"


def curl(commands: list[str], url: str, cwd: object) -> list[str]:
    """Each curl command's output, run against `url` instead of the default."""
    assert all(c.startswith("curl ") and DEFAULT_URL in c for c in commands)
    return [
        subprocess.run(
            ["bash", "-c", command.replace(DEFAULT_URL, url)], cwd=cwd, capture_output=True, text=True, check=True
        ).stdout
        for command in commands
    ]


def test_python_client_examples_run(capsys):
    python = blocks(HTTP, "python")
    assert len(python) == 2
    with LiveServer() as live:
        for block in python:
            assert DEFAULT_URL in block
            exec(compile(block.replace(DEFAULT_URL, live.url), "docs/http.md", "exec"), {})
    out = capsys.readouterr().out
    assert "configurations at the handover" in out and "422 ['body', 'goals', 0]" in out
    assert re.search(r"^mug \d+ candidates$", out, flags=re.M) and re.search(r"^glass \d+ candidates$", out, flags=re.M)


def test_curl_examples_run(tmp_path):
    docs = commands(blocks(HTTP, "bash")[0])
    readme = commands(block_after(README.read_text(), "**HTTP**", "bash"))
    with LiveServer() as live:
        health, objects, plan, urdf, error = curl(docs, live.url, tmp_path)
        (readme_plan,) = curl(readme, live.url, tmp_path)
    assert json.loads(health)["status"] == "ok" and "mug" in [o["name"] for o in json.loads(objects)]
    assert len(PlanResponse.model_validate_json(plan).plans) == 3
    assert urdf == "" and 'name="human_left_arm"' in (tmp_path / "human.urdf").read_text()
    assert ErrorBody.model_validate_json(error).detail[0].loc == ["body", "goals", 0]
    assert len(PlanResponse.model_validate_json(readme_plan).plans) == 3


def test_every_setting_is_documented_in_its_page():
    for variable in Settings.env_names():
        page = ZENOH if variable.startswith(Settings.env_name("zenoh") + "_") else HTTP
        assert f"`{variable}`" in page, variable


def test_the_pages_name_no_other_settings_variable():
    known = set(Settings.env_names())
    for page in PAGES:
        named = set(re.findall(r"\bHANDOVER_[A-Z0-9_]*[A-Z0-9]\b", page.read_text()))
        assert named <= known, f"{name(page)} names {sorted(named - known)}"
