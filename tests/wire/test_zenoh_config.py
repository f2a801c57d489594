"""zenoh configuration files: read as zenoh's own tools read them, with the mode and endpoints given winning over
the file's, the file's over the defaults; multicast scouting off unless the file turns it on; bad files named."""

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from clients.cli import robot_app
from service.cli.main import app
from service.runtime.errors import SettingsError
from service.runtime.settings import Settings, service_endpoints
from service.wire.zenoh import (
    DEFAULT_ENDPOINT,
    RECONNECT,
    ZenohConfigError,
    load_config,
    open_session,
    resolve,
    session_config,
)

ROUTER = "tcp/10.0.0.1:7447"
runner = CliRunner()


@pytest.fixture(autouse=True)
def no_variables(monkeypatch):
    for name in Settings.env_names():
        monkeypatch.delenv(name, raising=False)


def config_file(folder: Path, text: str, name: str = "zenoh.json5") -> Path:
    (folder / name).write_text(text)
    return folder / name


def value(config, key: str):
    return json.loads(config.get_json(key))


def test_given_values_win_over_the_files_which_win_over_the_defaults(tmp_path):
    client = config_file(tmp_path, f'{{ mode: "client", connect: {{ endpoints: ["{ROUTER}"] }} }}')
    assert resolve(client, None, None, None, service_endpoints) == ("client", [], [ROUTER])
    assert resolve(client, "peer", None, [], service_endpoints) == ("peer", [DEFAULT_ENDPOINT], [])
    per_mode = config_file(tmp_path, '{ listen: { endpoints: { peer: ["tcp/127.0.0.1:7500"] } } }', "modes.json5")
    assert resolve(per_mode, None, None, None, service_endpoints) == ("peer", ["tcp/127.0.0.1:7500"], [])
    assert resolve(per_mode, "router", None, None, service_endpoints) == ("router", [DEFAULT_ENDPOINT], [])
    assert resolve(None, None, None, None, service_endpoints) == ("peer", [DEFAULT_ENDPOINT], [])


def test_the_settings_take_a_file_and_what_is_set_beside_it(monkeypatch, tmp_path):
    client = config_file(tmp_path, f'{{ mode: "client", connect: {{ endpoints: ["{ROUTER}"] }} }}')
    monkeypatch.setenv("HANDOVER_ZENOH_CONFIG_FILE", str(client))
    assert Settings.from_env().zenoh.session() == ("client", [], [ROUTER])
    monkeypatch.setenv("HANDOVER_ZENOH_CONNECT", "tcp/10.0.0.2:7447")
    assert Settings.from_env().zenoh.session() == ("client", [], ["tcp/10.0.0.2:7447"])
    peer = Settings.from_env(zenoh={"mode": "peer"}).zenoh.session()
    assert peer == ("peer", [DEFAULT_ENDPOINT], ["tcp/10.0.0.2:7447"])
    monkeypatch.delenv("HANDOVER_ZENOH_CONFIG_FILE")
    monkeypatch.delenv("HANDOVER_ZENOH_CONNECT")
    assert Settings.from_env(zenoh={"mode": "client"}).zenoh.session() == ("client", [], [DEFAULT_ENDPOINT])


def test_the_file_keeps_its_security_and_scouting_stays_off_unless_it_says(tmp_path):
    secured = config_file(
        tmp_path,
        """{
          // zenohd's format: comments, unquoted keys
          transport: { auth: { usrpwd: { user: "robot", password: "robot-password" } } },
          connect: { retry: { period_init_ms: 500 } },
        }""",
    )
    config = session_config("peer", [], [ROUTER], secured)
    assert value(config, "transport/auth/usrpwd/user") == "robot" and value(config, "connect/endpoints") == [ROUTER]
    assert value(config, "scouting/multicast/enabled") is False
    assert value(config, "connect/retry")["period_init_ms"] == 500
    assert value(session_config("peer", [], []), "connect/retry") == RECONNECT  # without a file: quick reconnection
    scouting = config_file(tmp_path, "{ scouting: { multicast: { enabled: true } } }", "scouting.json5")
    assert value(session_config("peer", [], [], scouting), "scouting/multicast/enabled") is True


@pytest.mark.parametrize(
    ("text", "name", "problem"),
    [
        ('{ transport: { auth: { usrpwd: { usr: "x" } } } }', "typo.json5", "unknown field `usr`"),
        ('{ mode: "boss" }', "mode.json5", "unknown variant `boss`"),
        ("{ mode: ", "broken.json5", "expected array, boolean, null"),
        ('{ mode: "peer" }', "zenoh.txt", "Unsupported file type '.txt'"),
    ],
)
def test_a_bad_file_is_named_with_zenohs_reason(monkeypatch, tmp_path, text, name, problem):
    path = config_file(tmp_path, text, name)
    with pytest.raises(ZenohConfigError, match=f"(?s)zenoh configuration file {path}: .*{problem}") as raised:
        load_config(path)
    assert ".rs:" not in str(raised.value)  # no place in zenoh's Rust sources
    monkeypatch.setenv("HANDOVER_ZENOH_CONFIG_FILE", str(path))
    with pytest.raises(SettingsError, match=f"(?s)HANDOVER_ZENOH_CONFIG_FILE: .*{problem}"):
        Settings.from_env()


def test_a_missing_file_and_a_session_zenoh_cannot_open_are_named(tmp_path):
    with pytest.raises(ZenohConfigError, match=r"missing\.json5: No such file or directory"):
        load_config(tmp_path / "missing.json5")
    dictionary = tmp_path / "passwords.txt"
    path = config_file(
        tmp_path,
        f'{{ transport: {{ auth: {{ usrpwd: {{ user: "a", password: "b", dictionary_file: "{dictionary}" }} }} }} }}',
    )
    with pytest.raises(ZenohConfigError, match=f"{path}: .*Invalid user-password dictionary file"):
        open_session(session_config("peer", [], [], path), path)


def test_the_commands_name_a_bad_file(tmp_path):
    path = config_file(tmp_path, '{ mode: "boss" }')
    served = runner.invoke(app, ["serve", "--zenoh", "--zenoh-config", str(path)])
    assert served.exit_code == 2 and "HANDOVER_ZENOH_CONFIG_FILE" in served.output and "`boss`" in served.output
    listed = runner.invoke(robot_app, ["planners", "--zenoh-config", str(path)])
    assert listed.exit_code == 2 and f"Error: --zenoh-config: zenoh configuration file {path}" in listed.output
