"""The zenoh bridge's settings and the wire's keys and statuses (no session is opened here)."""

import pytest
from typer.testing import CliRunner

import service.http
from service.cli import app as cli
from service.zenoh_settings import ZenohSettings
from service.zenoh_wire import DEFAULT_ENDPOINT, encoding, plan_key, request_key, status_of


def test_defaults_listen_on_loopback_only_and_a_client_connects_there_instead():
    assert ZenohSettings() == ZenohSettings(enabled=False, mode="peer", listen=[DEFAULT_ENDPOINT], connect=[])
    client = ZenohSettings(mode="client")
    assert client.listen == [] and client.connect == [DEFAULT_ENDPOINT]


def test_variables_are_read_comma_separated_and_options_override_them():
    environ = {
        "HANDOVER_ZENOH": "true",
        "HANDOVER_ZENOH_MODE": "client",
        "HANDOVER_ZENOH_CONNECT": "tcp/10.0.0.1:7447, tcp/10.0.0.2:7447",
        "HANDOVER_ZENOH_LISTEN": "",
    }
    settings = ZenohSettings.from_env(environ)
    assert settings.enabled and settings.mode == "client" and settings.listen == []
    assert settings.connect == ["tcp/10.0.0.1:7447", "tcp/10.0.0.2:7447"]
    listen = ["tcp/127.0.0.1:7448"]
    overridden = ZenohSettings.from_env(environ, enabled=False, mode="peer", listen=listen, connect=None)
    assert not overridden.enabled and overridden.listen == listen and len(overridden.connect) == 2


def test_bad_variables_are_named():
    with pytest.raises(ValueError, match="HANDOVER_ZENOH_MODE: Input should be 'peer', 'client' or 'router'"):
        ZenohSettings.from_env({"HANDOVER_ZENOH_MODE": "mesh"})
    with pytest.raises(ValueError, match="HANDOVER_ZENOH: Input should be a valid boolean"):
        ZenohSettings.from_env({"HANDOVER_ZENOH": "perhaps"})


def test_keys_take_one_plain_chunk_per_id():
    assert request_key("pr2", "r-1.a_b") == "handover/v1/requests/pr2/r-1.a_b"
    assert plan_key("pr2", "r1") == "handover/v1/plans/pr2/r1"
    for bad in ("", "a/b", "*", "**", "a$b", "a?b", "a#b"):
        with pytest.raises(ValueError, match="robot_id must be"):
            request_key(bad, "r1")


def test_answers_carry_their_status_in_the_encoding():
    assert encoding(422) == "application/json;status=422" and status_of(encoding(200)) == 200
    assert status_of("zenoh/bytes") is None and status_of("application/json") is None


def test_serve_options_override_the_variables(monkeypatch):
    monkeypatch.setenv("HANDOVER_ZENOH_CONNECT", "tcp/10.0.0.1:7447")
    monkeypatch.setenv("HANDOVER_ZENOH_MODE", "peer")
    for name in ("HANDOVER_ZENOH", "HANDOVER_ZENOH_LISTEN", "HANDOVER_PORT"):
        monkeypatch.delenv(name, raising=False)
    served: list[tuple[object, ...]] = []
    monkeypatch.setattr(service.http, "serve", lambda *args: served.append(args))
    runner = CliRunner()
    assert runner.invoke(cli, ["serve", "--zenoh", "--zenoh-mode", "client", "--port", "0"]).exit_code == 0
    assert runner.invoke(cli, ["serve", "--zenoh-listen", "tcp/127.0.0.1:7450"]).exit_code == 0
    (_, with_zenoh), (http_only,) = served
    assert with_zenoh == ZenohSettings(enabled=True, mode="client", listen=[], connect=["tcp/10.0.0.1:7447"])
    assert http_only.port == 8000
